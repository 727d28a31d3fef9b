//! `lanetrack run` with several inputs or a directory: each file of the [`BatchPlan`] through
//! [`run_one`], several at once, a bar per running file plus one for the batch, and `batch.json`
//! at the end.
//!
//! A file that fails is recorded and the batch goes on; a signal stops every running file
//! gracefully (their outputs stay valid) and starts no new one.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget};

use super::job::{frame_bar_style, run_one, write_json, Bar};
use super::plan::{BatchPlan, Job, Settings};
use super::signals::{install_signal_handlers, interrupted_exit_code};
use super::turn::Turn;
use crate::cli::error_chain;
use lanetrack::batch::{BatchSummary, FileEntry, FileStatus};
use lanetrack::RunSummary;

fn create_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot create directory: {e}", dir.display()))
}

// Over 120 lines: the files run --jobs at a time on scoped threads that share the stop flag,
// the progress bars and the batch summary they fill in.
pub(crate) fn run(settings: &Settings, plan: &BatchPlan) -> anyhow::Result<ExitCode> {
    for w in &plan.warnings {
        eprintln!("lanetrack: warning: {w}");
    }
    for d in &plan.dirs {
        create_dir(d)?;
    }
    let (planned, names, scale) = (&plan.jobs, &plan.names, &plan.scale);
    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handlers(&stop)?;
    let multi = if !settings.quiet && std::io::stderr().is_terminal() {
        MultiProgress::new()
    } else {
        MultiProgress::with_draw_target(ProgressDrawTarget::hidden())
    };
    let overall = multi.add(ProgressBar::new(planned.len() as u64));
    overall.set_style(frame_bar_style(
        "[{elapsed_precise}] {wide_bar} {pos}/{len} files done",
    ));
    let name_width = names.iter().map(|n| n.chars().count()).max().unwrap_or(0);

    let started = Instant::now();
    let next = AtomicUsize::new(0);
    let entries: Mutex<Vec<Option<FileEntry>>> = Mutex::new(vec![None; planned.len()]);
    std::thread::scope(|s| {
        for _ in 0..plan.parallel {
            s.spawn(|| loop {
                if stop.load(Ordering::SeqCst) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(job) = planned.get(i) else { break };
                let bar = multi.insert_before(&overall, ProgressBar::new(0));
                bar.set_style(frame_bar_style(&format!(
                    "{{prefix:{name_width}}} {{wide_bar}} {{pos}}/{{len}} frames {{per_sec}} ETA {{eta}}"
                )));
                bar.set_prefix(names[i].clone());
                let progress = Bar(bar);
                // The pipeline turns its stages' panics into errors; this catches one in the
                // set-up around it, so a bug met by one file still cannot stop the batch.
                let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    scale.run_job(job, |job| run_one(settings, job, &stop, &progress))
                }))
                .unwrap_or_else(|p| {
                    let why = p
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| p.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "unknown panic".into());
                    Turn::Ran(Box::new(Err(anyhow::anyhow!(
                        "{}: internal error: {why}",
                        job.input.display()
                    ))))
                });
                progress.0.finish_and_clear();
                multi.remove(&progress.0);
                let mut entry = match result {
                    Turn::Ran(r) => entry_for(job, &names[i], *r),
                    Turn::Skipped(why) => {
                        let mut e = FileEntry::new(&job.input, &names[i], FileStatus::Skipped);
                        e.summary = job.summary.as_ref().map(|p| p.display().to_string());
                        e.skipped_because = Some(why);
                        e
                    }
                };
                scale.fix_entry(&mut entry);
                multi.suspend(|| report_file(settings.quiet, &entry, i, planned.len()));
                overall.inc(1);
                let mut stored = entries.lock().unwrap_or_else(|p| p.into_inner());
                stored[i] = Some(entry);
            });
        }
    });
    overall.finish_and_clear();

    // A poisoned lock still holds every entry stored before the panic.
    let entries = entries.into_inner().unwrap_or_else(|p| p.into_inner());
    let entries: Vec<FileEntry> = entries
        .into_iter()
        .zip(planned)
        .zip(names)
        .map(|((e, job), name)| {
            e.unwrap_or_else(|| FileEntry::new(&job.input, name, FileStatus::NotStarted))
        })
        .collect();
    let summary = BatchSummary::new(
        entries,
        started.elapsed().as_secs_f64(),
        plan.parallel,
        plan.threads_per_file,
    )
    .with_shard(scale.shard_info(plan.batch_files));
    let path = write_json(&plan.batch_summary, &summary)?;
    let path = match scale.publish_batch_summary(&path)? {
        Some(url) => PathBuf::from(url),
        None => path,
    };
    let t = &summary.totals;
    if !settings.quiet {
        eprintln!(
            "lanetrack: {} of {} files done ({} skipped, {} failed, {} damaged), {} frames in \
             {:.2} s ({:.1} fps); batch summary: {}",
            t.ok + t.skipped,
            t.files,
            t.skipped,
            t.failed,
            t.damaged,
            t.frames,
            t.wall_s,
            t.fps,
            path.display()
        );
    }
    if summary.interrupted {
        eprintln!(
            "lanetrack: interrupted: {} files stopped part-way (their outputs hold the frames \
             done), {} not started",
            t.interrupted, t.not_started
        );
        return Ok(interrupted_exit_code());
    }
    Ok(if summary.all_ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// One file's result as a batch-summary entry.
fn entry_for(job: &Job, name: &str, result: anyhow::Result<RunSummary>) -> FileEntry {
    let done = match result {
        Ok(d) => d,
        // Stopped while it was being opened: nothing of it was read, as for the files after it.
        Err(e) if stopped_while_opening(&e) => {
            return FileEntry::new(&job.input, name, FileStatus::NotStarted);
        }
        Err(e) => {
            let mut entry = FileEntry::new(&job.input, name, FileStatus::Failed);
            entry.error = Some(error_chain(&e));
            return entry;
        }
    };
    let status = if done.interrupted() {
        FileStatus::Interrupted
    } else if done.input_cut_short() {
        FileStatus::Damaged
    } else {
        FileStatus::Ok
    };
    let mut entry = FileEntry::new(&job.input, name, status);
    let s = &done.summary;
    entry.frames = s.frames;
    entry.wall_s = s.wall_s;
    entry.fps = s.fps;
    entry.output = s.output.clone();
    entry.report = done.report.as_ref().map(|p| p.display().to_string());
    entry.summary = job.summary.as_ref().map(|p| p.display().to_string());
    entry.input_damage = s.input_damage.clone();
    entry.warnings = done.warnings;
    entry
}

fn stopped_while_opening(e: &anyhow::Error) -> bool {
    matches!(
        e.downcast_ref::<lanetrack::RunError>(),
        Some(lanetrack::RunError::Video(
            lanetrack::video::VideoError::OpenStopped { .. }
        ))
    )
}

/// The line printed when a file finishes (failures even with --quiet: they are errors).
fn report_file(quiet: bool, e: &FileEntry, i: usize, n: usize) {
    let tag = format!("[{}/{n}] {}:", i + 1, e.input);
    for w in &e.warnings {
        eprintln!("lanetrack: warning: {tag} {w}");
    }
    match e.status {
        FileStatus::Failed => {
            // Most errors already start with the file's name; do not say it twice.
            let why = e.error.as_deref().unwrap_or("failed");
            let tag = if why.contains(&e.input) {
                format!("[{}/{n}]", i + 1)
            } else {
                tag
            };
            eprintln!("lanetrack: error: {tag} {why} (skipped)")
        }
        FileStatus::Damaged => eprintln!(
            "lanetrack: error: {tag} input is damaged or truncated; the {} frames read were \
             processed ({})",
            e.frames,
            e.input_damage.join("; ")
        ),
        _ if quiet => {}
        FileStatus::Skipped => eprintln!(
            "lanetrack: {tag} skipped: {}",
            e.skipped_because.as_deref().unwrap_or("done before")
        ),
        _ => {
            let out = e
                .output
                .as_deref()
                .map(|o| format!(" -> {o}"))
                .unwrap_or_default();
            let stopped = if e.status == FileStatus::Interrupted {
                " (interrupted)"
            } else {
                ""
            };
            eprintln!(
                "lanetrack: {tag} {} frames in {:.2} s ({:.1} fps){out}{stopped}",
                e.frames, e.wall_s, e.fps
            );
        }
    }
}
