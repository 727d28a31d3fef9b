//! SIGINT/SIGTERM: a first signal stops the run gracefully (every output stays valid), a second
//! exits at once, removing the outputs still being written; the exit code says which signal.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use anyhow::Context;

/// Which signal asked us to stop (0: none), for the exit code.
static SIGNAL: AtomicUsize = AtomicUsize::new(0);

pub(crate) fn install_signal_handlers(stop: &Arc<AtomicBool>) -> anyhow::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    // A file-size limit (ulimit -f) must surface as a write error we can clean up after, not
    // kill the process with SIGXFSZ and leave a temporary file behind.
    // SAFETY: setting a signal's disposition to SIG_IGN has no preconditions.
    unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_IGN) };
    // Signals are taken on a thread of their own (not in the handler), which may clean up: the
    // first stops the run gracefully, a second exits at once for a user who means it, after
    // removing the outputs still being written (the hidden `.NAME.partial-PID.*` files).
    let mut signals =
        signal_hook::iterator::Signals::new([SIGINT, SIGTERM]).context("install signal handler")?;
    let stop = Arc::clone(stop);
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                if stop.load(Ordering::SeqCst) {
                    // Held until exit, so no new output can start meanwhile.
                    let (removed, _held) = lanetrack::output::abandon_all();
                    eprintln!(
                        "lanetrack: stopped at once by a second signal; {removed} unfinished \
                         output file(s) removed, finished ones kept"
                    );
                    std::process::exit(128 + sig);
                }
                // Which signal first, for the exit code, then the stop the pipeline polls.
                SIGNAL.store(sig as usize, Ordering::SeqCst);
                stop.store(true, Ordering::SeqCst);
            }
        })
        .context("start signal thread")?;
    Ok(())
}

/// Exit code for a run stopped by a signal: 128 + the signal, like a shell.
pub(crate) fn interrupted_exit_code() -> ExitCode {
    match SIGNAL.load(Ordering::SeqCst) as i32 {
        signal_hook::consts::SIGTERM => ExitCode::from(143),
        _ => ExitCode::from(130),
    }
}
