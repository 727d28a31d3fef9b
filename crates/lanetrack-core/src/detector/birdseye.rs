//! The bird's-eye detector (the default): on a worker, the warp and masks of each frame; in
//! order, the lane search seeded by the tracker's prediction, the measurement's checks, the
//! Kalman update, the departure warning and the frame's report record.

use crate::camera::CameraModel;
use crate::config::Config;
use crate::departure::{DepartureMonitor, LanePosition};
use crate::frame::{Planes, Yuv420};
use crate::lane::search::SearchTrace;
use crate::lane::{BirdsEyeBuffers, LaneError, LaneFinder, LaneMeasurement, MaskScratch, Target};
use crate::overlay::{self, Hud, OverlayStyle};
use crate::report::{h_samples, FrameRecord};
use crate::track::{BirdsEyeScale, LaneObservation, LineObservation, TrackOutput, Tracker};

use super::error::DetectorError;

/// The lane machinery of one video.
pub struct Birdseye {
    pub(super) finder: LaneFinder,
    /// The in-order state of a new run: a fresh tracker and departure warning.
    start: State,
    /// Rows (of the decoded frame) at which the report gives the lines' points.
    h_samples: Vec<u32>,
}

/// What this detector carries from frame to frame, in the in-order stage.
#[derive(Clone)]
pub struct State {
    tracker: Tracker,
    departure: DepartureMonitor,
}

/// What the in-order stage hands to the renderer.
#[derive(Clone, Debug)]
pub struct Frame {
    track: TrackOutput,
    /// The search windows, kept only for `--debug-view`.
    trace: Option<SearchTrace>,
}

impl Birdseye {
    /// `Ok(None)`: frames too small for the lane finder (they pass through with no lane).
    pub fn new(
        width: usize,
        height: usize,
        camera: Option<&CameraModel>,
        config: &Config,
    ) -> Result<Option<Self>, DetectorError> {
        let finder = match LaneFinder::new(&config.lane, width, height, camera) {
            Ok(finder) => finder,
            Err(LaneError::FrameSize { .. }) => return Ok(None),
            Err(e) => return Err(e.into()),
        };
        let w = &config.lane.warp;
        let scale = BirdsEyeScale {
            width_px: w.width,
            height_px: w.height,
            xm_per_px: w.xm_per_px(),
            ym_per_px: w.ym_per_px(),
            car_col_px: Some(finder.scale.vehicle_x),
            car_row_px: Some(finder.scale.y_camera),
        };
        // Fail now, not at the first frame, if the tracker refuses these numbers.
        let start = State {
            tracker: Tracker::new(config.tracker, scale)?,
            departure: DepartureMonitor::new(config.departure),
        };
        Ok(Some(Birdseye {
            finder,
            start,
            h_samples: h_samples(height as u32),
        }))
    }

    pub(super) fn new_state(&self) -> State {
        self.start.clone()
    }

    /// Stateless: the bird's-eye view and its masks, from the decoded frame (the bird's-eye
    /// table includes the lens correction, so the warp interpolates once instead of twice).
    pub(super) fn prepare(
        &self,
        decoded: Planes<'_>,
        buffers: &mut BirdsEyeBuffers,
        scratch: &mut MaskScratch,
    ) {
        self.finder.prepare_with(decoded, buffers, scratch);
    }

    /// In-order work: sees frames strictly by index.
    pub(super) fn sequential(
        &self,
        state: &mut State,
        buffers: &BirdsEyeBuffers,
        record: &mut FrameRecord,
        debug_view: bool,
    ) -> Frame {
        let pts_s = record.pts_s;
        let tracker = &mut state.tracker;
        let seed = tracker.search_seed(pts_s);
        let mut trace = debug_view.then(SearchTrace::default);
        let meas = self.finder.measure_traced(buffers, seed, trace.as_mut());
        if meas.reason.is_some_and(|r| r.ends_the_lane()) {
            tracker.end_lane();
        }
        let obs = observation(&meas);
        let track = tracker.step(pts_s, &obs);
        record.set_measurement(&meas);
        record.set_track(&track);
        record.set_departure(
            &state.departure.step(&LanePosition {
                pts_s,
                trusted: state
                    .departure
                    .trusts(track.confidence, track.since_accepted_s),
                offset_m: track.offset_m,
                lane_width_m: track.lane_width_m,
                relabelled: track.lane_change.is_some(),
            }),
        );
        if let (Some(fit), true) = (track.fit, track.status.shows_lane()) {
            // Points in the decoded picture, as labelled datasets (and `lanetrack synth`) give them.
            let finder = &self.finder;
            record.h_samples = self.h_samples.clone();
            record.lanes = vec![
                finder.line_points(buffers, &fit.left, &self.h_samples),
                finder.line_points(buffers, &fit.right, &self.h_samples),
            ];
        }
        Frame { track, trace }
    }

    /// The filtered lane coloured by track state, its numbers, the departure banner and, with
    /// `--debug-view`, the thumbnails; `onto` is the picture `frame` holds.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn render(
        &self,
        frame: &mut Yuv420,
        onto: Target,
        buffers: &BirdsEyeBuffers,
        record: &FrameRecord,
        f: &Frame,
        hud: &Hud,
        debug_view: bool,
    ) {
        let t = &f.track;
        if let (Some(fit), true) = (t.fit, t.status.shows_lane()) {
            let mut style = OverlayStyle::of_finder(&self.finder, frame.color);
            style.lane = frame.color.yuv_from_rgb(overlay::status_rgb(t.status));
            overlay::draw_lane(
                frame,
                &self.finder.warp,
                onto,
                &fit.left,
                &fit.right,
                &style,
            );
        }
        hud.draw_text_lines(frame, &overlay::track_lines(t));
        if let Some(side) = record.departure {
            hud.draw_departure(frame, side);
        }
        if let (true, Some(trace)) = (debug_view, &f.trace) {
            let style = OverlayStyle::of_finder(&self.finder, frame.color);
            let fits = t.fit.as_ref().map(|f| (&f.left, &f.right));
            overlay::draw_debug_pip(
                frame,
                &buffers.view,
                &buffers.masks,
                trace,
                fits,
                &style,
                frame.height / 3,
            );
        }
    }
}

/// The tracker's input from one measurement: both lines of a pair that passed every check,
/// or nothing. A pair that failed any check never reaches the filter, whatever the track's
/// state: a wrong line that happens to sit inside the gate would otherwise pull the estimate
/// towards it with the confidence of a checked one.
pub(super) fn observation(meas: &LaneMeasurement) -> LaneObservation {
    if !meas.detected {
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
        left: line(meas.fit.left, meas.pixels.left, meas.residual_px.left),
        right: line(meas.fit.right, meas.pixels.right, meas.residual_px.right),
    }
}
