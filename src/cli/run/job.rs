//! One input through the library: the per-input path that single runs and batches share, and
//! the progress bar it feeds.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use super::plan::{Job, Settings};
use lanetrack::output::PendingFile;
use lanetrack::Progress;
use lanetrack::{Pipeline, RunSummary};

/// Process `job` with `settings` and write its summary.
///
/// # Errors
/// Anything that stops this input; no output of it is left behind.
pub(crate) fn run_one(
    settings: &Settings,
    job: &Job,
    stop: &AtomicBool,
    progress: &dyn Progress,
) -> anyhow::Result<RunSummary> {
    let mut pipeline = Pipeline::new(&job.input)
        .threads(job.threads)
        .cpu_limit(job.cpu_limit)
        .encode(settings.encode.clone())
        .debug_view(settings.debug_view)
        .view(settings.view)
        .detector(settings.detector)
        .warp_mode(settings.warp)
        .stream(settings.stream)
        .stop_flag(stop)
        .read_timeout(settings.read_timeout)
        .realtime(settings.realtime)
        .reconnect(settings.reconnect)
        .progress(progress);
    if let Some((_, c)) = &settings.config {
        pipeline = pipeline.config(c.clone());
    }
    if let Some(f) = settings.fov_deg {
        pipeline = pipeline.fov_deg(f);
    }
    if let Some((path, model)) = &settings.camera {
        pipeline = pipeline.camera_loaded(path, *model);
    }
    if let Some(p) = &job.output {
        pipeline = pipeline.output(p);
    }
    if let Some(p) = &job.report {
        pipeline = pipeline.report(p);
    }
    if let Some(p) = &job.plot {
        pipeline = pipeline.plot(p);
    }
    // Reserved before the run, so a summary that cannot be written at all fails before any
    // output exists; one that fails later (a full disk) says which outputs are complete.
    let summary = job.summary.as_deref().map(PendingFile::new).transpose()?;
    let done = pipeline.run()?;
    if let Some(pending) = summary {
        let injected = lanetrack_video::fault_injected("summary");
        let written = if injected {
            // Test hook (LANETRACK_FAULT=summary:0): a write failing after the others were done.
            Err(anyhow::anyhow!(
                "{}: cannot write: injected fault",
                pending.target().display()
            ))
        } else {
            write_json_to(pending, &done.summary)
        };
        if let Err(e) = written {
            let mut complete: Vec<String> = done.summary.output.iter().cloned().collect();
            complete.extend(done.report.iter().map(|p| p.display().to_string()));
            complete.extend(job.plot.iter().map(|p| p.display().to_string()));
            if complete.is_empty() {
                return Err(e);
            }
            anyhow::bail!(
                "{}; these outputs were written before that and are complete: {}",
                crate::cli::error_chain(&e),
                complete.join(", ")
            );
        }
    }
    if let (Some(path), Some(warp)) = (&settings.save_warp, &done.warp) {
        let no_road = done
            .summary
            .warp
            .as_ref()
            .is_some_and(|w| w.source == lanetrack::report::WarpOrigin::NoRoad);
        if no_road {
            // A view the run did not find is not one to hand to later runs.
            eprintln!(
                "lanetrack: warning: {}: no road found, so there is no view to save; {} not \
                 written",
                job.input.display(),
                path.display()
            );
        } else {
            let config = settings.config.as_ref().map(|(p, _)| p.as_path());
            save_warp(path, config, warp, &done.summary)?;
        }
    }
    Ok(done)
}

/// `--save-warp`: the run's config (or the built-in one) with the view it used, as TOML that a
/// later `--config` takes as it is.
fn save_warp(
    path: &Path,
    config: Option<&Path>,
    warp: &lanetrack::lane::config::WarpConfig,
    summary: &lanetrack::report::Summary,
) -> anyhow::Result<()> {
    let mut cfg = match config {
        Some(p) => lanetrack::config::Config::load(p)?,
        None => lanetrack::config::Config::default(),
    };
    cfg.lane.warp = warp.clone();
    let how = summary
        .warp
        .as_ref()
        .map(|w| w.one_line())
        .unwrap_or_default();
    let text = format!(
        "# Written by lanetrack run --save-warp from {}.\n# {how}\n{}",
        summary.input,
        cfg.to_toml()
    );
    let (p, mut w) = PendingFile::create_writer(path)?;
    std::io::Write::write_all(&mut w, text.as_bytes())
        .and_then(|()| std::io::Write::flush(&mut w))
        .with_context(|| format!("write {}", path.display()))?;
    drop(w);
    p.commit()?;
    Ok(())
}

/// Pretty JSON into `path`, via a temporary file that only replaces it when complete.
pub(crate) fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<PathBuf> {
    write_json_to(PendingFile::new(path)?, value)
}

/// Pretty JSON into a reserved file, moved into place when complete.
fn write_json_to(p: PendingFile, value: &impl serde::Serialize) -> anyhow::Result<PathBuf> {
    let path = p.target().to_path_buf();
    let f = std::fs::File::create(p.temp_path())
        .with_context(|| format!("write summary {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    serde_json::to_writer_pretty(&mut w, value)
        .with_context(|| format!("write summary {}", path.display()))?;
    std::io::Write::flush(&mut w).with_context(|| format!("write summary {}", path.display()))?;
    drop(w);
    Ok(p.commit()?)
}

/// An indicatif bar fed by the pipeline (hidden when stderr is not a terminal).
pub(crate) struct Bar(pub ProgressBar);

impl Progress for Bar {
    fn start(&self, frames_hint: Option<u64>) {
        // The view's sampling is done: what its readers freed goes back before the run
        // allocates its own.
        crate::cli::alloc::release_freed_memory();
        self.0.set_length(frames_hint.unwrap_or(0));
    }

    fn frame_done(&self, frames_done: u64) -> bool {
        self.0.set_position(frames_done);
        true
    }
}

pub(crate) fn frame_bar_style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar())
}
