//! `lanetrack run`: the main job.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use super::usage;
use lanetrack::api::{same_file, MAX_THREADS};
use lanetrack::hough::DetectorKind;
use lanetrack::output::PendingFile;
use lanetrack::pipeline::{Fault, Progress};
use lanetrack::plot::PlotFormat;
use lanetrack::report::{ReportFormat, Summary};
use lanetrack::video::{EncodeSettings, X264_PRESETS};
use lanetrack::{Pipeline, RunSummary};

/// The bundled sample clip (first 5 s of the Udacity project video, MIT licence).
pub const SAMPLE_CLIP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sample.mp4");

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack run                      # the bundled sample clip\n  \
    lanetrack run drive.mp4 -o drive.lanes.mp4 --report drive.jsonl\n  \
    lanetrack run drive.mp4 --report drive.csv --plot drive.png --summary drive.json\n  \
    lanetrack run drive.mp4 --no-video --summary speed.json   # throughput only\n  \
    lanetrack run clips/ -o out/ --camera camera.toml          # batch: every video in clips/\n  \
    lanetrack run a.mp4 b.mov -o out/ --report 'reports/{name}.jsonl' --jobs 2"
)]
pub struct RunArgs {
    /// Input videos or directories of videos (any format FFmpeg reads). Default: the bundled
    /// sample clip.
    #[arg(value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Output video. Default: <input-stem>.lanes.mp4 in the current directory. In a batch: the
    /// output directory (created if missing; default: the current directory).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write one record per frame to this file: JSON Lines (.jsonl) or CSV (.csv). In a batch:
    /// a directory, or a path with {name} in it (default: OUTDIR/{name}.jsonl).
    #[arg(long, value_name = "FRAMES.jsonl|.csv")]
    pub report: Option<PathBuf>,
    /// Plot offset, radius and confidence over time, lost stretches shaded (.png or .svg). In a
    /// batch: a directory (one NAME.png each), or a path with {name} in it.
    #[arg(long, value_name = "PLOT.png|.svg")]
    pub plot: Option<PathBuf>,
    /// Write the run summary (frames, fps, per-stage times, lane statistics) as JSON to this
    /// file. In a batch: a
    /// directory, or a path with {name} in it (default: OUTDIR/{name}.summary.json).
    #[arg(long, value_name = "SUMMARY.json")]
    pub summary: Option<PathBuf>,
    /// Batch only: the overall summary (each file's status, frames, fps, error; totals).
    /// Default: OUTDIR/batch.json.
    #[arg(long, value_name = "FILE")]
    pub batch_summary: Option<PathBuf>,
    /// Batch only: files processed at the same time; --threads is shared among them.
    /// Default: one per two cores.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Compute every number (report, summary) but write no video: skips encoding and the
    /// picture-only work (lens correction of the whole frame, drawing).
    #[arg(long)]
    pub no_video: bool,
    /// Drop the audio streams instead of copying them.
    #[arg(long)]
    pub no_audio: bool,
    /// x264 preset.
    #[arg(long, default_value = "veryfast", value_name = "P")]
    pub preset: String,
    /// x264 constant rate factor (0 = lossless, 51 = worst).
    #[arg(long, default_value_t = 20.0, value_name = "N")]
    pub crf: f32,
    /// Cores to use: N workers for the per-frame work, at most N stages computing at once, and
    /// FFmpeg's automatic thread counts for N cores in the decoder and libx264 (in a batch:
    /// shared among the files running at once). Default: all cores, unbounded.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Camera calibration (lanetrack TOML, OpenCV YAML/XML or ROS camera_info): frames are
    /// undistorted and distances measured with it. Default: none, except for the bundled sample,
    /// which uses the bundled Udacity calibration.
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Lane-finding and tracking settings (TOML; see docs/config.md). Default: built-in values.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Lane detector: `birdseye` (bird's-eye view, curves, radius) or `hough` (Canny + Hough
    /// straight lines and a turn hint; faster). Default: `[hough] detector` of --config, else
    /// birdseye.
    #[arg(long, value_name = "birdseye|hough")]
    pub detector: Option<DetectorKind>,
    /// Add thumbnails of the binary mask and the bird's-eye view with search windows and fits.
    #[arg(long)]
    pub debug_view: bool,
    /// No progress bars and no final report lines (errors are still printed).
    #[arg(short, long)]
    pub quiet: bool,
}

/// Settings shared by every input of a run, checked before anything is opened.
pub(crate) struct Common {
    /// Worker threads of the whole run (a batch splits them among its jobs).
    pub threads: usize,
    pub encode: EncodeSettings,
}

/// One input and where its results go: everything [`run_one`] needs besides the flags.
pub(crate) struct Job {
    pub input: PathBuf,
    pub output: Option<PathBuf>,
    pub report: Option<PathBuf>,
    pub plot: Option<PathBuf>,
    pub summary: Option<PathBuf>,
    pub camera: Option<PathBuf>,
    pub threads: usize,
    /// Bound on the cores the run uses (`Pipeline::cpu_limit`); `None`: all of them.
    pub cpu_limit: Option<usize>,
}

pub(crate) fn common(args: &RunArgs) -> anyhow::Result<Common> {
    if !X264_PRESETS.contains(&args.preset.as_str()) {
        usage!(
            "invalid --preset {:?} (expected one of: {})",
            args.preset,
            X264_PRESETS.join(", ")
        );
    }
    if !(0.0..=51.0).contains(&args.crf) {
        usage!("invalid --crf {} (expected 0 to 51)", args.crf);
    }
    let threads = match args.threads {
        Some(0) => usage!("invalid --threads 0 (expected at least 1)"),
        Some(n) if n > MAX_THREADS => {
            usage!("invalid --threads {n} (expected at most {MAX_THREADS})")
        }
        Some(n) => n,
        None => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
    let encode = EncodeSettings {
        preset: args.preset.clone(),
        crf: args.crf,
        copy_audio: !args.no_audio,
        threads: 0,
    };
    Ok(Common { threads, encode })
}

/// The one job of a single-input run: the flags name the files, as they always have.
fn single_job(args: &RunArgs, threads: usize) -> anyhow::Result<Job> {
    let input = args
        .inputs
        .first()
        .cloned()
        .unwrap_or_else(|| PathBuf::from(SAMPLE_CLIP));
    let output = if args.no_video {
        None
    } else {
        let out = args
            .output
            .clone()
            .unwrap_or_else(|| default_output(&input));
        if same_file(&input, &out) {
            usage!(
                "{}: output would overwrite the input; choose another -o",
                out.display()
            );
        }
        Some(out)
    };
    if let Some(p) = &args.report {
        check_report_path(p)?;
    }
    if let Some(p) = &args.plot {
        check_plot_path(p)?;
    }
    // The bundled sample comes with its camera.
    let camera = match (&args.camera, args.inputs.is_empty()) {
        (Some(p), _) => Some(p.clone()),
        (None, true) => Some(PathBuf::from(super::SAMPLE_CAMERA)),
        (None, false) => None,
    };
    Ok(Job {
        input,
        output,
        report: args.report.clone(),
        plot: args.plot.clone(),
        summary: args.summary.clone(),
        camera,
        threads,
        // An explicit --threads bounds the whole run: the stages, the decoder and libx264.
        cpu_limit: args.threads,
    })
}

/// An unknown report extension is a usage error, found before anything is opened.
pub(crate) fn check_report_path(p: &Path) -> anyhow::Result<()> {
    match ReportFormat::from_path(p) {
        Ok(_) => Ok(()),
        Err(e) => usage!("invalid --report: {e}"),
    }
}

/// Likewise for the plot.
pub(crate) fn check_plot_path(p: &Path) -> anyhow::Result<()> {
    match PlotFormat::from_path(p) {
        Ok(_) => Ok(()),
        Err(e) => usage!("invalid --plot: {e}"),
    }
}

fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or("out".into());
    PathBuf::from(format!("{stem}.lanes.mp4"))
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

/// Which signal asked us to stop (0: none), for the exit code.
static SIGNAL: AtomicUsize = AtomicUsize::new(0);

pub(crate) fn install_signal_handlers(stop: &Arc<AtomicBool>) -> anyhow::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    // A file-size limit (ulimit -f) must surface as a write error we can clean up after, not
    // kill the process with SIGXFSZ and leave a temporary file behind.
    // SAFETY: setting a signal's disposition to SIG_IGN has no preconditions.
    unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_IGN) };
    for sig in [SIGINT, SIGTERM] {
        // A second signal while stopping exits at once (exit code 1), for a user who means it.
        signal_hook::flag::register_conditional_shutdown(sig, 1, Arc::clone(stop))
            .context("install signal handler")?;
        signal_hook::flag::register(sig, Arc::clone(stop)).context("install signal handler")?;
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe {
            signal_hook::low_level::register(sig, move || {
                SIGNAL.store(sig as usize, Ordering::SeqCst)
            })
        }
        .context("install signal handler")?;
    }
    Ok(())
}

/// Exit code for a run stopped by a signal: 128 + the signal, like a shell.
pub(crate) fn interrupted_exit_code() -> ExitCode {
    match SIGNAL.load(Ordering::SeqCst) as i32 {
        signal_hook::consts::SIGTERM => ExitCode::from(143),
        _ => ExitCode::from(130),
    }
}

pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let batch = args.inputs.len() > 1 || args.inputs.iter().any(|p| p.is_dir());
    if batch {
        return super::batch::run(&args);
    }
    if args.batch_summary.is_some() || args.jobs.is_some() {
        usage!("--batch-summary and --jobs are for several inputs or a directory");
    }
    let common = common(&args)?;
    let job = single_job(&args, common.threads)?;
    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handlers(&stop)?;

    let show_bar = !args.quiet && std::io::stderr().is_terminal();
    let bar = if show_bar {
        ProgressBar::new(0)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(frame_bar_style(
        "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} frames {per_sec} ETA {eta}",
    ));
    let progress = Bar(bar);
    let result = run_one(&args, &common, &job, &stop, &progress);
    progress.0.finish_and_clear();
    let done = result?;

    for w in &done.warnings {
        eprintln!("lanetrack: warning: {w}");
    }
    if !args.quiet {
        print_summary(&done.summary);
    }
    for d in &done.summary.input_damage {
        eprintln!("lanetrack: warning: {}: {d}", job.input.display());
    }
    if done.interrupted() {
        match done.summary.frames {
            0 => eprintln!("lanetrack: interrupted before the first frame; no output written"),
            n => eprintln!("lanetrack: interrupted after {n} frames; the output holds them"),
        }
        return Ok(interrupted_exit_code());
    }
    // A cut-off or unreadable input is an error even though what could be read was kept.
    if done.input_cut_short() {
        eprintln!(
            "lanetrack: error: {}: input is damaged or truncated; the {} frames read were processed",
            job.input.display(),
            done.summary.frames
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// Process one input as the flags say and write its summary: the whole per-input path, shared by
/// single runs and batches.
///
/// # Errors
/// Anything that stops this input; no output of it is left behind.
pub(crate) fn run_one(
    args: &RunArgs,
    common: &Common,
    job: &Job,
    stop: &AtomicBool,
    progress: &dyn Progress,
) -> anyhow::Result<RunSummary> {
    let mut pipeline = Pipeline::new(&job.input)
        .threads(job.threads)
        .cpu_limit(job.cpu_limit)
        .encode(common.encode.clone())
        .debug_view(args.debug_view)
        .detector(args.detector)
        .stop_flag(stop)
        .progress(progress)
        .fault(Fault::from_env());
    if let Some(p) = &args.config {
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

fn print_summary(s: &Summary) {
    let out = s
        .output
        .as_deref()
        .map(|o| format!(" -> {o}"))
        .unwrap_or_default();
    eprintln!(
        "lanetrack: {} frames in {:.2} s ({:.1} fps){out}",
        s.frames, s.wall_s, s.fps
    );
    let stages: Vec<String> = s
        .stages
        .iter()
        .map(|(k, v)| format!("{k} {:.2}", v.ms_per_frame))
        .collect();
    eprintln!("lanetrack: ms/frame per stage: {}", stages.join(", "));
    if let Some(l) = &s.lane {
        eprintln!("lanetrack: {}", l.one_line());
    }
}
