//! A bound on how many stages compute at once (`--threads N`).
//!
//! Stages are threads joined by queues, so even with one worker the decoder, the worker, the
//! tracker and the encoder run side by side: `--threads 1` would still take every core. With a
//! budget of N, a stage holds one of N permits while it computes a frame (decoding it, preparing
//! it, tracking, drawing, encoding), so at most N of them run at once and the run uses about N
//! cores — what a user sharing the machine, or a batch splitting its cores among files, asks for.
//! FFmpeg's own threads are bounded separately (decoder frame threads and libx264 `threads`).
//!
//! A permit is only held around pure computation, never across a channel send or receive, so a
//! stage that waits for a peer never holds one and the budget cannot deadlock the pipeline.

use std::sync::{Condvar, Mutex, PoisonError};

/// Permits for computing; `None` limit means no bound (and no locking at all).
#[derive(Debug)]
pub(super) struct CpuBudget {
    free: Option<(Mutex<usize>, Condvar)>,
}

impl CpuBudget {
    pub(super) fn new(limit: Option<usize>) -> Self {
        CpuBudget {
            free: limit.map(|n| (Mutex::new(n.max(1)), Condvar::new())),
        }
    }

    /// Run `f` holding a permit (waiting for one first if all are taken).
    pub(super) fn run<R>(&self, f: impl FnOnce() -> R) -> R {
        let Some((free, cv)) = &self.free else {
            return f();
        };
        {
            let mut n = free.lock().unwrap_or_else(PoisonError::into_inner);
            while *n == 0 {
                n = cv.wait(n).unwrap_or_else(PoisonError::into_inner);
            }
            *n -= 1;
        }
        // Given back even if `f` panics (the stage catches the panic and reports it).
        let _permit = Permit { free, cv };
        f()
    }
}

struct Permit<'a> {
    free: &'a Mutex<usize>,
    cv: &'a Condvar,
}

impl Drop for Permit<'_> {
    fn drop(&mut self) {
        *self.free.lock().unwrap_or_else(PoisonError::into_inner) += 1;
        self.cv.notify_one();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn never_more_than_the_limit_at_once() {
        for limit in [1, 2, 3] {
            let budget = CpuBudget::new(Some(limit));
            let (now, peak) = (AtomicUsize::new(0), AtomicUsize::new(0));
            std::thread::scope(|s| {
                for _ in 0..6 {
                    s.spawn(|| {
                        for _ in 0..50 {
                            budget.run(|| {
                                let n = now.fetch_add(1, Ordering::SeqCst) + 1;
                                peak.fetch_max(n, Ordering::SeqCst);
                                std::thread::yield_now();
                                now.fetch_sub(1, Ordering::SeqCst);
                            });
                        }
                    });
                }
            });
            let peak = peak.load(Ordering::SeqCst);
            assert!(peak <= limit, "limit {limit}, {peak} at once");
            assert!(peak >= 1);
        }
    }

    #[test]
    fn a_panic_gives_the_permit_back() {
        let budget = CpuBudget::new(Some(1));
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            budget.run(|| panic!("stage failed"))
        }));
        assert!(r.is_err());
        // Would wait forever if the permit were lost.
        assert_eq!(budget.run(|| 7), 7);
    }

    #[test]
    fn unlimited_runs_at_once() {
        assert_eq!(CpuBudget::new(None).run(|| 3), 3);
    }
}
