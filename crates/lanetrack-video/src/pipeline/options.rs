//! The options of one run that are not part of the processing itself: a leaf of its own, so
//! that the stages' shared state (`shared`) holds them without importing the module root.

use std::sync::atomic::AtomicBool;

use super::fault::Fault;

/// Options of one run that are not part of the processing itself.
pub(crate) struct RunOptions<'a> {
    /// Workers for the stateless per-frame stage (at least 1).
    pub threads: usize,
    /// At most this many stages compute at once (`budget`); `None`: no bound. `lanetrack run
    /// --threads N` sets it to N, so the run uses about N cores.
    pub cpu_limit: Option<usize>,
    /// Set from a signal handler: stop reading, finish what was read, keep a valid output.
    pub stop: Option<&'a AtomicBool>,
    pub fault: Option<Fault>,
    /// `--realtime`: hand frames on no faster than their timestamps say, so a file stands in
    /// for a camera (`live`).
    pub realtime: bool,
    /// The input cannot wait for the run (a live stream, or a paced file): a frame that finds
    /// the pipeline full is dropped before the lane work instead of waiting (`live`).
    pub drop_when_behind: bool,
}
