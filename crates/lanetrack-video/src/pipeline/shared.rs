//! The state every stage of one run shares: the abort flag, the best error seen, the stage
//! statistics and the core budget; and the sends, receives and stage wrapper that honour the
//! abort flag, so no stage waits forever on a peer that died.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, SendTimeoutError, Sender};

use super::budget::CpuBudget;
use super::error::PipelineError;
use super::options::RunOptions;
use super::stats::Stats;
use crate::report::LatencySummary;

/// How often a blocked send/receive wakes to look at the abort flag. Short enough that an abort
/// is felt at once, long enough to cost nothing.
pub(super) const POLL: Duration = Duration::from_millis(20);

/// Shared state of one run: the abort flag and the best error seen.
pub(super) struct Shared<'a> {
    pub abort: AtomicBool,
    pub error: Mutex<Option<PipelineError>>,
    pub stats: Stats,
    pub budget: CpuBudget,
    pub opts: &'a RunOptions<'a>,
    pub started: Instant,
    /// The writer's warnings, handed over when it finishes.
    pub warnings: Mutex<Vec<String>>,
    /// Frames dropped after the last one handed on (the first's index and their times), set
    /// by the decoder when the input ends and reported by the tracker after the last frame.
    pub tail_dropped: Mutex<Option<(u64, Vec<f64>)>>,
    /// Set by the tracker when it ends: the latency figures and the frames dropped.
    pub latency: Mutex<Option<LatencySummary>>,
    pub dropped: AtomicU64,
}

impl Shared<'_> {
    pub(super) fn fail(&self, e: PipelineError) {
        self.abort.store(true, Ordering::SeqCst);
        if let Ok(mut slot) = self.error.lock() {
            if slot.as_ref().is_none_or(|old| e.rank() > old.rank()) {
                *slot = Some(e);
            }
        }
    }

    pub(super) fn aborted(&self) -> bool {
        self.abort.load(Ordering::Relaxed)
    }

    pub(super) fn stopping(&self) -> bool {
        self.opts.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Send, waking to check the abort flag. `false`: the receiver is gone or the run aborted.
    pub(super) fn send<T>(&self, tx: &Sender<T>, mut msg: T) -> bool {
        loop {
            match tx.send_timeout(msg, POLL) {
                Ok(()) => return true,
                Err(SendTimeoutError::Timeout(m)) => {
                    if self.aborted() {
                        return false;
                    }
                    msg = m;
                }
                Err(SendTimeoutError::Disconnected(_)) => return false,
            }
        }
    }

    /// Receive, waking to check the abort flag. `None`: end of input or abort.
    pub(super) fn recv<T>(&self, rx: &Receiver<T>) -> Option<T> {
        loop {
            match rx.recv_timeout(POLL) {
                Ok(m) => return Some(m),
                Err(RecvTimeoutError::Timeout) => {
                    if self.aborted() {
                        return None;
                    }
                }
                Err(RecvTimeoutError::Disconnected) => return None,
            }
        }
    }

    /// Run one stage body, turning a panic into a reported error.
    pub(super) fn stage(
        &self,
        name: &'static str,
        body: impl FnOnce() -> Result<(), PipelineError>,
    ) {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(body));
        match r {
            Ok(Ok(())) => {}
            Ok(Err(e)) => self.fail(e),
            Err(payload) => {
                let message = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                self.fail(PipelineError::Panic {
                    stage: name,
                    message,
                });
            }
        }
    }
}
