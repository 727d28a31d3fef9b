//! One input through the library: the per-input path that single runs and batches share, and
//! the progress bar it feeds.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use super::plan::{Job, Settings};
use lanetrack::output::PendingFile;
use lanetrack::{Fault, Progress};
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
        .detector(settings.detector)
        .stop_flag(stop)
        .progress(progress)
        .fault(Fault::from_env());
    if let Some(p) = &settings.config {
        pipeline = pipeline.config_file(p);
    }
    if let Some(p) = &job.camera {
        pipeline = pipeline.camera_file(p);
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
    let done = pipeline.run()?;
    if let Some(path) = &job.summary {
        write_json(path, &done.summary)?;
    }
    Ok(done)
}

/// Pretty JSON into `path`, via a temporary file that only replaces it when complete.
pub(crate) fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<PathBuf> {
    let (p, mut w) = PendingFile::create_writer(path)?;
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
