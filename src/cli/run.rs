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
use lanetrack::config::Config;
use lanetrack::hough::DetectorKind;
use lanetrack::output::PendingFile;
use lanetrack::pipeline::{self, Fault, Processing, Progress, RunOptions};
use lanetrack::report::{JsonLines, Summary};
use lanetrack::video::{EncodeSettings, VideoReader, VideoWriter, X264_PRESETS};

/// The bundled sample clip (first 5 s of the Udacity project video, MIT licence).
pub const SAMPLE_CLIP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sample.mp4");

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack run                      # the bundled sample clip\n  \
    lanetrack run drive.mp4 -o drive.lanes.mp4 --report drive.jsonl\n  \
    lanetrack run drive.mp4 --no-video --summary speed.json   # throughput only"
)]
pub struct RunArgs {
    /// Input video (any format FFmpeg reads). Default: the bundled sample clip.
    pub input: Option<PathBuf>,
    /// Output video. Default: <input-stem>.lanes.mp4 in the current directory.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Write one JSON object per frame (JSON Lines) to this file.
    #[arg(long, value_name = "FRAMES.jsonl")]
    pub report: Option<PathBuf>,
    /// Write the run summary (frames, fps, per-stage times) as JSON to this file.
    #[arg(long, value_name = "SUMMARY.json")]
    pub summary: Option<PathBuf>,
    /// Run every stage except encoding (to measure processing throughput).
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
    /// Worker threads for per-frame work. Default: available cores.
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
    /// No progress bar and no final report line.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Flags checked and resolved into what the run needs, before anything is opened.
struct Plan {
    input: PathBuf,
    output: Option<PathBuf>,
    threads: usize,
    encode: EncodeSettings,
}

fn plan(args: &RunArgs) -> anyhow::Result<Plan> {
    let input = args
        .input
        .clone()
        .unwrap_or_else(|| PathBuf::from(SAMPLE_CLIP));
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
        Some(n) if n > 256 => usage!("invalid --threads {n} (expected at most 256)"),
        Some(n) => n,
        None => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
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
    let encode = EncodeSettings {
        preset: args.preset.clone(),
        crf: args.crf,
        copy_audio: !args.no_audio,
    };
    Ok(Plan {
        input,
        output,
        threads,
        encode,
    })
}

fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or("out".into());
    PathBuf::from(format!("{stem}.lanes.mp4"))
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// indicatif bar on stderr, only when it is a terminal.
struct Bar(ProgressBar);

impl Progress for Bar {
    fn frame_done(&self, frames_done: u64) -> bool {
        self.0.set_position(frames_done);
        true
    }
}

/// Which signal asked us to stop (0: none), for the exit code.
static SIGNAL: AtomicUsize = AtomicUsize::new(0);

fn install_signal_handlers(stop: &Arc<AtomicBool>) -> anyhow::Result<()> {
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

pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let plan = plan(&args)?;
    let config = match &args.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    let reader = VideoReader::open(&plan.input)?;
    let info = reader.info().clone();

    // Outputs are created before the first frame, so a bad path fails at once, and written to
    // temporary files that only replace the targets when the run succeeds.
    let pending_video = plan.output.as_deref().map(PendingFile::new).transpose()?;
    let writer = match &pending_video {
        Some(p) => Some(VideoWriter::create(
            p.temp_path(),
            p.target(),
            &info,
            Some(reader.input()),
            &plan.encode,
        )?),
        None => None,
    };
    let (pending_report, mut report) = match &args.report {
        Some(path) => {
            let (p, w) = PendingFile::create_writer(path)?;
            let w: Box<dyn std::io::Write + Send> = Box::new(w);
            (Some(p), Some(JsonLines::new(w)))
        }
        None => (None, None),
    };

    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handlers(&stop)?;
    let camera_path = match (&args.camera, &args.input) {
        (Some(p), _) => Some(p.clone()),
        (None, None) => Some(PathBuf::from(super::SAMPLE_CAMERA)),
        (None, Some(_)) => None,
    };
    let camera = camera_path
        .as_deref()
        .map(|p| super::load_camera(p, info.width, info.height))
        .transpose()?;
    let processing = Processing::new(&info, camera.as_ref(), &config.lane, &config.tracker)
        .with_context(|| format!("set up lane processing for {}", plan.input.display()))?;
    let detector = args.detector.unwrap_or(config.hough.detector);
    let mut processing = processing
        .with_detector(detector, &config.hough)
        .with_context(|| {
            format!(
                "set up the {detector:?} detector for {}",
                plan.input.display()
            )
        })?;
    processing.debug_view = args.debug_view;
    let opts = RunOptions {
        threads: plan.threads,
        stop: Some(&stop),
        fault: Fault::from_env(),
    };

    let show_bar = !args.quiet && std::io::stderr().is_terminal();
    let bar = if show_bar {
        ProgressBar::new(info.frames_hint.unwrap_or(0))
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} frames {per_sec} ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let progress = Bar(bar);

    let result = pipeline::run(
        reader,
        writer,
        &processing,
        report
            .as_mut()
            .map(|r| r as &mut dyn lanetrack::report::FrameSink),
        &opts,
        &progress,
    );
    progress.0.finish_and_clear();
    let result = result.with_context(|| format!("processing {}", plan.input.display()))?;

    // Success (or a graceful stop): move the files into place.
    let output = pending_video.map(|p| p.commit()).transpose()?;
    if let (Some(p), Some(r)) = (pending_report, report) {
        r.into_inner()
            .with_context(|| format!("write report {}", p.target().display()))?;
        p.commit()?;
    }
    let wall_s = result.wall.as_secs_f64();
    let fps = result.frames as f64 / wall_s.max(1e-9);
    let summary = Summary {
        input: plan.input.display().to_string(),
        output: output.as_ref().map(|p| p.display().to_string()),
        frames: result.frames,
        wall_s,
        fps,
        stages: result.stages.clone(),
        threads: plan.threads,
        width: info.width,
        height: info.height,
        interrupted: result.interrupted,
        input_damage: result.damage.iter().map(describe_damage).collect(),
    };
    if let Some(path) = &args.summary {
        let (p, mut w) = PendingFile::create_writer(path)?;
        serde_json::to_writer_pretty(&mut w, &summary)
            .with_context(|| format!("write summary {}", path.display()))?;
        std::io::Write::flush(&mut w)
            .with_context(|| format!("write summary {}", path.display()))?;
        drop(w);
        p.commit()?;
    }
    if !args.quiet {
        print_summary(&summary);
    }
    for d in &summary.input_damage {
        eprintln!("lanetrack: warning: {}: {d}", plan.input.display());
    }
    if result.interrupted {
        let code = match SIGNAL.load(Ordering::SeqCst) as i32 {
            signal_hook::consts::SIGTERM => 143,
            _ => 130,
        };
        eprintln!(
            "lanetrack: interrupted after {} frames; the output holds them",
            result.frames
        );
        return Ok(ExitCode::from(code));
    }
    // A cut-off or unreadable input is an error even though what could be read was kept.
    if result
        .damage
        .iter()
        .any(|d| d.message.contains("ends early") || d.message.starts_with("read error"))
    {
        eprintln!(
            "lanetrack: error: {}: input is damaged or truncated; the {} frames read were processed",
            plan.input.display(),
            result.frames
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn describe_damage(d: &lanetrack::video::InputDamage) -> String {
    match d.byte_pos {
        Some(pos) => format!("frame {} (byte {pos}): {}", d.at_frame, d.message),
        None => format!("frame {}: {}", d.at_frame, d.message),
    }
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
}
