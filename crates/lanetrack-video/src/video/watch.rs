//! What ends a read that waits: FFmpeg's interrupt callback (`AVIOInterruptCB`), polled while the
//! demuxer waits for data, asks a [`ReadWatch`] whether the run is stopping or the current read
//! has waited longer than its timeout. Without it a live input whose sender stopped (UDP, a pipe
//! kept open) held the reader in `av_read_frame` for good: Ctrl-C set the stop flag, but nothing
//! that looks at it ran again.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Debug)]
struct Inner {
    /// Set once: every read from then on ends at once.
    stop: AtomicBool,
    /// Milliseconds a single read may wait (0: for ever).
    timeout_ms: u64,
    /// When the read now under way started (milliseconds since `epoch`, plus one; 0: no read
    /// is under way, so time spent elsewhere, such as waiting on the encoder, never counts).
    read_since: AtomicU64,
    /// A read was ended by the timeout.
    timed_out: AtomicBool,
    epoch: Instant,
}

/// Shared between a reader and whoever may stop it; cheap to clone.
#[derive(Clone, Debug)]
pub struct ReadWatch(Arc<Inner>);

impl Default for ReadWatch {
    fn default() -> Self {
        ReadWatch::new(None)
    }
}

impl ReadWatch {
    /// A watch whose reads may each wait at most `timeout` (`None`: as long as it takes).
    pub fn new(timeout: Option<Duration>) -> Self {
        ReadWatch(Arc::new(Inner {
            stop: AtomicBool::new(false),
            timeout_ms: timeout.map_or(0, |t| (t.as_millis() as u64).max(1)),
            read_since: AtomicU64::new(0),
            timed_out: AtomicBool::new(false),
            epoch: Instant::now(),
        }))
    }

    /// End every read from now on (the one waiting too).
    pub fn stop(&self) {
        self.0.stop.store(true, Ordering::SeqCst);
    }

    pub fn stopped(&self) -> bool {
        self.0.stop.load(Ordering::SeqCst)
    }

    /// Whether a read was ended because it waited longer than the timeout.
    pub fn timed_out(&self) -> bool {
        self.0.timed_out.load(Ordering::SeqCst)
    }

    /// Forget that a read timed out (the input was opened again and goes on).
    pub(crate) fn clear_timed_out(&self) {
        self.0.timed_out.store(false, Ordering::SeqCst);
    }

    pub fn timeout(&self) -> Option<Duration> {
        (self.0.timeout_ms > 0).then(|| Duration::from_millis(self.0.timeout_ms))
    }

    fn now_ms(&self) -> u64 {
        self.0.epoch.elapsed().as_millis() as u64 + 1
    }

    /// A read starts: the timeout counts from here.
    pub(crate) fn begin_read(&self) {
        self.0.read_since.store(self.now_ms(), Ordering::SeqCst);
    }

    /// The read is over, whatever it gave.
    pub(crate) fn end_read(&self) {
        self.0.read_since.store(0, Ordering::SeqCst);
    }

    /// The callback FFmpeg polls: `true` ends the read (`AVERROR_EXIT`).
    pub(crate) fn callback(&self) -> impl FnMut() -> bool + Send + 'static {
        let w = self.clone();
        move || {
            if w.stopped() {
                return true;
            }
            let since = w.0.read_since.load(Ordering::SeqCst);
            if w.0.timeout_ms > 0 && since > 0 && w.now_ms() - since > w.0.timeout_ms {
                w.0.timed_out.store(true, Ordering::SeqCst);
                return true;
            }
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_time_inside_a_read_counts_and_stop_ends_every_read() {
        let w = ReadWatch::new(Some(Duration::from_millis(20)));
        let mut cb = w.callback();
        std::thread::sleep(Duration::from_millis(40));
        assert!(!cb(), "no read under way: nothing timed out");
        w.begin_read();
        assert!(!cb());
        std::thread::sleep(Duration::from_millis(40));
        assert!(cb() && w.timed_out());
        let w = ReadWatch::default();
        let mut cb = w.callback();
        w.begin_read();
        assert!(!cb());
        w.stop();
        assert!(cb() && !w.timed_out());
    }
}
