//! What happens to each frame: the stateless per-frame work, the in-order work, and drawing.
//!
//! The pipeline only moves [`WorkItem`]s between threads; this module decides what is done to
//! them, through the run's [`Detector`]:
//! - `prepare` (any worker, any order): the detector's stateless work on the decoded frame
//!   and, for a video to write, the picture: the decoded frame undistorted (or copied) into the
//!   item's own frame. Both read FFmpeg's picture in place, which is then released.
//! - `sequential` (strictly in order): the detector's tracking and the frame's report record.
//! - `render`: the detector's lane and numbers, and the frame/throughput box.

use std::sync::OnceLock;

use crate::camera::{undistort_remap, CameraModel};
use crate::config::Config;
use crate::detector::{Detector, DetectorError, FrameLane, Scratch, State};
use crate::frame::{Planes, Yuv420};
use crate::hough::DetectorKind;
use crate::lane::Target;
use crate::overlay::Hud;
use crate::remap::Yuv420Remap;
use crate::report::FrameRecord;
use crate::video::{DecodedFrame, FrameTime, VideoInfo};

/// One frame and its scratch buffers, recycled from the encoder back to the decoder.
#[derive(Debug)]
pub(crate) struct WorkItem {
    pub index: u64,
    pub time: FrameTime,
    /// FFmpeg's picture, decoded into by the decoder and read in place by the worker, which
    /// releases it (the empty frame stays for the next decode).
    pub(super) decoded: DecodedFrame,
    /// The picture that is drawn on and encoded: the decoded frame undistorted (or copied) by
    /// the worker. Only written when a video is, or when the detector reads it.
    pub frame: Yuv420,
    /// The detector's buffers and its measurement from `prepare`.
    scratch: Scratch,
}

/// `Send` is required: items, FFmpeg's picture inside, go from the decoder to the workers and on
/// through the channels.
const _: fn() = || {
    fn assert_send<T: Send>() {}
    assert_send::<DecodedFrame>();
    assert_send::<Box<WorkItem>>();
};

impl WorkItem {
    pub fn new(info: &VideoInfo) -> Self {
        WorkItem {
            index: 0,
            time: FrameTime { pts: 0, pts_s: 0.0 },
            decoded: DecodedFrame::new(),
            // Sized when first written: a run without video never touches it.
            frame: Yuv420::new(0, 0, info.color),
            scratch: Scratch::default(),
        }
    }
}

/// The whole frame's lens correction, tabulated on first use: only the picture needs it (the
/// bird's-eye table corrects the lens itself), so a run that writes no video never builds it,
/// and building it is the largest part of a run's set-up (docs/benchmarks.md, "Set-up cost").
struct LazyUndistort {
    camera: CameraModel,
    map: OnceLock<Yuv420Remap>,
}

impl LazyUndistort {
    fn new(camera: CameraModel) -> Self {
        LazyUndistort {
            camera,
            map: OnceLock::new(),
        }
    }

    /// The table; the first worker to ask builds it while any other waits.
    fn get(&self) -> &Yuv420Remap {
        self.map.get_or_init(|| undistort_remap(&self.camera))
    }
}

/// The processing chosen for a run, built once before the first frame and shared read-only.
pub(crate) struct Processing {
    undistort: Option<LazyUndistort>,
    /// `None`: frames too small for lane processing pass through unchanged.
    detector: Option<Detector>,
    hud: Hud,
    /// Draw the frame number and throughput in a corner.
    pub show_stats: bool,
    /// Picture-in-picture thumbnails of the binary mask and the bird's-eye view with the
    /// search windows and fits (`--debug-view`).
    pub debug_view: bool,
}

impl Processing {
    /// Set up detector `kind` for frames shaped like `info`. With `camera`, frames are
    /// undistorted and the lane is found and drawn in the corrected picture. Frames smaller
    /// than the lane finder accepts (16x16) pass through with no lane processing.
    ///
    /// # Errors
    /// A configuration that cannot work for this video (bad warp, camera of another aspect ratio).
    pub fn new(
        info: &VideoInfo,
        camera: Option<&CameraModel>,
        config: &Config,
        kind: DetectorKind,
    ) -> Result<Self, DetectorError> {
        let detector = Detector::new(kind, info.width, info.height, camera, config)?;
        let undistort = match (&detector, camera) {
            (Some(d), Some(_)) => d.warp().camera.map(LazyUndistort::new),
            _ => None,
        };
        Ok(Processing {
            undistort,
            detector,
            hud: Hud::for_frame_height(info.height),
            show_stats: true,
            debug_view: false,
        })
    }

    pub(super) fn new_sequential_state(&self) -> Option<State> {
        self.detector.as_ref().map(Detector::new_state)
    }

    /// Stateless per-frame work (runs on any worker, in any order) on the item's decoded frame:
    /// the numbers, then, with `picture` (a run that writes video), the picture to draw on.
    /// Releases the decoded frame.
    ///
    /// # Panics
    /// If the item holds no decoded frame (the decoder always fills it).
    pub fn prepare(&self, item: &mut WorkItem, picture: bool) {
        let Some(decoded) = item.decoded.planes() else {
            panic!(
                "work item {} reached a worker without a decoded frame",
                item.index
            );
        };
        let detector = self.detector.as_ref();
        // Without a video to write nobody sees the picture, unless the detector reads it.
        if picture || detector.is_some_and(Detector::needs_picture) {
            self.picture(decoded, &mut item.frame);
        }
        if let Some(d) = detector {
            d.prepare(decoded, &item.frame, &mut item.scratch);
        }
        // Done with FFmpeg's buffer: back to its pool now, not when the item is recycled.
        item.decoded.release();
    }

    /// The picture that is drawn on: `decoded` with the lens corrected, or as it is.
    fn picture(&self, decoded: Planes<'_>, out: &mut Yuv420) {
        match &self.undistort {
            Some(map) => map.get().apply(decoded, out),
            None => out.copy_from(&decoded),
        }
    }

    /// In-order work: sees frames strictly by index.
    pub fn sequential(
        &self,
        state: Option<&mut State>,
        item: &mut WorkItem,
    ) -> (FrameRecord, FrameLane) {
        let mut record = FrameRecord::new(item.index, item.time.pts_s);
        let lane = match (&self.detector, state) {
            (Some(d), Some(s)) => d.sequential(s, &item.scratch, &mut record, self.debug_view),
            _ => FrameLane::None,
        };
        (record, lane)
    }

    /// Draw the overlay onto the frame.
    pub fn render(&self, item: &mut WorkItem, record: &FrameRecord, lane: &FrameLane, fps: f64) {
        let onto = if self.undistort.is_some() {
            Target::Undistorted
        } else {
            Target::Decoded
        };
        if let Some(d) = &self.detector {
            let (frame, scratch) = (&mut item.frame, &item.scratch);
            d.render(
                frame,
                onto,
                scratch,
                record,
                lane,
                &self.hud,
                self.debug_view,
            );
        }
        if self.show_stats {
            self.hud.draw_stats(&mut item.frame, record.frame, fps);
        }
    }
}
