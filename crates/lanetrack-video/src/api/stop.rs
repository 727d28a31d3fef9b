//! The caller's stop flag passed on to the reader's [`ReadWatch`]: the flag is borrowed, and
//! FFmpeg's interrupt callback must own what it reads, so a thread watches the one and sets the
//! other. A read that waits for data (a stalled live input) then ends soon after the stop.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::video::ReadWatch;

/// How often the stop flag is looked at: well within the "stops within 2 s of Ctrl-C" the CLI
/// promises, and a wake-up too rare to cost anything.
const STOP_POLL: Duration = Duration::from_millis(20);

/// Run `f` while `stop` becoming true stops `watch`.
pub(super) fn forwarded<R>(stop: &AtomicBool, watch: &ReadWatch, f: impl FnOnce() -> R) -> R {
    // A flag already set is passed on before anything is read, so a run stopped before it
    // began ends the same way every time (the open is stopped), not as a race with the thread.
    if stop.load(Ordering::SeqCst) {
        watch.stop();
    }
    let finished = AtomicBool::new(false);
    std::thread::scope(|s| {
        let spawned = std::thread::Builder::new()
            .name("stop-watch".into())
            .spawn_scoped(s, || {
                while !finished.load(Ordering::SeqCst) {
                    if stop.load(Ordering::SeqCst) {
                        watch.stop();
                        return;
                    }
                    std::thread::sleep(STOP_POLL);
                }
            });
        // Without the thread a stalled read cannot be stopped, but every other run still can:
        // the pipeline reads the flag itself between frames.
        let _ = spawned;
        let result = f();
        finished.store(true, Ordering::SeqCst);
        result
    })
}
