//! `lanetrack eval`: score a pipeline report against ground truth, or the still-image detector
//! against TuSimple-format labels.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack synth -o s.mp4 --scenario gentle\n  lanetrack run s.mp4 --camera s.camera.toml --config s.config.toml --no-video --report s.jsonl\n  lanetrack eval --report s.jsonl --truth s.truth.jsonl --json scores.json\n\n  lanetrack synth --tusimple stills/ --frames 20\n  lanetrack eval --tusimple stills/label_data.json --images stills/ --camera stills/camera.toml --config stills/config.toml"
)]
pub struct EvalArgs {
    /// The pipeline's per-frame report (JSON lines).
    #[arg(long, requires = "truth", required_unless_present = "tusimple")]
    pub report: Option<PathBuf>,
    /// Ground truth (JSON lines, as written by `lanetrack synth`).
    #[arg(long, requires = "report")]
    pub truth: Option<PathBuf>,
    /// TuSimple label file (one JSON object per line: raw_file, h_samples, lanes): run the
    /// still-image detector on each picture and score its two ego lines.
    #[arg(long, value_name = "LABELS", conflicts_with_all = ["report", "truth"], requires = "images")]
    pub tusimple: Option<PathBuf>,
    /// Directory the labels' `raw_file` paths are relative to.
    #[arg(long, value_name = "DIR", requires = "tusimple")]
    pub images: Option<PathBuf>,
    /// Camera calibration for the pictures (with --tusimple).
    #[arg(long, value_name = "FILE", requires = "tusimple")]
    pub camera: Option<PathBuf>,
    /// Lane config (TOML) for the detector (with --tusimple).
    #[arg(long, requires = "tusimple")]
    pub config: Option<PathBuf>,
    /// Also write the scores as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    if let (Some(labels), Some(images)) = (&args.tusimple, &args.images) {
        let config = match &args.config {
            Some(p) => lanetrack::config::Config::load(p)?.lane,
            None => lanetrack::lane::LaneConfig::default(),
        };
        // Rescaled per picture size by the lane finder, as for video.
        let camera = args
            .camera
            .as_deref()
            .map(lanetrack::camera::CameraModel::load)
            .transpose()?;
        let summary =
            lanetrack::eval::stills::evaluate_stills(labels, images, &config, camera.as_ref())
                .with_context(|| format!("evaluate stills of {}", labels.display()))?;
        println!("{summary}");
        if let Some(path) = &args.json {
            lanetrack::eval::write_json(&summary, path)?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    let (Some(report), Some(truth)) = (&args.report, &args.truth) else {
        anyhow::bail!("give --report and --truth, or --tusimple and --images");
    };
    let summary =
        lanetrack::eval::evaluate_files(report, truth).context("evaluate report against truth")?;
    println!("{summary}");
    if let Some(path) = &args.json {
        lanetrack::eval::write_json(&summary, path)?;
    }
    Ok(ExitCode::SUCCESS)
}
