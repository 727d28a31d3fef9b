//! What a run hands back and how it reports progress: the pipeline's vocabulary towards its
//! caller, in a leaf of its own.

use std::time::Duration;

use crate::report::StageStat;
use crate::video::InputDamage;

/// Told about finished frames; return `false` to stop the run gracefully (like Ctrl-C).
pub trait Progress: Sync {
    /// Called once before the first frame by [`crate::Pipeline::run`] with the container's
    /// frame count, when it gives one (to size a progress bar).
    fn start(&self, _frames_hint: Option<u64>) {}
    fn frame_done(&self, frames_done: u64) -> bool;
}

/// Progress that shows nothing.
pub struct NoProgress;

impl Progress for NoProgress {
    fn frame_done(&self, _: u64) -> bool {
        true
    }
}

/// What a finished (or gracefully stopped) run did.
#[derive(Debug)]
pub struct RunResult {
    pub frames: u64,
    pub wall: Duration,
    pub stages: std::collections::BTreeMap<String, StageStat>,
    pub interrupted: bool,
    pub damage: Vec<InputDamage>,
    /// Trouble that did not stop the run (audio that could not be read or kept).
    pub warnings: Vec<String>,
    /// Arrival to report line, over the frames processed (`None`: none was).
    pub latency: Option<crate::report::LatencySummary>,
    /// Frames dropped before the lane work because the pipeline was full (`live`).
    pub dropped: u64,
    /// Where a live stream was lost and opened again (`--reconnect`).
    pub reconnects: Vec<crate::report::Reconnect>,
}
