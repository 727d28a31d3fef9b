//! `lanetrack eval`: score a pipeline report against ground truth.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  lanetrack synth -o s.mp4 --scenario gentle\n  lanetrack run s.mp4 --camera s.camera.toml --config s.config.toml --no-video --report s.jsonl\n  lanetrack eval --report s.jsonl --truth s.truth.jsonl --json scores.json"
)]
pub struct EvalArgs {
    /// The pipeline's per-frame report (JSON lines).
    #[arg(long)]
    pub report: PathBuf,
    /// Ground truth (JSON lines, as written by `lanetrack synth`).
    #[arg(long)]
    pub truth: PathBuf,
    /// Also write the scores as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    let summary = lanetrack::eval::evaluate_files(&args.report, &args.truth)
        .context("evaluate report against truth")?;
    println!("{summary}");
    if let Some(path) = &args.json {
        lanetrack::eval::write_json(&summary, path)?;
    }
    Ok(ExitCode::SUCCESS)
}
