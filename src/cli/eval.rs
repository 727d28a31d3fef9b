//! `lanetrack eval`: score a pipeline report against ground truth, or the still-image detector
//! against a benchmark's labels (TuSimple, CULane).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack synth -o s.mp4 --scenario gentle\n  lanetrack run s.mp4 --camera s.camera.toml --config s.config.toml --no-video --report s.jsonl\n  lanetrack eval --report s.jsonl --truth s.truth.jsonl --json scores.json\n\n  lanetrack synth --tusimple stills/ --frames 20\n  lanetrack eval --tusimple stills/label_data.json --images stills/\n  lanetrack eval --culane culane/list/test.txt --images culane/ --predictions preds/"
)]
pub struct EvalArgs {
    /// The pipeline's per-frame report (JSON lines).
    #[arg(long, requires = "truth", required_unless_present_any = ["tusimple", "culane"])]
    pub report: Option<PathBuf>,
    /// Ground truth (JSON lines, as written by `lanetrack synth`).
    #[arg(long, requires = "report")]
    pub truth: Option<PathBuf>,
    /// TuSimple label file (one JSON object per line: raw_file, h_samples, lanes): run the
    /// still-image detector on each picture and score its two ego lines.
    #[arg(long, value_name = "LABELS", conflicts_with_all = ["report", "truth", "culane"], requires = "images")]
    pub tusimple: Option<PathBuf>,
    /// CULane list file (one picture per line, relative to --images; its labels beside it as
    /// `.lines.txt`): F1 at IoU 0.5 of 30 px wide lines, as CULane's toolkit scores. Repeat for
    /// per-category lists: each is scored, then all together.
    #[arg(long, value_name = "LIST", conflicts_with_all = ["report", "truth"], requires = "images")]
    pub culane: Vec<PathBuf>,
    /// Directory the labels' picture paths are relative to.
    #[arg(long, value_name = "DIR")]
    pub images: Option<PathBuf>,
    /// Camera calibration for the pictures (with --tusimple or --culane).
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Lane config (TOML) for the detector (with --tusimple or --culane).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The pictures' view: `set` estimates one from the set's pictures together (one camera;
    /// one view per folder for CULane), `per-picture` each picture's own, `config` the config's
    /// `[warp]`. Default: `config` when the config sets `[warp] src`, else `set`.
    #[arg(long, value_name = "set|per-picture|config")]
    pub view: Option<ViewArg>,
    /// Write the detector's lines in the benchmark's own format: a TuSimple JSON lines file, or
    /// a directory of CULane `.lines.txt` files laid out as the pictures are.
    #[arg(long, value_name = "FILE|DIR")]
    pub predictions: Option<PathBuf>,
    /// With --tusimple: score this TuSimple predictions file (lanetrack's --predictions, or
    /// another detector's) against the labels' ego lines instead of running the detector.
    #[arg(
        long,
        value_name = "FILE",
        requires = "tusimple",
        conflicts_with = "predictions"
    )]
    pub score_predictions: Option<PathBuf>,
    /// Pictures measured at once (and threads of the view's search). Default: all cores.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Also write the scores as JSON here (with the stills: one row per picture, the reason
    /// for every miss).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// `--view` as clap parses it.
#[derive(Clone, Copy, Debug)]
pub struct ViewArg(pub lanetrack::eval::still_view::ViewMode);

impl std::str::FromStr for ViewArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        use lanetrack::eval::still_view::ViewMode;
        match s {
            "set" => Ok(ViewArg(ViewMode::Set)),
            "per-picture" => Ok(ViewArg(ViewMode::PerPicture)),
            "config" => Ok(ViewArg(ViewMode::Config)),
            _ => Err(format!(
                "invalid view {s:?} (expected set, per-picture or config)"
            )),
        }
    }
}

pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    if args.predictions.is_some() || args.view.is_some() {
        super::usage!("--predictions and --view go with --tusimple or --culane");
    }
    let (Some(report), Some(truth)) = (&args.report, &args.truth) else {
        anyhow::bail!(
            "give --report and --truth, --tusimple and --images, or --culane and --images"
        );
    };
    let summary =
        lanetrack::eval::evaluate_files(report, truth).context("evaluate report against truth")?;
    println!("{summary}");
    if let Some(path) = &args.json {
        lanetrack::eval::write_json(&summary, path)?;
    }
    Ok(ExitCode::SUCCESS)
}
