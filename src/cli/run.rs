//! `lanetrack run`.

use std::process::ExitCode;

use clap::Args;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Input video (any format FFmpeg reads). Default: the bundled sample clip.
    pub input: Option<std::path::PathBuf>,
}

pub fn run(_args: RunArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("not implemented yet")
}
