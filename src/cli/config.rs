//! `lanetrack config`: the configuration file's defaults.

use std::process::ExitCode;

use clap::Args;

#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  lanetrack config --print-default > my.toml   # edit, then: lanetrack run in.mp4 --config my.toml"
)]
pub struct ConfigArgs {
    /// Print every key with its default value, as a TOML file.
    #[arg(long)]
    pub print_default: bool,
}

pub fn run(args: ConfigArgs) -> anyhow::Result<ExitCode> {
    if !args.print_default {
        super::usage!("nothing to do: try `lanetrack config --print-default`");
    }
    print!("{}", lanetrack::config::Config::default_toml());
    Ok(ExitCode::SUCCESS)
}
