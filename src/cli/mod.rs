//! Subcommands of the binary: each turns raw flags into library calls.

pub mod calibrate;
pub mod run;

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
