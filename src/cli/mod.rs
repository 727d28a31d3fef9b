//! Subcommands of the binary: each turns raw flags into library calls.

pub mod calibrate;
pub mod eval;
pub mod frame;
pub mod run;
pub mod synth;

/// One line with the whole cause chain: "open input x.mp4: Invalid data found ...".
pub fn error_chain(e: &anyhow::Error) -> String {
    let mut s = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !s.contains(&c) {
            s.push_str(": ");
            s.push_str(&c);
        }
    }
    s
}

/// A flag value that cannot work, found before anything was opened: exit code 2, like clap's own.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// `bail!` for usage errors.
macro_rules! usage {
    ($($arg:tt)*) => {
        return Err(anyhow::Error::new($crate::cli::UsageError(format!($($arg)*))))
    };
}
pub(crate) use usage;
