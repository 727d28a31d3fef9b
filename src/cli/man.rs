//! `lanetrack man`: manual pages (roff) generated from the clap definitions.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use clap_mangen::Man;
use lanetrack::output::PendingFile;

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack man | man -l -                 # read it now\n  \
    lanetrack man -o ~/.local/share/man/man1   # lanetrack.1 and lanetrack-run.1, ... for `man lanetrack-run`"
)]
pub struct ManArgs {
    /// Write lanetrack.1 and one page per subcommand (lanetrack-run.1, ...) into this directory
    /// (created if missing). Default: print lanetrack.1 to stdout.
    #[arg(short, long, value_name = "DIR")]
    pub output: Option<PathBuf>,
}

pub fn run(args: ManArgs, mut cmd: clap::Command) -> anyhow::Result<ExitCode> {
    // Building fills in what the pages show: subcommand names as `lanetrack-run`, help flags.
    cmd = cmd.disable_help_subcommand(true);
    cmd.build();
    let Some(dir) = args.output else {
        let page = render(&cmd)?;
        std::io::Write::write_all(&mut std::io::stdout().lock(), &page)
            .context("write the man page to stdout")?;
        return Ok(ExitCode::SUCCESS);
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("{}: cannot create directory", dir.display()))?;
    let mut pages = vec![cmd.clone()];
    pages.extend(cmd.get_subcommands().filter(|s| !s.is_hide_set()).cloned());
    for page in pages {
        let path = write_page(&dir, &page)?;
        println!("{}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn render(cmd: &clap::Command) -> anyhow::Result<Vec<u8>> {
    let mut page = Vec::new();
    Man::new(cmd.clone())
        .render(&mut page)
        .with_context(|| format!("render the man page of {}", cmd.get_name()))?;
    Ok(page)
}

/// One page, written whole or not at all.
fn write_page(dir: &Path, cmd: &clap::Command) -> anyhow::Result<PathBuf> {
    let target = dir.join(Man::new(cmd.clone()).get_filename());
    let page = render(cmd)?;
    let pending = PendingFile::new(&target)?;
    std::fs::write(pending.temp_path(), page)
        .with_context(|| format!("{}: cannot write", target.display()))?;
    Ok(pending.commit()?)
}
