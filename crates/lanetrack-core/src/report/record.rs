//! One frame's results and the trait that receives them: the report's vocabulary, in a leaf of
//! its own so that every sink (`csv`, `jsonl`, `stats`, `file`) imports it and none imports the
//! module root that re-exports them.

use serde::Serialize;

use crate::departure::{DepartureStatus, Side};
use crate::hough::Turn;
use crate::lane::LaneMeasurement;
use crate::track::{TrackOutput, TrackStatus};

/// One frame's results, written as one JSON line, in frame order. Field meanings and units are
/// in `docs/report.md`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameRecord {
    /// Index in decode order, from 0.
    pub frame: u64,
    /// Presentation time in seconds (input stream clock).
    pub pts_s: f64,
    /// This frame's own measurement passed the sanity checks.
    pub detected: bool,
    /// Why it did not, when it did not.
    pub rejection: Option<String>,
    /// Filtered estimate (from the tracker): fits `[a, b, c]` of `x = a·y² + b·y + c` in
    /// bird's-eye pixels, radius (signed, positive = bends right), offset (positive = vehicle
    /// right of the lane centre) and lane width in metres.
    pub left_fit: Option<[f64; 3]>,
    pub right_fit: Option<[f64; 3]>,
    pub radius_m: Option<f64>,
    pub curvature_per_m: Option<f64>,
    pub offset_m: Option<f64>,
    pub lane_width_m: Option<f64>,
    /// Lane pixels found for each line this frame.
    pub left_pixels: usize,
    pub right_pixels: usize,
    /// This frame's own (unfiltered) measurement, when it passed the checks.
    pub measured_radius_m: Option<f64>,
    pub measured_offset_m: Option<f64>,
    /// Track state: acquiring, tracking, coasting or lost (null without lane processing).
    pub status: Option<TrackStatus>,
    pub confidence: f64,
    pub measurement_accepted: bool,
    /// Mahalanobis distance of the measurement from the prediction.
    pub innovation: Option<f64>,
    /// Seconds since the tracker last accepted a measurement (null before the first).
    pub since_accepted_s: Option<f64>,
    /// The track was started again this frame from a checked lane that it had kept
    /// rejecting while that lane agreed with itself (a wrong lock given up).
    pub restarted: bool,
    /// Lane departure warning (after hysteresis): the line about to be crossed.
    pub departure: Option<Side>,
    /// Time to crossing the line the vehicle moves towards, seconds.
    pub tlc_s: Option<f64>,
    /// The drawn lines' x at the rows `h_samples` of the decoded frame (TuSimple layout,
    /// -2 where a line does not reach a row); empty when no lane is drawn.
    pub h_samples: Vec<u32>,
    pub lanes: Vec<Vec<f64>>,
    /// `--detector hough` only (null otherwise): where the two tracked lines meet, `[x, y]`
    /// in decoded pixels, and the turn hint it gives.
    pub vanishing_point: Option<[f64; 2]>,
    pub turn: Option<Turn>,
    /// A live input's frame dropped before the lane work because processing had fallen behind
    /// the input's clock: nothing was measured or tracked (left out of the JSON when false).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub dropped: bool,
}

impl FrameRecord {
    /// A frame with nothing found yet.
    pub fn new(frame: u64, pts_s: f64) -> Self {
        FrameRecord {
            frame,
            pts_s,
            detected: false,
            rejection: None,
            left_fit: None,
            right_fit: None,
            radius_m: None,
            curvature_per_m: None,
            offset_m: None,
            lane_width_m: None,
            left_pixels: 0,
            right_pixels: 0,
            measured_radius_m: None,
            measured_offset_m: None,
            status: None,
            confidence: 0.0,
            measurement_accepted: false,
            innovation: None,
            since_accepted_s: None,
            restarted: false,
            departure: None,
            tlc_s: None,
            h_samples: Vec::new(),
            lanes: Vec::new(),
            vanishing_point: None,
            turn: None,
            dropped: false,
        }
    }

    /// A frame dropped before the lane work (see [`Self::dropped`]).
    pub fn dropped(frame: u64, pts_s: f64) -> Self {
        FrameRecord {
            dropped: true,
            ..Self::new(frame, pts_s)
        }
    }

    /// Fill in this frame's own measurement.
    pub fn set_measurement(&mut self, m: &LaneMeasurement) {
        let finite = |v: f64| v.is_finite().then_some(v);
        self.detected = m.detected;
        self.rejection = m.reason.map(|r| r.to_string());
        self.left_pixels = m.pixels.left;
        self.right_pixels = m.pixels.right;
        if m.detected {
            // Signed like the tracker's: positive = bending right.
            self.measured_radius_m = finite(m.radius_m).map(|r| r.copysign(m.curvature_per_m));
            self.measured_offset_m = finite(m.offset_m);
        }
    }

    /// Fill in the tracker's estimate.
    pub fn set_track(&mut self, t: &TrackOutput) {
        self.status = Some(t.status);
        self.confidence = t.confidence;
        self.measurement_accepted = t.measurement_accepted;
        self.innovation = t.innovation;
        self.since_accepted_s = t.since_accepted_s;
        self.restarted = t.restarted;
        // Numbers only while a lane is shown: an unconfirmed (acquiring) or given-up (lost)
        // track's estimate is not an answer.
        if t.status.shows_lane() {
            // The report's flat `left_fit` / `right_fit` columns.
            self.left_fit = t.fit.map(|f| f.left);
            self.right_fit = t.fit.map(|f| f.right);
            self.radius_m = t.radius_m;
            self.curvature_per_m = t.curvature_per_m;
            self.offset_m = t.offset_m;
            self.lane_width_m = t.lane_width_m;
        }
    }
}

impl FrameRecord {
    /// Fill in the lane departure warning.
    pub fn set_departure(&mut self, d: &DepartureStatus) {
        self.departure = d.warning;
        self.tlc_s = d.tlc_s;
    }
}

/// Where the pipeline hands each frame's record, in frame order, from its tracking thread.
///
/// Report writers ([`JsonLines`](super::JsonLines)) implement it, and so does any `FnMut(&FrameRecord)` closure
/// returning `io::Result<()>`, for callers that want the numbers without a file. An error ends
/// the run (as the video crate's `PipelineError::Report`).
pub trait FrameSink: Send {
    /// # Errors
    /// The record could not be stored; the run stops.
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()>;
}

impl<F> FrameSink for F
where
    F: FnMut(&FrameRecord) -> std::io::Result<()> + Send,
{
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        self(record)
    }
}
