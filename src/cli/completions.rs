//! `lanetrack completions SHELL`: a completion script generated from the clap definitions.

use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use clap_complete::Shell;

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack completions bash > ~/.local/share/bash-completion/completions/lanetrack\n  \
    lanetrack completions zsh > ~/.zfunc/_lanetrack    # with fpath+=(~/.zfunc) in .zshrc\n  \
    lanetrack completions fish > ~/.config/fish/completions/lanetrack.fish"
)]
pub struct CompletionsArgs {
    /// The shell to write the script for.
    #[arg(value_enum)]
    pub shell: Shell,
}

/// Write the script for `cmd` (the whole command line) to stdout.
pub fn run(args: CompletionsArgs, mut cmd: clap::Command) -> anyhow::Result<ExitCode> {
    let mut out = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "lanetrack", &mut out);
    std::io::Write::write_all(&mut std::io::stdout().lock(), &out)
        .context("write the completion script to stdout")?;
    Ok(ExitCode::SUCCESS)
}
