//! `lanetrack eval --tusimple` / `--culane`: the flags turned into one still-picture setup, a
//! progress bar over the pictures, and the scores printed and written.

use std::io::IsTerminal;
use std::process::ExitCode;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use lanetrack::eval::still_view::{StillsSetup, ViewMode};

use super::eval::EvalArgs;

/// The validated setup: config, camera, view and threads.
fn setup(args: &EvalArgs) -> anyhow::Result<StillsSetup> {
    let full = match &args.config {
        Some(p) => lanetrack::config::Config::load(p)?,
        None => lanetrack::config::Config::default(),
    };
    let threads = match args.threads {
        Some(0) => super::usage!("invalid --threads 0 (expected at least 1)"),
        Some(n) if n > lanetrack::api::MAX_THREADS => super::usage!(
            "invalid --threads {n} (expected at most {})",
            lanetrack::api::MAX_THREADS
        ),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let view = match args.view {
        Some(v) => v.0,
        None if full.warp_src_given => ViewMode::Config,
        None => ViewMode::Set,
    };
    let mut setup = StillsSetup::new(full.lane);
    setup.hough = full.hough;
    setup.view = view;
    setup.threads = threads;
    // Rescaled to each picture's size where it is used, as for video.
    setup.camera = args
        .camera
        .as_deref()
        .map(lanetrack::camera::CameraModel::load)
        .transpose()?;
    Ok(setup)
}

/// A bar over `n` pictures on a terminal (hidden otherwise, or with --quiet).
fn bar(args: &EvalArgs, n: u64) -> ProgressBar {
    if args.quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(n);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} pictures {per_sec} ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// `eval --tusimple` or `eval --culane`.
pub fn run(args: &EvalArgs) -> anyhow::Result<ExitCode> {
    let setup = setup(args)?;
    let Some(images) = &args.images else {
        super::usage!("--images DIR is needed with --tusimple and --culane");
    };
    if let (Some(labels), Some(preds)) = (&args.tusimple, &args.score_predictions) {
        let t = lanetrack::eval::predictions::score_tusimple(labels, preds, images)
            .with_context(|| format!("score {} against {}", preds.display(), labels.display()))?;
        println!(
            "TuSimple (ego):   accuracy {:.3}, FP {:.3}, FN {:.3}",
            t.accuracy, t.fp, t.fn_rate
        );
        if let Some(path) = &args.json {
            lanetrack::eval::write_json(&t, path)?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    if let Some(labels) = &args.tusimple {
        let n = lanetrack::eval::stills::read_labels(labels)?.len();
        let bar = bar(args, n as u64);
        let tick = || bar.inc(1);
        let summary = lanetrack::eval::stills::evaluate_stills(labels, images, &setup, Some(&tick))
            .with_context(|| format!("evaluate stills of {}", labels.display()));
        bar.finish_and_clear();
        let summary = summary?;
        println!("{summary}");
        if let Some(path) = &args.predictions {
            lanetrack::eval::predictions::write_tusimple(&summary, path)?;
        }
        if let Some(path) = &args.json {
            lanetrack::eval::write_json(&summary, path)?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    if let Some(preds) = &args.score_predictions {
        let summary =
            lanetrack::eval::culane::score_culane_predictions(&args.culane, images, preds)
                .with_context(|| format!("score the predictions in {}", preds.display()))?;
        return print_and_write(args, &summary);
    }
    let mut n = 0;
    for list in &args.culane {
        n += lanetrack::eval::culane_files::read_list(list)?.len();
    }
    let bar = bar(args, n as u64);
    let tick = || bar.inc(1);
    let summary = lanetrack::eval::culane::evaluate_culane(
        &args.culane,
        images,
        &setup,
        args.predictions.as_deref(),
        Some(&tick),
    )
    .context("evaluate CULane stills");
    bar.finish_and_clear();
    print_and_write(args, &summary?)
}

/// Print the summary and write it as JSON where asked.
fn print_and_write<T: std::fmt::Display + serde::Serialize>(
    args: &EvalArgs,
    summary: &T,
) -> anyhow::Result<ExitCode> {
    println!("{summary}");
    if let Some(path) = &args.json {
        lanetrack::eval::write_json(summary, path)?;
    }
    Ok(ExitCode::SUCCESS)
}
