//! SIGINT/SIGTERM: a signal stops the run gracefully (every output stays valid and holds the
//! frames done); a second one while stopping only says so, since no signal may cost the frames
//! already processed. The exit code says which signal came first.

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
    // Signals are taken on a thread of their own (not in the handler), where printing is safe.
    let mut signals =
        signal_hook::iterator::Signals::new([SIGINT, SIGTERM]).context("install signal handler")?;
    let stop = Arc::clone(stop);
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                if stop.load(Ordering::SeqCst) {
                    // Exiting now would lose every frame processed so far: an MP4 without its
                    // index is not playable, and the frames are only in its temporary file.
                    // The stop is quick (a read that waits is ended by the interrupt callback),
                    // so a second signal waits for it too; SIGKILL is there for the rest.
                    eprintln!(
                        "lanetrack: already stopping: finishing the outputs so the frames done \
                         are kept (SIGKILL exits at once and loses them)"
                    );
                    continue;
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
