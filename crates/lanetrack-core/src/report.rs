//! Per-frame records (the `--report` JSON Lines or CSV) and the run summary (`--summary`).
//!
//! Sinks: [`JsonLines`] and [`CsvRecords`] write records; [`LaneStats`] accumulates the
//! summary's lane figures; [`Tee`] hands each record to several sinks; [`ReportFile`] opens the
//! right writer for a path's extension behind a [`PendingFile`](crate::output::PendingFile).

use std::collections::BTreeMap;

use serde::Serialize;

mod csv;
mod file;
mod input_file;
mod jsonl;
mod latency;
mod record;
mod stats;

pub use self::csv::{CsvRecords, CSV_COLUMNS, CSV_OMITTED};
pub use file::{is_stdout, ReportError, ReportFile, ReportFormat};
pub use input_file::InputFile;
pub use jsonl::JsonLines;
pub use latency::{LatencyHistogram, LatencySummary};
pub use record::{FrameRecord, FrameSink};
pub use stats::{
    Departures, Distribution, LaneStats, LaneSummary, NoLaneStretch, StateTime, States,
};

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
    /// Milliseconds from each processed frame's arrival to its report line (`None` when no
    /// frame was processed).
    pub latency: Option<LatencySummary>,
    /// What a run on a live input adds (standard input, a FIFO, a stream URL: an input read
    /// once, as it comes); left out for a file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub live: Option<LiveSummary>,
}

/// The summary's `live` section (`docs/report.md`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LiveSummary {
    /// The stream's first seconds held in memory while its view was estimated from them, then
    /// processed (`None` when the view was not estimated: `[warp]` in the config, or the
    /// straight-lane detector).
    pub buffered: Option<BufferedSummary>,
    /// Wall seconds from the start of the run until the view was known (the wait for the
    /// stream's first seconds included).
    pub view_known_s: Option<f64>,
    /// Wall seconds from the start of the run until the first frame's report line.
    pub first_record_s: Option<f64>,
    /// Frames dropped before the lane work because processing could not keep up with the
    /// input's own clock (each has a report line with `"dropped": true`).
    pub dropped: u64,
    /// Where the input was lost and opened again (`--reconnect`).
    pub reconnects: Vec<Reconnect>,
}

/// One dropped connection and its reopening (`live.reconnects`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Reconnect {
    /// Why the input was lost ("no data came for 3 s", "end of stream", a read error).
    pub reason: String,
    /// Wall seconds without frames: from the last packet read before to the first after.
    pub gap_s: f64,
    /// The last frame decoded before the gap and the first after it (report indices; `None`
    /// where there was none).
    pub last_frame_before: Option<u64>,
    pub first_frame_after: Option<u64>,
    /// Input time (`pts_s`) where the stream goes on after the gap.
    pub resumed_at_s: f64,
}

/// How much of a stream was held while its view was estimated (`live.buffered`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BufferedSummary {
    /// Frames (video packets) held.
    pub frames: usize,
    /// Stream time from the first of them to the last, seconds.
    pub seconds: f64,
    /// Bytes held (compressed packets, video and audio).
    pub bytes: usize,
    /// The bound on the bytes held was reached before the frames the estimate wants.
    pub full: bool,
}

impl LiveSummary {
    /// One line for the screen.
    pub fn one_line(&self) -> String {
        let first = self.first_record_s.map_or_else(
            || "no frame".to_string(),
            |s| format!("first frame's line after {s:.2} s"),
        );
        let line = match (&self.buffered, self.view_known_s) {
            (Some(b), Some(v)) => format!(
                "live: the stream's first {:.1} s ({} frames, {:.1} MB) held while its view \
                 was estimated; view known after {v:.2} s, {first}",
                b.seconds,
                b.frames,
                b.bytes as f64 / 1e6
            ),
            _ => format!("live: {first}"),
        };
        let mut line = line;
        if self.dropped > 0 {
            line += &format!(
                "; {} frames dropped (processing fell behind the input)",
                self.dropped
            );
        }
        for r in &self.reconnects {
            line += &format!(
                "; reconnected after {:.1} s without data ({}), frames {} to {}",
                r.gap_s,
                r.reason,
                r.last_frame_before.map_or("-".into(), |f| f.to_string()),
                r.first_frame_after.map_or("-".into(), |f| f.to_string())
            );
        }
        line
    }
}

/// Where a run's bird's-eye view came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WarpOrigin {
    /// `[warp] src` of the config (written by hand, by `calibrate-warp` or by `--save-warp`).
    Config,
    /// Estimated from the video itself before the first frame.
    Auto,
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
            (WarpOrigin::NoRoad, _) => format!(
                "warp: NO ROAD FOUND, no lane measured ({}; a [warp] in --config, or \
                 `lanetrack calibrate-warp`, gives a view)",
                self.note.as_deref().unwrap_or("no reason recorded")
            ),
            _ => format!("warp: from the config, {len}"),
        }
    }
}
