//! `lanetrack run` with several inputs or a directory: each file through [`run_one`], several at
//! once, a bar per running file plus one for the batch, and `batch.json` at the end.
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

use super::run::{
    common, frame_bar_style, install_signal_handlers, interrupted_exit_code, run_one, write_json,
    Bar, Job, RunArgs,
};
use super::{error_chain, usage};
use lanetrack::api::same_file;
use lanetrack::batch::{
    expand_inputs, unique_names, BatchSummary, FileEntry, FileStatus, VIDEO_EXTENSIONS,
};
use lanetrack::RunSummary;

/// Default files at once: one per two cores. A single file already keeps about two cores busy
/// (workers plus the sequential track/render/encode stages and x264's own threads), so more jobs
/// than that only share the same cores.
fn default_jobs() -> usize {
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    (cores / 2).max(1)
}

/// Where one kind of per-file output goes: `flag` is a directory (existing, or ending in `/`) or
/// a template with `{name}`; absent, `OUTDIR/{name}{suffix}`.
fn per_file_target(
    flag: Option<&Path>,
    flag_name: &str,
    outdir: &Path,
    suffix: &str,
) -> anyhow::Result<Template> {
    let Some(p) = flag else {
        return Ok(Template::Dir(outdir.to_path_buf(), suffix.to_string()));
    };
    let s = p.to_string_lossy();
    if s.contains("{name}") {
        return Ok(Template::Pattern(s.into_owned()));
    }
    if p.is_dir() || s.ends_with('/') {
        return Ok(Template::Dir(p.to_path_buf(), suffix.to_string()));
    }
    usage!(
        "{flag_name} {}: with several inputs, give a directory or a path with {{name}} in it",
        p.display()
    )
}

enum Template {
    Dir(PathBuf, String),
    Pattern(String),
}

impl Template {
    fn path(&self, name: &str) -> PathBuf {
        match self {
            Template::Dir(d, suffix) => d.join(format!("{name}{suffix}")),
            Template::Pattern(p) => PathBuf::from(p.replace("{name}", name)),
        }
    }

    fn dir_to_create(&self) -> Option<&Path> {
        match self {
            Template::Dir(d, _) => Some(d),
            Template::Pattern(_) => None,
        }
    }
}

fn create_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot create directory: {e}", dir.display()))
}

/// Every output of the batch has its own path, and none is an input: found before anything runs.
fn check_distinct(jobs: &[Job], batch_summary: &Path) -> anyhow::Result<()> {
    let mut seen = std::collections::HashSet::new();
    let outputs = jobs
        .iter()
        .flat_map(|j| [&j.output, &j.report, &j.plot, &j.summary])
        .flatten()
        .chain(std::iter::once(&batch_summary.to_path_buf()))
        .cloned()
        .collect::<Vec<_>>();
    for out in &outputs {
        if !seen.insert(out.clone()) {
            usage!(
                "{}: two outputs of the batch would have this path",
                out.display()
            );
        }
        if let Some(j) = jobs.iter().find(|j| same_file(&j.input, out)) {
            usage!(
                "{}: output would overwrite the input {}",
                out.display(),
                j.input.display()
            );
        }
    }
    Ok(())
}

pub fn run(args: &RunArgs) -> anyhow::Result<ExitCode> {
    let common = common(args)?;
    let listed = expand_inputs(&args.inputs)?;
    if listed.files.is_empty() {
        let dirs: Vec<String> = listed
            .empty_dirs
            .iter()
            .map(|d| d.display().to_string())
            .collect();
        usage!(
            "{}: no video files in it (looked for .{})",
            dirs.join(", "),
            VIDEO_EXTENSIONS.join(" .")
        );
    }
    for d in &listed.empty_dirs {
        eprintln!("lanetrack: warning: {}: no video files in it", d.display());
    }
    for d in &listed.duplicates {
        eprintln!(
            "lanetrack: warning: {}: listed more than once, processed once",
            d.display()
        );
    }
    let inputs = listed.files;
    let jobs = match args.jobs {
        Some(0) => usage!("invalid --jobs 0 (expected at least 1)"),
        Some(n) => n,
        None => default_jobs(),
    }
    .min(inputs.len());
    let threads_per_file = (common.threads / jobs).max(1);
    // Files processed side by side share the cores, so each is bounded then (or when
    // --threads says so); one file at a time runs as a single run does.
    let cpu_limit = (jobs > 1 || args.threads.is_some()).then_some(threads_per_file);

    let outdir = args.output.clone().unwrap_or_else(|| PathBuf::from("."));
    if outdir.is_file() {
        usage!(
            "-o {}: with several inputs, -o is a directory",
            outdir.display()
        );
    }
    let report = per_file_target(args.report.as_deref(), "--report", &outdir, ".jsonl")?;
    if let Template::Pattern(p) = &report {
        super::run::check_report_path(Path::new(p))?;
    }
    // Plots only when asked for: a directory gets NAME.png each.
    let plot = match args.plot.as_deref() {
        Some(p) => {
            let t = per_file_target(Some(p), "--plot", &outdir, ".png")?;
            if let Template::Pattern(p) = &t {
                super::run::check_plot_path(Path::new(p))?;
            }
            Some(t)
        }
        None => None,
    };
    let summary = per_file_target(
        args.summary.as_deref(),
        "--summary",
        &outdir,
        ".summary.json",
    )?;
    let batch_summary = args
        .batch_summary
        .clone()
        .unwrap_or_else(|| outdir.join("batch.json"));
    let names = unique_names(&inputs);
    let planned: Vec<Job> = inputs
        .iter()
        .zip(&names)
        .map(|(input, name)| Job {
            input: input.clone(),
            output: (!args.no_video).then(|| outdir.join(format!("{name}.lanes.mp4"))),
            report: Some(report.path(name)),
            plot: plot.as_ref().map(|t| t.path(name)),
            summary: Some(summary.path(name)),
            camera: args.camera.clone(),
            threads: threads_per_file,
            cpu_limit,
        })
        .collect();
    check_distinct(&planned, &batch_summary)?;
    create_dir(&outdir)?;
    for d in [Some(&report), plot.as_ref(), Some(&summary)]
        .into_iter()
        .flatten()
        .filter_map(|t| t.dir_to_create())
    {
        create_dir(d)?;
    }

    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handlers(&stop)?;
    let multi = if !args.quiet && std::io::stderr().is_terminal() {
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
        for _ in 0..jobs {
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
                    run_one(args, &common, job, &stop, &progress)
                }))
                .unwrap_or_else(|p| {
                    let why = p
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| p.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "unknown panic".into());
                    Err(anyhow::anyhow!(
                        "{}: internal error: {why}",
                        job.input.display()
                    ))
                });
                progress.0.finish_and_clear();
                multi.remove(&progress.0);
                let entry = entry_for(job, &names[i], result);
                multi.suspend(|| report_file(args, &entry, i, planned.len()));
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
        .zip(&planned)
        .zip(&names)
        .map(|((e, job), name)| {
            e.unwrap_or_else(|| FileEntry::new(&job.input, name, FileStatus::NotStarted))
        })
        .collect();
    let summary = BatchSummary::new(
        entries,
        started.elapsed().as_secs_f64(),
        jobs,
        threads_per_file,
    );
    let path = write_json(&batch_summary, &summary)?;
    let t = &summary.totals;
    if !args.quiet {
        eprintln!(
            "lanetrack: {} of {} files done ({} failed, {} damaged), {} frames in {:.2} s \
             ({:.1} fps); batch summary: {}",
            t.ok,
            t.files,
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

/// The line printed when a file finishes (failures even with --quiet: they are errors).
fn report_file(args: &RunArgs, e: &FileEntry, i: usize, n: usize) {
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
        _ if args.quiet => {}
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
