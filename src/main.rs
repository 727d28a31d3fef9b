//! The `lanetrack` command line: flags, progress and exit codes. The work lives in the library.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

/// Turn dashcam video into annotated lane-tracking video.
#[derive(Parser, Debug)]
#[command(name = "lanetrack", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Process a video: find and track the lane, write an annotated MP4.
    Run(cli::run::RunArgs),
    /// Calibrate the camera from chessboard photos; write a camera TOML.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Find the bird's-eye warp for a camera from a picture of a straight road.
    CalibrateWarp(cli::calibrate_warp::CalibrateWarpArgs),
    /// Show the configuration file's keys and defaults.
    Config(cli::config::ConfigArgs),
    /// Score a per-frame report against ground truth.
    Eval(cli::eval::EvalArgs),
    /// Render a synthetic dashcam video of a road with known geometry, and its truth file.
    Synth(cli::synth::SynthArgs),
    /// Find the lane in one still picture (and optionally write every stage).
    Frame(cli::frame::FrameArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // clap prints help/version with exit 0 and usage errors with exit 2.
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.command {
        Command::Run(args) => cli::run::run(args),
        Command::Calibrate(args) => cli::calibrate::run(args),
        Command::Config(args) => cli::config::run(args),
        Command::CalibrateWarp(args) => cli::calibrate_warp::run(args),
        Command::Eval(args) => cli::eval::run(args),
        Command::Synth(args) => cli::synth::run(args),
        Command::Frame(args) => cli::frame::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("lanetrack: error: {}", cli::error_chain(&e));
            let usage = e.downcast_ref::<cli::UsageError>().is_some();
            ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}
