//! What happens to each frame: the stateless per-frame work, the in-order work, and drawing.
//!
//! The pipeline only moves [`WorkItem`]s between threads; this module decides what is done to
//! them, through the run's [`Detector`]:
//! - `prepare` (any worker, any order): the detector's stateless work on the decoded frame
//!   and, for a video to write, the picture: the decoded frame, undistorted in the
//!   [`OutputView::Undistorted`] view, copied into the item's own frame. Both read FFmpeg's
//!   picture in place, which is then released.
//! - `sequential` (strictly in order): the detector's tracking and the frame's report record.
//! - `render`: the detector's lane and numbers, and the frame/throughput box.

use std::sync::OnceLock;

use crate::camera::{undistort_remap, CameraModel};
use crate::config::Config;
pub(crate) use crate::detector::WorkerScratch;
use crate::detector::{Detector, DetectorError, FrameLane, Scratch, State};
use crate::frame::{Planes, Yuv420};
use crate::hough::DetectorKind;
use crate::lane::config::WarpConfig;
use crate::lane::Target;
use crate::overlay::Hud;
use crate::remap::Yuv420Remap;
use crate::report::FrameRecord;
use crate::video::{DecodedFrame, FrameTime, VideoInfo};

/// Which picture the output video shows, with the overlay drawn on it.
///
/// Without a lens model both are the same picture (nothing is undistorted).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OutputView {
    /// The footage as recorded: the overlay (lane, lines) is carried through the lens model onto
    /// the decoded picture, which is not resampled (the default: what the camera's own player
    /// shows, nothing at the borders stretched or cut, and no full-frame remap per frame).
    #[default]
    Original,
    /// The picture with the lens distortion removed (a full-frame remap per frame): straight road
    /// lines look straight, as in the bird's-eye maths.
    Undistorted,
}

impl std::str::FromStr for OutputView {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "original" => Ok(OutputView::Original),
            "undistorted" => Ok(OutputView::Undistorted),
            _ => Err(format!(
                "invalid view {s:?} (expected original or undistorted)"
            )),
        }
    }
}

/// One frame and its scratch buffers, recycled from the encoder back to the decoder.
#[derive(Debug)]
pub(crate) struct WorkItem {
    pub index: u64,
    /// Place among the frames handed on to the workers, from 0: the order the tracker puts
    /// them back in. The same as `index` unless frames were dropped (`live`).
    pub seq: u64,
    pub time: FrameTime,
    /// FFmpeg's picture, decoded into by the decoder and read in place by the worker, which
    /// releases it (the empty frame stays for the next decode).
    pub(super) decoded: DecodedFrame,
    /// The picture that is drawn on and encoded: the decoded frame undistorted (or copied) by
    /// the worker. Only written when a video is, or when the detector reads it.
    pub frame: Yuv420,
    /// The detector's buffers and its measurement from `prepare`.
    scratch: Scratch,
    /// When the frame left the decoder (for `--realtime`, when its time came), from which its
    /// latency to the report line is measured; `None` for a stream's first seconds given again
    /// after the view was found from them, whose wait is the view's, not the pipeline's.
    pub arrived: Option<std::time::Instant>,
    /// The times (`pts_s`) of the frames dropped just before this one, which the tracking
    /// stage reports in order before it (`live`); empty but for a live input that fell behind.
    pub dropped_before: Vec<f64>,
}

/// `Send` is required: items, FFmpeg's picture inside, go from the decoder to the workers and on
/// through the channels.
const _: fn() = || {
    fn assert_send<T: Send>() {}
    assert_send::<DecodedFrame>();
    assert_send::<Box<WorkItem>>();
};

impl WorkItem {
    pub(crate) fn new(info: &VideoInfo) -> Self {
        WorkItem {
            index: 0,
            seq: 0,
            time: FrameTime { pts: 0, pts_s: 0.0 },
            decoded: DecodedFrame::new(),
            // Sized when first written: a run without video never touches it.
            frame: Yuv420::new(0, 0, info.color),
            scratch: Scratch::default(),
            arrived: None,
            dropped_before: Vec::new(),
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

/// What the in-order stage carries from frame to frame: the detector's state, and which of the
/// run's views it belongs to.
pub(crate) struct Sequential {
    view: usize,
    state: Option<State>,
}

/// The processing chosen for a run, built once before the first frame and shared read-only.
pub(crate) struct Processing {
    /// The lens correction of the picture that is drawn on (the undistorted view with a camera).
    undistort: Option<LazyUndistort>,
    /// The lens correction of the luma the detector reads, when it reads the picture but the
    /// picture keeps the lens (the straight-lane detector in the original view).
    undistort_luma: Option<LazyUndistort>,
    /// `None`: frames too small for lane processing pass through unchanged, or the run found no
    /// road to set its view ([`Self::without_lane`]).
    detector: Option<Detector>,
    /// Why no lane is measured on any frame ([`Self::without_lane`]): recorded as each frame's
    /// rejection and shown on the picture.
    no_lane: Option<String>,
    /// The detectors for the views estimated again after the camera moved, each with the
    /// stream time (seconds) from which it takes over, in order. Every stage picks a frame's
    /// detector by its timestamp, so the worker, the tracker and the renderer of one frame all
    /// use the same one.
    later: Vec<(f64, Detector)>,
    hud: Hud,
    /// Draw the frame number and throughput in a corner.
    pub show_stats: bool,
    /// Picture-in-picture thumbnails of the binary mask and the bird's-eye view with the
    /// search windows and fits (`--debug-view`).
    pub debug_view: bool,
}

impl Processing {
    /// Set up detector `kind` for frames shaped like `info`. With `camera`, the lane is measured
    /// through the lens model and drawn in the picture `view` names (the decoded one, or the
    /// frame undistorted). Frames smaller than the lane finder accepts (16x16) pass through
    /// with no lane processing.
    ///
    /// # Errors
    /// A configuration that cannot work for this video (bad warp, camera of another aspect ratio).
    pub(crate) fn new(
        info: &VideoInfo,
        camera: Option<&CameraModel>,
        config: &Config,
        kind: DetectorKind,
        view: OutputView,
    ) -> Result<Self, DetectorError> {
        let detector = Detector::new(kind, info.width, info.height, camera, config)?;
        let lens = match (&detector, camera) {
            (Some(d), Some(_)) => d.warp().camera,
            _ => None,
        };
        let reads_picture = detector.as_ref().is_some_and(Detector::needs_picture);
        let (undistort, undistort_luma) = match (view, lens) {
            (OutputView::Undistorted, Some(c)) => (Some(LazyUndistort::new(c)), None),
            (OutputView::Original, Some(c)) if reads_picture => (None, Some(LazyUndistort::new(c))),
            _ => (None, None),
        };
        Ok(Processing {
            undistort,
            undistort_luma,
            detector,
            no_lane: None,
            later: Vec::new(),
            hud: Hud::for_frame_height(info.height),
            show_stats: true,
            debug_view: false,
        })
    }

    /// The same with the bird's-eye views the camera's moves made (`later`: each view with the
    /// stream time from which it is used, in order), each built from `config` with its view.
    ///
    /// # Errors
    /// A view that cannot work for this video.
    pub(crate) fn with_later_views(
        mut self,
        info: &VideoInfo,
        camera: Option<&CameraModel>,
        config: &Config,
        kind: DetectorKind,
        later: &[(f64, WarpConfig)],
    ) -> Result<Self, DetectorError> {
        if self.detector.is_none() {
            return Ok(self);
        }
        for (from_s, warp) in later {
            let mut config = config.clone();
            config.lane.warp = warp.clone();
            if let Some(d) = Detector::new(kind, info.width, info.height, camera, &config)? {
                self.later.push((*from_s, d));
            }
        }
        Ok(self)
    }

    /// No lane processing at all, because `why` (the view's estimate found no road): each frame
    /// is reported undetected with `why` as its rejection and drawn with [`crate::overlay::NO_ROAD`].
    /// A view made for another camera would put a lane on the picture with the confidence of a
    /// measured one, in the wrong place and with wrong metres; "no lane" is the honest result.
    pub(crate) fn without_lane(mut self, why: String) -> Self {
        self.detector = None;
        self.later.clear();
        self.no_lane = Some(why);
        self
    }

    /// The detector for a frame at `pts_s`, and which view it is (0 the first, then each later
    /// one in order).
    fn detector_at(&self, pts_s: f64) -> (usize, Option<&Detector>) {
        match self.later.partition_point(|(from, _)| *from <= pts_s) {
            0 => (0, self.detector.as_ref()),
            k => (k, Some(&self.later[k - 1].1)),
        }
    }

    pub(super) fn new_sequential_state(&self) -> Sequential {
        Sequential {
            view: 0,
            state: self.detector.as_ref().map(Detector::new_state),
        }
    }

    /// Stateless per-frame work (runs on any worker, in any order) on the item's decoded frame:
    /// the numbers, then, with `picture` (a run that writes video), the picture to draw on.
    /// Releases the decoded frame. `worker` is the calling worker's own working memory.
    ///
    /// # Panics
    /// If the item holds no decoded frame (the decoder always fills it).
    pub(crate) fn prepare(&self, item: &mut WorkItem, picture: bool, worker: &mut WorkerScratch) {
        let Some(decoded) = item.decoded.planes() else {
            panic!(
                "work item {} reached a worker without a decoded frame",
                item.index
            );
        };
        let (_, detector) = self.detector_at(item.time.pts_s);
        let reads_picture = detector.is_some_and(Detector::needs_picture);
        let in_worker = self.picture_in_worker(picture);
        if in_worker {
            self.picture(decoded, &mut item.frame);
        }
        let luma = match (&self.undistort_luma, reads_picture) {
            (Some(map), true) => {
                let table = &map.get().luma;
                let (w, h) = table.out_size();
                worker.luma.resize(w * h, 0);
                let black = if decoded.color().full_range { 0 } else { 16 };
                let (y, stride) = decoded.y();
                table.apply_strided(y, stride, &mut worker.luma, black);
                None
            }
            _ => Some(&item.frame.y[..]),
        };
        if let Some(d) = detector {
            d.prepare(decoded, luma, &mut item.scratch, worker, self.debug_view);
        }
        // Done with FFmpeg's buffer: back to its pool now, not when the item is recycled. A
        // picture that is a plain copy is made by `finish_picture` instead, just before drawing.
        if in_worker || !picture {
            item.decoded.release();
        }
    }

    /// Whether the worker makes the picture (into the item's frame, which must then hold a
    /// spare from the pool): when it is lens-corrected (a remap the workers share out), or when
    /// the detector reads it as it is drawn on. Without a video to write nobody else sees it.
    ///
    /// Otherwise, in the original view, the picture is a plain copy of the decoded frame, which
    /// `finish_picture` makes just before drawing: a frame between decode and render then holds
    /// FFmpeg's picture only, not a copy as well (docs/benchmarks.md, "Memory end to end").
    pub(crate) fn picture_in_worker(&self, picture: bool) -> bool {
        let reads_picture = self.detector.as_ref().is_some_and(Detector::needs_picture);
        (picture && self.undistort.is_some()) || (reads_picture && self.undistort_luma.is_none())
    }

    /// Make the picture of an item whose worker left it to the renderer (see
    /// [`Self::picture_in_worker`]): the decoded frame copied into `spare`, which becomes the
    /// item's frame, and FFmpeg's picture released. Nothing when the worker made it.
    pub(crate) fn finish_picture(&self, item: &mut WorkItem, spare: Yuv420) {
        if let Some(decoded) = item.decoded.planes() {
            item.frame = spare;
            item.frame.copy_from(&decoded);
            item.decoded.release();
        }
    }

    /// The picture that is drawn on: `decoded` with the lens corrected (the undistorted view),
    /// or as it is.
    fn picture(&self, decoded: Planes<'_>, out: &mut Yuv420) {
        match &self.undistort {
            Some(map) => map.get().apply(decoded, out),
            None => out.copy_from(&decoded),
        }
    }

    /// In-order work: sees frames strictly by index.
    pub(crate) fn sequential(
        &self,
        seq: &mut Sequential,
        item: &mut WorkItem,
    ) -> (FrameRecord, FrameLane) {
        let mut record = FrameRecord::new(item.index, item.time.pts_s);
        let (view, detector) = self.detector_at(item.time.pts_s);
        if view != seq.view {
            // Another view measures in another scale and place: the track (and the departure
            // warning's history) start again from this frame, as at the start of a run.
            seq.view = view;
            seq.state = detector.map(Detector::new_state);
        }
        let lane = match (detector, seq.state.as_mut()) {
            (Some(d), Some(s)) => d.sequential(s, &item.scratch, &mut record, self.debug_view),
            _ => {
                record.rejection.clone_from(&self.no_lane);
                FrameLane::None
            }
        };
        (record, lane)
    }

    /// Draw the overlay onto the frame.
    pub(crate) fn render(
        &self,
        item: &mut WorkItem,
        record: &FrameRecord,
        lane: &FrameLane,
        fps: f64,
    ) {
        let onto = if self.undistort.is_some() {
            Target::Undistorted
        } else {
            Target::Decoded
        };
        if let (_, Some(d)) = self.detector_at(item.time.pts_s) {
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
        } else if self.no_lane.is_some() {
            self.hud
                .draw_text_lines(&mut item.frame, &[crate::overlay::NO_ROAD.to_string()]);
        }
        if self.show_stats {
            self.hud.draw_stats(&mut item.frame, record.frame, fps);
        }
    }
}
