//! SIGINT/SIGTERM: a first signal stops the run gracefully (every output stays valid), a second
//! exits at once; the exit code says which signal it was.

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
    for sig in [SIGINT, SIGTERM] {
        // A second signal while stopping exits at once (exit code 1), for a user who means it.
        signal_hook::flag::register_conditional_shutdown(sig, 1, Arc::clone(stop))
            .context("install signal handler")?;
        signal_hook::flag::register(sig, Arc::clone(stop)).context("install signal handler")?;
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe {
            signal_hook::low_level::register(sig, move || {
                SIGNAL.store(sig as usize, Ordering::SeqCst)
            })
        }
        .context("install signal handler")?;
    }
    Ok(())
}

/// Exit code for a run stopped by a signal: 128 + the signal, like a shell.
pub(crate) fn interrupted_exit_code() -> ExitCode {
    match SIGNAL.load(Ordering::SeqCst) as i32 {
        signal_hook::consts::SIGTERM => ExitCode::from(143),
        _ => ExitCode::from(130),
    }
}
