//! `lanetrack run`'s flags checked and combined once into a [`Plan`]: the settings every input
//! shares and each input's [`Job`] (where its results go). Every usage error (exit code 2) is
//! found here, before anything is opened or written; the code that runs reads only the plan.

use std::path::{Path, PathBuf};

use super::args::RunArgs;
use super::clash;
use super::scale::Scale;
use crate::cli::{check_flag, usage};
use lanetrack::api::{same_file, READ_TIMEOUT_S_RANGE, THREADS_RANGE};
use lanetrack::batch::{unique_names, VIDEO_EXTENSIONS};
use lanetrack::camera::CameraModel;
use lanetrack::config::Config;
use lanetrack::hough::DetectorKind;
use lanetrack::plot::PlotFormat;
use lanetrack::report::ReportFormat;
use lanetrack::video::{EncodeSettings, X264_PRESETS};

/// The bundled sample clip (first 5 s of the Udacity project video, MIT licence).
pub const SAMPLE_CLIP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sample.mp4");

/// What every input of a run shares.
pub(crate) struct Settings {
    pub encode: EncodeSettings,
    /// `--config`, as named (for `--save-warp`) and loaded, once for every input.
    pub config: Option<(PathBuf, Config)>,
    /// `--camera` (or the bundled sample's), as named and loaded, once for every input.
    pub camera: Option<(PathBuf, CameraModel)>,
    pub detector: Option<DetectorKind>,
    pub warp: lanetrack::WarpMode,
    pub fov_deg: Option<f64>,
    /// `--save-warp` (one input only).
    pub save_warp: Option<PathBuf>,
    /// `--stream N`: the video stream to process (default: the one with the most pixels).
    pub stream: Option<usize>,
    pub debug_view: bool,
    /// `--view`: the picture the video shows.
    pub view: lanetrack::OutputView,
    pub quiet: bool,
    /// `--timeout`: how long one read may wait for data.
    pub read_timeout: Option<std::time::Duration>,
    /// `--realtime`: frames handed on at the input's frame rate.
    pub realtime: bool,
    /// `--reconnect`: a live stream is opened again when its connection drops.
    pub reconnect: bool,
}

/// One input and where its results go.
pub(crate) struct Job {
    pub input: PathBuf,
    pub output: Option<PathBuf>,
    pub report: Option<PathBuf>,
    pub plot: Option<PathBuf>,
    pub summary: Option<PathBuf>,
    pub threads: usize,
    /// Bound on the cores the run uses (`Pipeline::cpu_limit`); `None`: all of them.
    pub cpu_limit: Option<usize>,
}

/// Several inputs, or a directory of them.
pub(crate) struct BatchPlan {
    pub jobs: Vec<Job>,
    /// Each job's unique name (`NAME` in the output paths).
    pub names: Vec<String>,
    /// Files processed at once.
    pub parallel: usize,
    pub threads_per_file: usize,
    pub batch_summary: PathBuf,
    /// Output directories, created before the first file runs.
    pub dirs: Vec<PathBuf>,
    /// Said before the batch starts (empty directories, inputs listed twice).
    pub warnings: Vec<String>,
    /// This task's share of a sharded batch, and object storage around each file.
    pub scale: Scale,
    /// Inputs of the whole batch, of which `jobs` is this shard's share.
    pub batch_files: usize,
}

pub(crate) enum Work {
    Single(Job),
    // Boxed: with the s3 feature a batch plan carries its object-store settings, and the
    // one-file plan should not pay for them.
    Batch(Box<BatchPlan>),
}

/// A whole `lanetrack run`, validated.
pub(crate) struct Plan {
    pub settings: Settings,
    pub work: Work,
}

impl Plan {
    /// # Errors
    /// A usage error (exit code 2) for any flag value that cannot work, and for outputs that
    /// would collide or overwrite an input.
    pub fn new(args: RunArgs) -> anyhow::Result<Plan> {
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
            Some(n) => {
                check_flag("--threads", n as f64, THREADS_RANGE)?;
                n
            }
            None => std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
        };
        // Sharding, a manifest or --skip-existing make a batch even of one input; so does a
        // URL, which only a batch downloads and uploads.
        let batch = args.inputs.len() > 1
            || args.inputs.iter().any(|p| p.is_dir())
            || args.scale.any()
            || args
                .inputs
                .iter()
                .chain(&args.output)
                .any(|p| lanetrack::remote::is_url(&p.to_string_lossy()));
        if let Some(f) = args.fov {
            check_flag("--fov", f, lanetrack::view::HFOV_DEG_RANGE)?;
        }
        if let Some(t) = args.timeout {
            check_flag("--timeout", t, READ_TIMEOUT_S_RANGE)?;
        }
        let read_timeout = args.timeout.map(std::time::Duration::from_secs_f64);
        if batch && args.save_warp.is_some() {
            usage!("--save-warp is for one input (each file of a batch gets its own view)");
        }
        // The bundled sample comes with its camera.
        let camera = match (&args.camera, args.inputs.is_empty()) {
            (Some(p), _) => Some(p.clone()),
            (None, true) => Some(PathBuf::from(crate::cli::SAMPLE_CAMERA)),
            (None, false) => None,
        };
        let work = if batch {
            Work::Batch(Box::new(batch_plan(&args, threads)?))
        } else {
            if args.batch_summary.is_some() || args.jobs.is_some() {
                usage!("--batch-summary and --jobs are for several inputs or a directory");
            }
            Work::Single(single_job(&args, threads, camera.as_deref())?)
        };
        // Loaded once here, after every flag was checked: a batch reads them once for all its
        // files, and a bad file fails the run before any input is opened.
        let config = match args.config {
            Some(p) => {
                let c = Config::load(&p)?;
                Some((p, c))
            }
            None => None,
        };
        let camera = match camera {
            Some(p) => {
                let m = CameraModel::load(&p)?;
                Some((p, m))
            }
            None => None,
        };
        let settings = Settings {
            encode: EncodeSettings {
                preset: args.preset,
                crf: args.crf,
                copy_audio: !args.no_audio,
                threads: 0,
                fragmented: args.fragmented,
            },
            config,
            camera,
            detector: args.detector,
            warp: args.warp.unwrap_or_default(),
            fov_deg: args.fov,
            save_warp: args.save_warp,
            stream: args.stream,
            debug_view: args.debug_view,
            view: args.view.unwrap_or_default(),
            quiet: args.quiet,
            read_timeout,
            realtime: args.realtime,
            reconnect: args.reconnect,
        };
        Ok(Plan { settings, work })
    }
}

/// The one job of a single-input run: the flags name the files, as they always have.
fn single_job(args: &RunArgs, threads: usize, camera: Option<&Path>) -> anyhow::Result<Job> {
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
        Some(out)
    };
    if let Some(p) = &args.report {
        check_report_path(p)?;
    }
    if let Some(p) = &args.plot {
        check_plot_path(p)?;
    }
    let mut inputs = shared_inputs(args);
    inputs.add("input video", &input);
    if let Some(c) = camera {
        inputs.add("--camera", c);
    }
    let outputs = [
        ("-o", output.as_deref()),
        ("--report", args.report.as_deref()),
        ("--plot", args.plot.as_deref()),
        ("--summary", args.summary.as_deref()),
        ("--save-warp", args.save_warp.as_deref()),
    ];
    let outputs: Vec<(&str, &Path)> = outputs
        .into_iter()
        .filter_map(|(f, p)| p.map(|p| (f, p)))
        .collect();
    clash::check(&inputs, &outputs)?;
    Ok(Job {
        input,
        output,
        report: args.report.clone(),
        plot: args.plot.clone(),
        summary: args.summary.clone(),
        threads,
        // An explicit --threads bounds the whole run: the stages, the decoder and libx264.
        cpu_limit: args.threads,
    })
}

/// Default files at once: one per two cores. A single file already keeps about two cores busy
/// (workers plus the sequential track/render/encode stages and x264's own threads), so more jobs
/// than that only share the same cores.
fn default_parallel() -> usize {
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    (cores / 2).max(1)
}

// Over 120 lines: the batch's inputs are listed, given their shard, named (by their markers
// too), their outputs placed and checked against every input in one pass, each step feeding the
// next; a run validated once into one plan is where these steps are to go.
fn batch_plan(args: &RunArgs, threads: usize) -> anyhow::Result<BatchPlan> {
    let scale = Scale::new(args)?;
    let listed = scale.list_inputs(args)?;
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
    let mut warnings = Vec::new();
    for d in &listed.empty_dirs {
        warnings.push(format!("{}: no video files in it", d.display()));
    }
    for d in &listed.duplicates {
        warnings.push(format!(
            "{}: listed more than once, processed once",
            d.display()
        ));
    }
    let inputs = listed.files;
    // This task's share (all of them unless --shard); names and checks still cover the whole
    // batch, so every shard calls a file's outputs the same.
    let keep = scale.select(&inputs);
    let parallel = match args.jobs {
        Some(0) => usage!("invalid --jobs 0 (expected at least 1)"),
        Some(n) => n,
        None => default_parallel(),
    }
    .min(keep.len())
    .max(1);
    let threads_per_file = (threads / parallel).max(1);
    // Files processed side by side share the cores, so each is bounded then (or when
    // --threads says so); one file at a time runs as a single run does.
    let cpu_limit = (parallel > 1 || args.threads.is_some()).then_some(threads_per_file);

    let outdir = scale.local_outdir(args);
    if outdir.is_file() {
        usage!(
            "-o {}: with several inputs, -o is a directory",
            outdir.display()
        );
    }
    if args
        .report
        .as_deref()
        .is_some_and(lanetrack::report::is_stdout)
    {
        usage!("--report - (standard output) is for one input: a batch writes a report per file");
    }
    let report = per_file_target(args.report.as_deref(), "--report", &outdir, ".jsonl")?;
    if let Template::Pattern(p) = &report {
        check_report_path(Path::new(p))?;
    }
    // Plots only when asked for: a directory gets NAME.png each.
    let plot = match args.plot.as_deref() {
        Some(p) => {
            let t = per_file_target(Some(p), "--plot", &outdir, ".png")?;
            if let Template::Pattern(p) = &t {
                check_plot_path(Path::new(p))?;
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
        .unwrap_or_else(|| outdir.join(scale.batch_summary_name(args.scale.shard.is_some())));
    let mut names = unique_names(&inputs);
    if scale.skip_existing {
        names = scale.names_by_marker(&inputs, names, |n| summary.path(n))?;
    }
    let jobs: Vec<Job> = inputs
        .iter()
        .zip(&names)
        .map(|(input, name)| Job {
            input: input.clone(),
            output: (!args.no_video).then(|| outdir.join(format!("{name}.lanes.mp4"))),
            report: Some(report.path(name)),
            plot: plot.as_ref().map(|t| t.path(name)),
            summary: Some(summary.path(name)),
            threads: threads_per_file,
            cpu_limit,
        })
        .collect();
    check_distinct(&jobs, &batch_summary)?;
    let mut all_inputs = shared_inputs(args);
    for j in &jobs {
        all_inputs.add("input video", &j.input);
    }
    if let Some(c) = &args.camera {
        all_inputs.add("--camera", c);
    }
    let outputs: Vec<(&str, &Path)> = jobs
        .iter()
        .flat_map(|j| {
            [
                ("-o", &j.output),
                ("--report", &j.report),
                ("--plot", &j.plot),
                ("--summary", &j.summary),
            ]
        })
        .filter_map(|(f, p)| p.as_deref().map(|p| (f, p)))
        .chain(std::iter::once((
            "--batch-summary",
            batch_summary.as_path(),
        )))
        .collect();
    clash::check(&all_inputs, &outputs)?;
    let batch_files = jobs.len();
    let (jobs, names): (Vec<Job>, Vec<String>) = jobs
        .into_iter()
        .zip(names)
        .enumerate()
        .filter(|(i, _)| keep.binary_search(i).is_ok())
        .map(|(_, p)| p)
        .unzip();
    let mut dirs = vec![outdir.clone()];
    dirs.extend(
        [Some(&report), plot.as_ref(), Some(&summary)]
            .into_iter()
            .flatten()
            .filter_map(|t| t.dir_to_create().map(Path::to_path_buf)),
    );
    Ok(BatchPlan {
        jobs,
        names,
        parallel,
        threads_per_file,
        batch_summary,
        dirs,
        warnings,
        scale,
        batch_files,
    })
}

/// The inputs every job of the run reads besides its video: the config and the manifest.
fn shared_inputs(args: &RunArgs) -> clash::Inputs {
    let mut inputs = clash::Inputs::new();
    if let Some(c) = &args.config {
        inputs.add("--config", c);
    }
    if let Some(m) = &args.scale.inputs_from {
        inputs.add("--inputs-from manifest", Path::new(m));
    }
    inputs
}

/// An unknown report extension is a usage error, found before anything is opened.
fn check_report_path(p: &Path) -> anyhow::Result<()> {
    match ReportFormat::from_path(p) {
        Ok(_) => Ok(()),
        Err(e) => usage!("invalid --report: {e}"),
    }
}

/// Likewise for the plot.
fn check_plot_path(p: &Path) -> anyhow::Result<()> {
    match PlotFormat::from_path(p) {
        Ok(_) => Ok(()),
        Err(e) => usage!("invalid --plot: {e}"),
    }
}

fn default_output(input: &Path) -> PathBuf {
    let text = input.to_string_lossy();
    if text == "-" {
        return PathBuf::from("stdin.lanes.mp4");
    }
    // A URL's last path segment, without its query (presigned URLs carry long ones).
    let name = match text.split_once("://") {
        Some((_, rest)) => {
            let path = rest.split(['?', '#']).next().unwrap_or_default();
            PathBuf::from(path.rsplit('/').next().unwrap_or_default())
        }
        None => input.to_path_buf(),
    };
    let stem = name
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or("out".into());
    PathBuf::from(format!("{stem}.lanes.mp4"))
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
