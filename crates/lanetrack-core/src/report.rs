//! Per-frame records (the `--report` JSON Lines or CSV) and the run summary (`--summary`).
//!
//! Sinks: [`JsonLines`] and [`CsvRecords`] write records; [`LaneStats`] accumulates the
//! summary's lane figures; [`Tee`] hands each record to several sinks; [`ReportFile`] opens the
//! right writer for a path's extension behind a [`PendingFile`](crate::output::PendingFile).

use std::collections::BTreeMap;
use std::io::Write;

use serde::Serialize;

mod csv;
mod file;
mod input_file;
mod stats;

pub use self::csv::{CsvRecords, CSV_COLUMNS, CSV_OMITTED};
pub use file::{ReportError, ReportFile, ReportFormat};
pub use input_file::InputFile;
pub use stats::{
    Departures, Distribution, LaneStats, LaneSummary, NoLaneStretch, StateTime, States,
};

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
        }
    }

    /// Fill in this frame's own measurement.
    pub fn set_measurement(&mut self, m: &LaneMeasurement) {
        let finite = |v: f64| v.is_finite().then_some(v);
        self.detected = m.detected;
        self.rejection = m.reason.map(|r| r.to_string());
        self.left_pixels = m.left_pixels;
        self.right_pixels = m.right_pixels;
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
            self.left_fit = t.left_fit;
            self.right_fit = t.right_fit;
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
/// Report writers ([`JsonLines`]) implement it, and so does any `FnMut(&FrameRecord)` closure
/// returning `io::Result<()>`, for callers that want the numbers without a file. An error ends
/// the run (as [`crate::pipeline::PipelineError::Report`]).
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

/// Writes [`FrameRecord`]s as JSON Lines.
pub struct JsonLines<W: Write> {
    out: W,
}

impl<W: Write> JsonLines<W> {
    pub fn new(out: W) -> Self {
        JsonLines { out }
    }

    /// # Errors
    /// The underlying writer fails.
    pub fn write(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        serde_json::to_writer(&mut self.out, record)?;
        self.out.write_all(b"\n")
    }

    /// # Errors
    /// The underlying writer fails to flush.
    pub fn into_inner(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

impl<W: Write + Send> FrameSink for JsonLines<W> {
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        self.write(record)
    }
}

/// Hands every record to each of its sinks in turn (the report file, the summary's statistics,
/// the plot's series), so one pass over the frames feeds them all. The first error stops it.
#[derive(Default)]
pub struct Tee<'a> {
    sinks: Vec<&'a mut dyn FrameSink>,
}

impl<'a> Tee<'a> {
    pub fn new() -> Self {
        Tee { sinks: Vec::new() }
    }

    /// Add a sink; records reach sinks in the order they were added.
    pub fn push(&mut self, sink: &'a mut dyn FrameSink) {
        self.sinks.push(sink);
    }
}

impl FrameSink for Tee<'_> {
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        self.sinks.iter_mut().try_for_each(|s| s.frame(record))
    }
}

/// The rows at which ego lines are sampled: every 10 px from just below where the horizon sits
/// (62.5% of the height, y = 450 of 720) down to the last row that is a multiple of 10: the
/// report's TuSimple-style `h_samples`. `lanetrack synth` writes its truth at the same rows.
pub fn h_samples(height: u32) -> Vec<u32> {
    let start = (height * 5 / 8).div_ceil(10) * 10;
    (start..height).step_by(10).collect()
}

/// Time one stage spent working (not waiting on its channels), summed over its threads.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StageStat {
    /// Busy milliseconds per frame handled (for a fanned-out stage: CPU time across workers).
    pub ms_per_frame: f64,
    /// Frames the stage handled.
    pub frames: u64,
    /// Total busy seconds.
    pub busy_s: f64,
}

/// The whole run in numbers (`--summary`).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub input: String,
    /// The input file itself (canonical path, size, modification time); `None` for standard
    /// input, a pipe or a URL. What `--skip-existing` compares.
    pub input_file: Option<InputFile>,
    pub output: Option<String>,
    pub frames: u64,
    pub wall_s: f64,
    pub fps: f64,
    pub stages: BTreeMap<String, StageStat>,
    pub threads: usize,
    pub width: usize,
    pub height: usize,
    /// The video stream processed: "stream 1: h264 1280x720".
    pub video_stream: String,
    /// Degrees (clockwise) the frames were turned by to stand upright (the input's display
    /// matrix); `width` and `height` are the upright size.
    pub rotation: u32,
    /// Stopped early by SIGINT/SIGTERM; the output holds the frames done so far.
    pub interrupted: bool,
    /// Damage found in the input (corrupt packets, early end), with where it was met.
    pub input_damage: Vec<String>,
    /// Detection rate, offset and radius statistics, time per track state, lost stretches and
    /// departure warnings (`None` when no records were accumulated).
    pub lane: Option<LaneSummary>,
    /// The bird's-eye view the run used and where it came from (`None` for the straight-lane
    /// detector, which has none).
    pub warp: Option<WarpRecord>,
}

/// Where a run's bird's-eye view came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WarpOrigin {
    /// `[warp] src` of the config (written by hand, by `calibrate-warp` or by `--save-warp`).
    Config,
    /// Estimated from the video itself before the first frame.
    Auto,
    /// The input could not be sampled ahead (a pipe): the built-in (Udacity) view was used.
    BuiltIn,
    /// The estimate found no road: no lane was measured (a view made for another camera would
    /// draw one in the wrong place).
    NoRoad,
}

/// The summary's `warp` record (`docs/report.md`): the view used, and for an estimated one what
/// it rests on. Rows and points are in (undistorted) frame pixels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WarpRecord {
    pub source: WarpOrigin,
    /// The source trapezoid, fractions of the frame (top-left, top-right, bottom-right,
    /// bottom-left).
    pub src: [[f64; 2]; 4],
    pub view_length_m: f64,
    /// The lane width the trapezoid's sides are taken to be apart (the prior), metres.
    pub lane_width_m: f64,
    /// Estimated views only (null otherwise): where the lane lines meet (its row is the horizon),
    /// how much the frames' own vanishing points spread (median absolute deviation, x and y), the
    /// bonnet's top row (the frame height when none shows), how the length was found
    /// (`dashes` or `focal_length`) and the focal length used (pixels), the frames sampled and
    /// those that agreed, and the seconds the estimate took.
    pub vanishing_point: Option<[f64; 2]>,
    pub vp_spread_px: Option<[f64; 2]>,
    pub horizon_row: Option<f64>,
    pub bonnet_row: Option<f64>,
    pub length_from: Option<String>,
    pub focal_px: Option<f64>,
    pub frames_sampled: Option<usize>,
    pub frames_used: Option<usize>,
    pub estimate_s: Option<f64>,
    /// Why the estimate failed, when it did.
    pub note: Option<String>,
    /// The views estimated again because the camera moved for good during the file, in order
    /// (left out of the summary when it never did): each is used from its `from_s` on.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub reestimated: Vec<Reestimate>,
}

/// A view estimated again after the camera moved (`warp.reestimated` in the summary).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Reestimate {
    /// The view is used for frames from this time on (seconds of the stream): half way between
    /// the samples around the move.
    pub from_s: f64,
    /// The sampled frames between which the camera moved, seconds.
    pub moved_between_s: [f64; 2],
    /// How far the vanishing point moved (the median after minus the median before), x and y,
    /// frame pixels.
    pub vp_shift_px: [f64; 2],
    /// The view from there on (its `estimate_s` is null: the estimate's time is the first
    /// record's).
    pub view: WarpRecord,
}

impl WarpRecord {
    /// A view taken as it is (from the config, or the built-in one).
    pub fn fixed(source: WarpOrigin, warp: &crate::lane::config::WarpConfig) -> Self {
        WarpRecord {
            source,
            src: warp.src,
            view_length_m: warp.view_length_m,
            lane_width_m: warp.lane_width_m,
            vanishing_point: None,
            vp_spread_px: None,
            horizon_row: None,
            bonnet_row: None,
            length_from: None,
            focal_px: None,
            frames_sampled: None,
            frames_used: None,
            estimate_s: None,
            note: None,
            reestimated: Vec::new(),
        }
    }

    /// One line for the screen per view estimated again (none when the camera never moved).
    pub fn reestimate_lines(&self) -> Vec<String> {
        self.reestimated
            .iter()
            .map(|r| {
                format!(
                    "the camera moved between {:.1} s and {:.1} s (vanishing point moved by \
                     {:+.0}, {:+.0} px): the view is estimated again from {:.1} s; {}",
                    r.moved_between_s[0],
                    r.moved_between_s[1],
                    r.vp_shift_px[0],
                    r.vp_shift_px[1],
                    r.from_s,
                    r.view.one_line()
                )
            })
            .collect()
    }

    /// One line for the screen.
    pub fn one_line(&self) -> String {
        let len = format!("view {:.0} m", self.view_length_m);
        match (self.source, self.vanishing_point) {
            (WarpOrigin::Auto, Some([x, y])) => format!(
                "warp: estimated from {} of {} frames: vanishing point ({x:.0}, {y:.0}), \
                 bonnet row {:.0}, {len} (from the {}), lane width {:.2} m assumed",
                self.frames_used.unwrap_or(0),
                self.frames_sampled.unwrap_or(0),
                self.bonnet_row.unwrap_or(f64::NAN),
                self.length_from.as_deref().unwrap_or("?").replace('_', " "),
                self.lane_width_m
            ),
            (WarpOrigin::BuiltIn, _) => format!(
                "warp: the built-in one ({})",
                self.note.as_deref().unwrap_or("no reason recorded")
            ),
            (WarpOrigin::NoRoad, _) => format!(
                "warp: NO ROAD FOUND, no lane measured ({}; a [warp] in --config, or \
                 `lanetrack calibrate-warp`, gives a view)",
                self.note.as_deref().unwrap_or("no reason recorded")
            ),
            _ => format!("warp: from the config, {len}"),
        }
    }
}
