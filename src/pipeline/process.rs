//! What happens to each frame: the stateless per-frame work, the in-order work, and drawing.
//!
//! The pipeline only moves [`WorkItem`]s between threads; this module decides what is done to
//! them:
//! - `prepare` (any worker, any order): bird's-eye warp + masks from the decoded frame (the warp
//!   table already includes the lens correction), then, for a video to write, the picture:
//!   the decoded frame undistorted (or copied) into the item's own frame. Both read FFmpeg's
//!   picture in place, which is then released.
//! - `sequential` (strictly in order): the lane search seeded by the tracker's prediction, the
//!   measurement's checks, the Kalman update, and the frame's report record.
//! - `render`: the filtered lane and its numbers drawn onto the frame.
//!
//! With `--detector hough` ([`Processing::with_detector`]) the straight-lane detector replaces
//! the bird's-eye one in all three (`process_hough.rs`).

use std::sync::OnceLock;

use crate::camera::{undistort_remap, CameraModel};
use crate::color::{Rgb, Yuv};
use crate::departure::{DepartureConfig, DepartureMonitor, LanePosition, Side};
use crate::frame::{Planes, Yuv420};
use crate::hough::{
    DetectorKind, HoughBuffers, HoughConfig, HoughError, HoughMeasurement, LinesTracker,
};
use crate::lane::search::SearchTrace;
use crate::lane::{
    draw, BirdsEyeBuffers, LaneConfig, LaneError, LaneFinder, LaneMeasurement, Target,
};
use crate::overlay::{self, TextRenderer};
use crate::remap::Yuv420Remap;
use crate::report::FrameRecord;
use crate::synth::h_samples;
use crate::track::{
    BirdsEyeScale, LaneObservation, LineObservation, TrackOutput, TrackStatus, Tracker,
    TrackerConfig, TrackerError,
};
use crate::video::{DecodedFrame, FrameTime, VideoInfo};

use super::process_hough::{HoughFrame, HoughLanes};

/// Radii beyond this are shown as "straight": at highway scale the difference between 3 km and
/// 30 km is noise in the fit, not information.
const STRAIGHT_RADIUS_M: f64 = 3000.0;

/// Why the processing could not be set up for a video.
#[derive(Debug, thiserror::Error)]
pub enum ProcessingError {
    #[error(transparent)]
    Lane(#[from] LaneError),
    #[error(transparent)]
    Tracker(#[from] TrackerError),
    #[error(transparent)]
    Hough(#[from] HoughError),
}

/// One frame and its scratch buffers, recycled from the encoder back to the decoder.
#[derive(Debug)]
pub struct WorkItem {
    pub index: u64,
    pub time: FrameTime,
    /// FFmpeg's picture, decoded into by the decoder and read in place by the worker, which
    /// releases it (the empty frame stays for the next decode).
    pub(super) decoded: DecodedFrame,
    /// The picture that is drawn on and encoded: the decoded frame undistorted (or copied) by
    /// the worker. Only written when a video is, or for the straight-lane detector.
    pub frame: Yuv420,
    birdseye: BirdsEyeBuffers,
    /// `--detector hough`: its buffers, and the frame's measurement from `prepare`.
    hough: HoughBuffers,
    hough_meas: HoughMeasurement,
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
            birdseye: BirdsEyeBuffers::default(),
            hough: HoughBuffers::default(),
            hough_meas: HoughMeasurement::default(),
        }
    }
}

/// The lane machinery of one video.
struct Lanes {
    finder: LaneFinder,
    tracker_config: TrackerConfig,
    scale: BirdsEyeScale,
    /// Rows (of the decoded frame) at which the report gives the lines' points.
    h_samples: Vec<u32>,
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
pub struct Processing {
    undistort: Option<LazyUndistort>,
    lanes: Option<Lanes>,
    /// Set when the straight-lane detector replaces the bird's-eye one.
    hough: Option<HoughLanes>,
    text: TextRenderer,
    small_text: TextRenderer,
    /// Draw the frame number and throughput in a corner.
    pub show_stats: bool,
    /// Picture-in-picture thumbnails of the binary mask and the bird's-eye view with the
    /// search windows and fits (`--debug-view`).
    pub debug_view: bool,
    /// The lane departure warning (`[departure]`); validated by the caller.
    pub departure: DepartureConfig,
}

/// State carried from frame to frame by the in-order stage.
pub struct SequentialState {
    tracker: Option<Tracker>,
    departure: DepartureMonitor,
    lines: Option<LinesTracker>,
}

/// What the in-order stage hands to the renderer besides the record.
#[derive(Clone, Debug, Default)]
pub struct FrameLane {
    track: Option<TrackOutput>,
    /// The search windows, kept only for `--debug-view`.
    trace: Option<SearchTrace>,
    hough: Option<HoughFrame>,
}

impl Processing {
    /// Set up for frames shaped like `info`. With `camera`, frames are undistorted and the lane
    /// is found and drawn in the corrected picture. Frames smaller than the lane finder accepts
    /// (16x16) pass through with no lane processing.
    ///
    /// # Errors
    /// A configuration that cannot work for this video (bad warp, camera of another aspect ratio).
    pub fn new(
        info: &VideoInfo,
        camera: Option<&CameraModel>,
        lane_config: &LaneConfig,
        tracker_config: &TrackerConfig,
    ) -> Result<Self, ProcessingError> {
        let lanes = match LaneFinder::new(lane_config, info.width, info.height, camera) {
            Ok(finder) => {
                let w = &lane_config.warp;
                let scale = BirdsEyeScale {
                    width_px: w.width,
                    height_px: w.height,
                    xm_per_px: w.xm_per_px(),
                    ym_per_px: w.ym_per_px(),
                    car_col_px: Some(finder.scale.vehicle_x),
                    car_row_px: Some(finder.scale.y_camera),
                };
                // Fail now, not at the first frame, if the tracker refuses these numbers.
                Tracker::new(*tracker_config, scale)?;
                Some(Lanes {
                    finder,
                    tracker_config: *tracker_config,
                    scale,
                    h_samples: h_samples(info.height as u32),
                })
            }
            Err(LaneError::FrameSize { .. }) => None,
            Err(e) => return Err(e.into()),
        };
        let undistort = match (&lanes, camera) {
            (Some(l), Some(_)) => l.finder.warp.camera.map(LazyUndistort::new),
            _ => None,
        };
        // Text about 1/24 of the frame height: readable at 480p, not huge at 1080p.
        let px = (info.height as f32 / 24.0).clamp(12.0, 64.0);
        Ok(Processing {
            undistort,
            lanes,
            hough: None,
            text: TextRenderer::new(px),
            small_text: TextRenderer::new((px * 0.7).max(10.0)),
            show_stats: true,
            debug_view: false,
            departure: DepartureConfig::default(),
        })
    }

    /// Choose the detector (the default is [`DetectorKind::Birdseye`], as built by `new`).
    ///
    /// # Errors
    /// [`ProcessingError::Hough`] when the `[hough]` settings cannot work for this video.
    pub fn with_detector(
        mut self,
        kind: DetectorKind,
        hough: &HoughConfig,
    ) -> Result<Self, ProcessingError> {
        self.hough = match (kind, &self.lanes) {
            (DetectorKind::Hough, Some(l)) => {
                let w = &l.finder.warp;
                Some(HoughLanes::new(
                    hough,
                    w.frame_width,
                    w.frame_height,
                    w,
                    l.finder.scale,
                    self.undistort.is_some(),
                    l.h_samples.clone(),
                )?)
            }
            _ => None,
        };
        Ok(self)
    }

    pub(super) fn new_sequential_state(&self) -> SequentialState {
        let tracker = self
            .lanes
            .as_ref()
            .and_then(|l| Tracker::new(l.tracker_config, l.scale).ok());
        let lines = self.hough.as_ref().map(HoughLanes::new_tracker);
        SequentialState {
            tracker,
            departure: DepartureMonitor::new(self.departure),
            lines,
        }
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
        if let Some(h) = &self.hough {
            // The lines are found in the picture that is drawn on, so it is made first: the
            // numbers need it, not only the video.
            self.picture(decoded, &mut item.frame);
            item.hough_meas = h.detector.detect(&item.frame.y, &mut item.hough);
        } else {
            if let Some(l) = &self.lanes {
                // From the decoded frame: the bird's-eye table includes the lens correction, so
                // the warp interpolates once instead of twice.
                l.finder.prepare(decoded, &mut item.birdseye);
            }
            // Without a video to write nobody sees the picture (no bird's-eye number depends on
            // it): skip it.
            if picture {
                self.picture(decoded, &mut item.frame);
            }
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
        state: &mut SequentialState,
        item: &mut WorkItem,
    ) -> (FrameRecord, FrameLane) {
        let mut record = FrameRecord::new(item.index, item.time.pts_s);
        if let (Some(h), Some(lines)) = (&self.hough, state.lines.as_mut()) {
            let f = h.sequential(lines, item.time.pts_s, &item.hough_meas, &mut record);
            let lane = FrameLane {
                hough: Some(f),
                ..FrameLane::default()
            };
            return (record, lane);
        }
        let (Some(l), Some(tracker)) = (&self.lanes, state.tracker.as_mut()) else {
            return (record, FrameLane::default());
        };
        let seed = tracker.search_seed(item.time.pts_s);
        let mut trace = self.debug_view.then(SearchTrace::default);
        let meas = l
            .finder
            .measure_traced(&item.birdseye, seed, trace.as_mut());
        let obs = observation(&meas, tracker.status());
        let track = tracker.step(item.time.pts_s, &obs);
        record.set_measurement(&meas);
        record.set_track(&track);
        record.set_departure(&state.departure.step(&LanePosition {
            pts_s: item.time.pts_s,
            trusted: matches!(track.status, TrackStatus::Tracking | TrackStatus::Coasting),
            offset_m: track.offset_m,
            lane_width_m: track.lane_width_m,
            relabelled: track.lane_change.is_some(),
        }));
        if let (Some(lf), Some(rf)) = (track.left_fit, track.right_fit) {
            // Points in the decoded picture, as labelled datasets (and `lanetrack synth`) give them.
            record.h_samples = l.h_samples.clone();
            record.lanes = vec![
                l.finder
                    .warp
                    .curve_at_rows(Target::Decoded, &lf, &l.h_samples),
                l.finder
                    .warp
                    .curve_at_rows(Target::Decoded, &rf, &l.h_samples),
            ];
        }
        (
            record,
            FrameLane {
                track: Some(track),
                trace,
                hough: None,
            },
        )
    }

    /// Draw the overlay onto the frame.
    pub fn render(&self, item: &mut WorkItem, record: &FrameRecord, lane: &FrameLane, fps: f64) {
        let frame = &mut item.frame;
        let onto = if self.undistort.is_some() {
            Target::Undistorted
        } else {
            Target::Decoded
        };
        if let (Some(h), Some(l), Some(f)) = (&self.hough, &self.lanes, &lane.hough) {
            let d = &l.finder.config.draw;
            let rgb = |v: [u8; 3]| Rgb(v[0], v[1], v[2]);
            let alpha = (d.line_alpha * 256.0).round() as u32;
            let text = h.render(frame, f, rgb(d.left_rgb), rgb(d.right_rgb), alpha);
            self.draw_text_lines(frame, &text);
        }
        if let (Some(l), Some(t)) = (&self.lanes, &lane.track) {
            if let (Some(lf), Some(rf), false) =
                (t.left_fit, t.right_fit, t.status == TrackStatus::Lost)
            {
                let mut style = l.finder.overlay_style(frame.color);
                style.lane = frame.color.yuv_from_rgb(status_rgb(t.status));
                draw::draw_lane(frame, &l.finder.warp, onto, &lf, &rf, &style);
            }
            self.draw_numbers(frame, t);
            if let Some(side) = record.departure {
                self.draw_departure(frame, side);
            }
            if let (true, Some(trace)) = (self.debug_view, &lane.trace) {
                let style = l.finder.overlay_style(frame.color);
                let fits = t.left_fit.zip(t.right_fit);
                let fits = fits.as_ref().map(|(a, b)| (a, b));
                let view = &item.birdseye;
                draw::draw_debug_pip(
                    frame,
                    &view.view,
                    &view.masks,
                    trace,
                    fits,
                    &style,
                    frame.height / 3,
                );
            }
        }
        if self.show_stats {
            let label = format!("frame {}   {:.1} fps", record.frame, fps);
            let line = self.small_text.line_height().ceil() as i64;
            let (x, y) = (line / 2, frame.height as i64 - line * 3 / 2);
            let w = self.small_text.width(&label).ceil() as i64;
            text_box(frame, &self.small_text, x, y, w, &label);
        }
    }

    /// A red banner at the top centre, with an arrow on the side of the line being crossed.
    fn draw_departure(&self, frame: &mut Yuv420, side: Side) {
        let label = match side {
            Side::Left => "<<  LANE DEPARTURE LEFT",
            Side::Right => "LANE DEPARTURE RIGHT  >>",
        };
        let line = self.text.line_height().ceil() as i64;
        let w = self.text.width(label).ceil() as i64;
        let x = (frame.width as i64 - w) / 2;
        // Below the three-line numbers box in the top-left corner, which it would overlap at
        // the top on frames narrower than about twice the banner.
        let y = line / 2 + line * 4;
        let red = frame.color.yuv_from_rgb(Rgb(210, 20, 20));
        overlay::fill_rect(frame, x - line / 2, y - 6, w + line, line + 12, red, 210);
        let white = frame.color.yuv_from_rgb(Rgb(255, 255, 255));
        self.text.draw(frame, x, y, label, white);
    }

    fn draw_numbers(&self, frame: &mut Yuv420, t: &TrackOutput) {
        let lines: Vec<String> = if t.status == TrackStatus::Lost || t.radius_m.is_none() {
            vec!["Lane lost: searching".to_string()]
        } else {
            let radius = match t.radius_m {
                Some(r) if r.abs() < STRAIGHT_RADIUS_M => {
                    let dir = if r > 0.0 { "right" } else { "left" };
                    format!("Radius of curvature: {:.0} m ({dir})", r.abs())
                }
                _ => "Radius of curvature: straight".to_string(),
            };
            let offset = match t.offset_m {
                Some(o) if o.abs() < 0.005 => "Vehicle at lane centre".to_string(),
                Some(o) => format!(
                    "Vehicle {:.2} m {} of centre",
                    o.abs(),
                    if o > 0.0 { "right" } else { "left" }
                ),
                None => String::new(),
            };
            let status = format!("{} · confidence {:.2}", t.status.name(), t.confidence);
            vec![radius, offset, status]
        };
        self.draw_text_lines(frame, &lines);
    }

    /// Lines of white text on a translucent box in the top-left corner.
    fn draw_text_lines(&self, frame: &mut Yuv420, lines: &[String]) {
        let line = self.text.line_height().ceil() as i64;
        let w = lines
            .iter()
            .map(|s| self.text.width(s).ceil() as i64)
            .max()
            .unwrap_or(0);
        let (x, mut y) = (line / 2, line / 2);
        let dark = frame.color.yuv_from_rgb(Rgb(0, 0, 0));
        overlay::fill_rect(
            frame,
            x - 8,
            y - 6,
            w + 16,
            line * lines.len() as i64 + 12,
            dark,
            120,
        );
        let white = frame.color.yuv_from_rgb(Rgb(255, 255, 255));
        for s in lines {
            self.text.draw(frame, x, y, s, white);
            y += line;
        }
    }
}

/// The tracker's input from one measurement. Lines of a pair that failed the checks still go in
/// while a track exists (the gate judges each line against the prediction, so a good line helps
/// and a wrong one is rejected); without a track only a checked pair may start one.
fn observation(meas: &LaneMeasurement, status: TrackStatus) -> LaneObservation {
    let tracking = matches!(status, TrackStatus::Tracking | TrackStatus::Coasting);
    if !(meas.detected || tracking) {
        return LaneObservation {
            left: None,
            right: None,
        };
    }
    let line = |fit: [f64; 3], pixels: usize, residual_px: f64| {
        fit.iter()
            .all(|v| v.is_finite())
            .then_some(LineObservation {
                fit,
                pixels,
                residual_px,
            })
    };
    LaneObservation {
        left: line(meas.left_fit, meas.left_pixels, meas.left_residual_px),
        right: line(meas.right_fit, meas.right_pixels, meas.right_residual_px),
    }
}

/// Lane colour by track state: green when measurements are accepted, amber when predicting.
fn status_rgb(s: TrackStatus) -> Rgb {
    match s {
        TrackStatus::Tracking => Rgb(0, 200, 0),
        TrackStatus::Acquiring => Rgb(120, 200, 60),
        TrackStatus::Coasting => Rgb(230, 160, 0),
        TrackStatus::Lost => Rgb(200, 0, 0),
    }
}

fn text_box(frame: &mut Yuv420, text: &TextRenderer, x: i64, y: i64, w: i64, label: &str) {
    let line = text.line_height().ceil() as i64;
    let dark = frame.color.yuv_from_rgb(Rgb(0, 0, 0));
    let white: Yuv = frame.color.yuv_from_rgb(Rgb(255, 255, 255));
    overlay::fill_rect(frame, x - 6, y - 4, w + 12, line + 8, dark, 140);
    text.draw(frame, x, y, label, white);
}
