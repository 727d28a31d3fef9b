//! The `lanetrack` command line: flags, progress and exit codes. The work lives in the library.

use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

mod cli;

/// Turn dashcam video into annotated lane-tracking video.
#[derive(Parser, Debug)]
#[command(
    name = "lanetrack",
    version,
    about,
    long_about = "Turn dashcam video into annotated lane-tracking video: the lens corrected, the \
    lane found in a bird's-eye view and tracked with a Kalman filter, drawn onto an H.264 MP4 \
    with the radius of curvature and the vehicle's offset, plus per-frame numbers (JSON Lines) \
    and a summary. Each subcommand has --help with examples.",
    after_help = "Examples:\n  \
    lanetrack run                                    # annotate the bundled sample clip\n  \
    lanetrack run drive.mp4 --camera camera.toml --report drive.jsonl\n  \
    lanetrack run clips/ -o out/                     # every video in clips/, a batch\n  \
    lanetrack calibrate photos/*.jpg --board 9x6 -o camera.toml\n  \
    lanetrack completions bash > ~/.local/share/bash-completion/completions/lanetrack"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Process videos (one, several or a directory): find and track the lane, write annotated MP4s.
    ///
    /// Each frame's lens is corrected (with --camera), the lane is found in a bird's-eye view and
    /// tracked; the output is an H.264 MP4 at the input's frame rate and timestamps with the
    /// audio copied, plus a per-frame report (JSON Lines) and a summary.
    ///
    /// With one input file the flags name the output files. With several inputs or a directory
    /// it is a batch: a directory means its video files (extensions .mp4 .m4v .mov .mkv .webm
    /// .avi .mpg .mpeg .ts .mts .m2ts .flv .wmv .3gp in any case, sorted by name, not recursive,
    /// skipping hidden files and *.lanes.mp4 outputs); -o is the output directory, where each
    /// input NAME (its file stem; a clash gets NAME-2, NAME-3, ...) gets NAME.lanes.mp4,
    /// NAME.jsonl and NAME.summary.json, plus batch.json for the whole batch. Files run --jobs at
    /// a time, sharing --threads. A file that fails is reported and skipped and the exit code is
    /// 1; Ctrl-C stops every running file, keeping valid outputs of the frames done (exit 130).
    // Boxed: its flags are most of the enum's size, and the other subcommands need not pay.
    Run(Box<cli::run::RunArgs>),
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
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions(cli::completions::CompletionsArgs),
    /// Write the manual pages (roff).
    Man(cli::man::ManArgs),
}

fn main() -> ExitCode {
    cli::alloc::keep_mmap_threshold();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // clap prints help/version with exit 0 and usage errors with exit 2.
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.command {
        Command::Run(args) => cli::run::run(*args),
        Command::Calibrate(args) => cli::calibrate::run(args),
        Command::Config(args) => cli::config::run(args),
        Command::CalibrateWarp(args) => cli::calibrate_warp::run(args),
        // The benchmarks' stills and the pictures' views live in modules of their own, which
        // take the flags from the plain commands' modules (not the other way round).
        Command::Eval(args) if args.tusimple.is_some() || !args.culane.is_empty() => {
            cli::eval_stills::run(&args)
        }
        Command::Eval(args) => cli::eval::run(args),
        Command::Synth(args) if args.culane.is_some() => cli::synth_culane::run(&args),
        Command::Synth(args) => cli::synth::run(args),
        Command::Frame(args) => cli::frame::run(args),
        Command::Completions(args) => cli::completions::run(args, Cli::command()),
        Command::Man(args) => cli::man::run(args, Cli::command()),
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
