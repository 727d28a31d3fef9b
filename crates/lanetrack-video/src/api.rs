//! The library's front door: [`Pipeline`] does to one video what `lanetrack run` does.
//!
//! A run is described once, by the [`Pipeline`] builder; [`Pipeline::plan`] checks it and loads
//! its files into an immutable [`RunPlan`], and [`RunPlan::execute`] opens the input, creates
//! the outputs as `PendingFile`s (so a failed run leaves nothing behind), runs the threaded
//! pipeline and moves the finished files into place. Each frame's [`FrameRecord`] can be handed
//! to a closure or any [`FrameSink`] as it is produced, in frame order. The binary is a thin
//! layer over this: flags, signals, progress bars and exit codes stay there.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::camera::CameraModel;
use crate::config::Config;
use crate::hough::DetectorKind;
use crate::pipeline::{Fault, OutputView, Progress};
use crate::plot::PlotFormat;
use crate::report::{FrameRecord, FrameSink, Summary};
use crate::video::{EncodeSettings, InputDamage};
use crate::view::{AutoWarpOptions, HFOV_DEG_RANGE};
use camera::CameraSource;
use lanetrack_core::range::check_setting;
use threads::ffmpeg_threads;

mod camera;
mod error;
mod execute;
mod live;
mod plan;
mod stop;
mod threads;
mod warp;
pub use error::RunError;
pub use plan::{RunPlan, READ_TIMEOUT_S_RANGE};
pub use threads::{MAX_THREADS, THREADS_RANGE};
pub use warp::{auto_record, WarpMode};

/// What a finished (or gracefully stopped) run did.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// The numbers `--summary` writes.
    pub summary: Summary,
    /// Damage met in the input (also in `summary.input_damage`, as text).
    pub damage: Vec<InputDamage>,
    /// Things the caller should show the user that did not stop the run (a rescaled camera).
    pub warnings: Vec<String>,
    /// Where the JSON Lines report went, when one was asked for.
    pub report: Option<PathBuf>,
    /// The bird's-eye view the run used (`None` for the straight-lane detector): with the run's
    /// other `[warp]` settings, what `--save-warp` writes. When the camera moved during the
    /// file, the view of its beginning (the later ones are in `summary.warp.reestimated`).
    pub warp: Option<crate::lane::config::WarpConfig>,
}

impl RunSummary {
    /// Stopped early by the stop flag or the progress callback; the outputs hold the frames done.
    pub fn interrupted(&self) -> bool {
        self.summary.interrupted
    }

    /// The input was cut off or could not be read to its end: what could be read was processed
    /// and kept, but the run is not a success.
    pub fn input_cut_short(&self) -> bool {
        self.damage.iter().any(|d| d.kind.cuts_input_short())
    }
}

enum ConfigSource {
    Value(Box<Config>),
    File(PathBuf),
}

/// A sink the caller keeps (to read it back after the run).
struct Borrowed<'a>(&'a mut dyn FrameSink);

impl FrameSink for Borrowed<'_> {
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        self.0.frame(record)
    }
}

/// One video through the whole lane-tracking pipeline, configured step by step.
///
/// Nothing is opened until [`run`](Self::run). Without [`output`](Self::output) no video is
/// written (every number is still computed; encoding and the picture-only work are skipped); without [`camera`](Self::camera) frames are not
/// undistorted; without [`config`](Self::config) the built-in settings apply.
///
/// ```
/// use lanetrack_video::Pipeline;
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// # let clip = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/sample.mp4");
/// # let camera = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/udacity_camera.toml");
/// let mut offsets = Vec::new();
/// let done = Pipeline::new(clip)
///     .camera_file(camera)
///     .threads(2)
///     .on_frame(|rec| offsets.push(rec.offset_m))
///     .run()?;
/// assert_eq!(done.summary.frames, 125);
/// assert_eq!(offsets.len(), 125);
/// // The tracker locks on within the first second of this clip.
/// assert!(offsets[25..].iter().all(|o| o.is_some()));
/// # Ok(())
/// # }
/// ```
pub struct Pipeline<'a> {
    input: PathBuf,
    output: Option<PathBuf>,
    report: Option<PathBuf>,
    plot: Option<PathBuf>,
    camera: Option<CameraSource>,
    config: ConfigSource,
    threads: Option<usize>,
    decode_threads: usize,
    cpu_limit: Option<usize>,
    encode: EncodeSettings,
    debug_view: bool,
    view: OutputView,
    detector: Option<DetectorKind>,
    warp_mode: WarpMode,
    auto_opts: AutoWarpOptions,
    stream: Option<usize>,
    sinks: Vec<Box<dyn FrameSink + 'a>>,
    stop: Option<&'a AtomicBool>,
    read_timeout: Option<std::time::Duration>,
    progress: Option<&'a dyn Progress>,
    realtime: bool,
    reconnect: bool,
}

impl<'a> Pipeline<'a> {
    /// A run on `input` (any file FFmpeg reads) with every setting at its default.
    pub fn new(input: impl Into<PathBuf>) -> Self {
        Pipeline {
            input: input.into(),
            output: None,
            report: None,
            plot: None,
            camera: None,
            config: ConfigSource::Value(Box::default()),
            threads: None,
            decode_threads: 0,
            cpu_limit: None,
            encode: EncodeSettings::default(),
            debug_view: false,
            view: OutputView::default(),
            detector: None,
            warp_mode: WarpMode::default(),
            auto_opts: AutoWarpOptions::default(),
            stream: None,
            sinks: Vec::new(),
            stop: None,
            read_timeout: None,
            progress: None,
            realtime: false,
            reconnect: false,
        }
    }

    /// Write the annotated video (H.264 MP4) here.
    pub fn output(mut self, path: impl Into<PathBuf>) -> Self {
        self.output = Some(path.into());
        self
    }

    /// Write one record per frame here (`docs/report.md`): JSON Lines for `.jsonl`, CSV for
    /// `.csv`; `-` writes JSON Lines to standard output, each line flushed as its frame is done.
    pub fn report(mut self, path: impl Into<PathBuf>) -> Self {
        self.report = Some(path.into());
        self
    }

    /// Plot offset, radius and confidence over time here (`.png` or `.svg`).
    pub fn plot(mut self, path: impl Into<PathBuf>) -> Self {
        self.plot = Some(path.into());
        self
    }

    /// Undistort and measure with this camera (scaled to the video if calibrated at another size
    /// of the same aspect ratio).
    pub fn camera(mut self, model: CameraModel) -> Self {
        self.camera = Some(CameraSource::Model(model));
        self
    }

    /// The same, loaded from a camera file (lanetrack TOML, OpenCV YAML/XML, ROS camera_info).
    pub fn camera_file(mut self, path: impl Into<PathBuf>) -> Self {
        self.camera = Some(CameraSource::File(path.into()));
        self
    }

    /// A camera model loaded from `path` by the caller (once for several runs, say): as
    /// [`camera`](Self::camera), with messages naming the file.
    pub fn camera_loaded(mut self, path: impl AsRef<Path>, model: CameraModel) -> Self {
        let name = path.as_ref().display().to_string();
        self.camera = Some(CameraSource::Named(model, name));
        self
    }

    /// Lane-finding and tracking settings.
    pub fn config(mut self, config: Config) -> Self {
        self.config = ConfigSource::Value(Box::new(config));
        self
    }

    /// The same, loaded from a TOML file (`docs/config.md`).
    pub fn config_file(mut self, path: impl Into<PathBuf>) -> Self {
        self.config = ConfigSource::File(path.into());
        self
    }

    /// Worker threads for the per-frame stage. Default: available cores.
    pub fn threads(mut self, n: usize) -> Self {
        self.threads = Some(n);
        self
    }

    /// Use about `n` cores (`None`, the default: all of them): at most `n` stages compute at
    /// once, and FFmpeg's decoder and libx264 get the threads their automatic settings would
    /// pick for `n` cores (one each for one core), unless set otherwise. The
    /// stages are threads joined by queues, so without a bound even one worker runs beside the
    /// decoder, the tracker and the encoder.
    pub fn cpu_limit(mut self, n: Option<usize>) -> Self {
        self.cpu_limit = n;
        self
    }

    /// FFmpeg's decoding threads (0, the default: FFmpeg's automatic count, about one per core;
    /// a run that writes no video and has no [`Self::cpu_limit`] gets more, since decoding is
    /// then its critical path). Bound them when several pipelines share the cores.
    pub fn decode_threads(mut self, n: usize) -> Self {
        self.decode_threads = n;
        self
    }

    /// Encoder settings (preset, quality, audio copy).
    pub fn encode(mut self, settings: EncodeSettings) -> Self {
        self.encode = settings;
        self
    }

    /// Decode video stream `index` of the input (its index in the file, as ffprobe counts)
    /// instead of the one with the most pixels.
    pub fn stream(mut self, index: Option<usize>) -> Self {
        self.stream = index;
        self
    }

    /// Which lane detector runs; `None` (the default) takes the config's `[hough] detector`.
    pub fn detector(mut self, kind: Option<DetectorKind>) -> Self {
        self.detector = kind;
        self
    }

    /// Which bird's-eye view to use (default: the config's trapezoid if it has one, else one
    /// estimated from the video before the first frame).
    pub fn warp_mode(mut self, mode: WarpMode) -> Self {
        self.warp_mode = mode;
        self
    }

    /// The horizontal field of view assumed for an estimated view without a camera model,
    /// degrees (default [`crate::view::auto::DEFAULT_HFOV_DEG`]).
    pub fn fov_deg(mut self, deg: f64) -> Self {
        self.auto_opts.hfov_deg = deg;
        self
    }

    /// Which picture the video shows (default [`OutputView::Original`], the footage as
    /// recorded with the overlay carried through the lens model); the same picture without a
    /// camera model.
    pub fn view(mut self, view: OutputView) -> Self {
        self.view = view;
        self
    }

    /// Draw thumbnails of the mask and the bird's-eye search into the video.
    pub fn debug_view(mut self, on: bool) -> Self {
        self.debug_view = on;
        self
    }

    /// Call `f` with each frame's record, in frame order, from the pipeline's tracking thread.
    pub fn on_frame(mut self, mut f: impl FnMut(&FrameRecord) + Send + 'a) -> Self {
        self.sinks.push(Box::new(move |r: &FrameRecord| {
            f(r);
            Ok(())
        }));
        self
    }

    /// Hand each record to `sink` too (a fallible callback: an error ends the run). The caller
    /// keeps the sink and can read it after the run.
    pub fn sink(mut self, sink: &'a mut dyn FrameSink) -> Self {
        self.sinks.push(Box::new(Borrowed(sink)));
        self
    }

    /// Stop gracefully when this flag becomes true (e.g. from a signal handler): reading stops,
    /// the frames already read are finished and the outputs are kept, valid. Stopped before the
    /// first frame, no output is written; stopped before the input is open (the flag already set
    /// when the run starts, or a live input that has sent nothing yet), the run ends with
    /// [`VideoError::OpenStopped`](crate::video::VideoError::OpenStopped) and writes nothing.
    pub fn stop_flag(mut self, stop: &'a AtomicBool) -> Self {
        self.stop = Some(stop);
        self
    }

    /// End the input when a single read waits longer than `timeout` for data (a live stream
    /// whose sender stopped; connecting counts as a read): the frames read until then are
    /// finished and kept, and the damage records it ([`DamageKind::TimedOut`](crate::video::DamageKind),
    /// so [`RunSummary::input_cut_short`] is true). Default: reads wait as long as it takes (the
    /// stop flag still ends them).
    pub fn read_timeout(mut self, timeout: Option<std::time::Duration>) -> Self {
        self.read_timeout = timeout;
        self
    }

    /// Hand frames on no faster than their timestamps say, so a file plays as a camera would
    /// send it; like a live stream's, a frame that finds the pipeline full is then dropped
    /// (reported as such) rather than waited for.
    pub fn realtime(mut self, on: bool) -> Self {
        self.realtime = on;
        self
    }

    /// Open a live stream URL again when its connection drops (its end, read errors, or
    /// [`Self::read_timeout`] without data) and go on; the gaps are in the summary's
    /// `live.reconnects`. No effect on other inputs.
    pub fn reconnect(mut self, on: bool) -> Self {
        self.reconnect = on;
        self
    }

    /// Told about every finished frame; it can also stop the run.
    pub fn progress(mut self, progress: &'a dyn Progress) -> Self {
        self.progress = Some(progress);
        self
    }

    /// Run to the end of the input (or until stopped) and move the outputs into place: the
    /// same as [`plan`](Self::plan) and then [`RunPlan::execute`].
    ///
    /// # Errors
    /// A bad setting, an input that cannot be opened, an output that cannot be created, or a
    /// failure while processing (the root cause, naming the file). On error no output file is
    /// left behind.
    pub fn run(self) -> Result<RunSummary, RunError> {
        self.plan()?.execute()
    }
}

impl<'a> Pipeline<'a> {
    /// Check every setting and load the files the run needs, without opening the input or
    /// creating any output.
    ///
    /// # Errors
    /// A setting out of range, an output that would overwrite the input, a plot path of an
    /// unknown kind, or a config or camera file that cannot be read.
    pub fn plan(self) -> Result<RunPlan<'a>, RunError> {
        let threads = match self.threads {
            Some(n) => {
                check_setting("threads", n as f64, THREADS_RANGE)?;
                n
            }
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        };
        if let Some(n) = self.cpu_limit {
            check_setting("cpu_limit", n as f64, THREADS_RANGE)?;
        }
        check_setting("fov_deg", self.auto_opts.hfov_deg, HFOV_DEG_RANGE)?;
        if let Some(t) = self.read_timeout {
            check_setting("read_timeout", t.as_secs_f64(), READ_TIMEOUT_S_RANGE)?;
        }
        if let Some(out) = &self.output {
            if same_file(&self.input, out) {
                return Err(RunError::OutputIsInput(out.clone()));
            }
        }
        if let Some(p) = &self.plot {
            PlotFormat::from_path(p)?;
        }
        let config = match self.config {
            ConfigSource::Value(c) => *c,
            ConfigSource::File(p) => Config::load(&p)?,
        };
        let camera = match self.camera {
            None => None,
            Some(CameraSource::Model(m)) => Some((m, "camera".to_string())),
            Some(CameraSource::Named(m, name)) => Some((m, name)),
            Some(CameraSource::File(p)) => {
                let m = CameraModel::load(&p).map_err(|e| RunError::CameraFile(Box::new(e)))?;
                Some((m, p.display().to_string()))
            }
        };
        let (mut decode_threads, mut encode) = (self.decode_threads, self.encode);
        if let Some(n) = self.cpu_limit {
            let (decode, x264) = ffmpeg_threads(n);
            if decode_threads == 0 {
                decode_threads = decode;
            }
            if encode.threads == 0 {
                encode.threads = x264;
            }
        }
        let detector = self.detector.unwrap_or(config.hough.detector);
        let estimate_view = detector == DetectorKind::Birdseye
            && match self.warp_mode {
                WarpMode::Auto => true,
                WarpMode::Config => false,
                WarpMode::ConfigElseAuto => !config.warp_src_given,
            };
        let auto_opts = AutoWarpOptions {
            lane_width_m: config.lane.warp.lane_width_m,
            ..self.auto_opts
        };
        Ok(RunPlan {
            numbers_only: decode_threads == 0 && self.cpu_limit.is_none() && self.output.is_none(),
            input: self.input,
            output: self.output,
            report: self.report,
            plot: self.plot,
            camera,
            config,
            detector,
            estimate_view,
            auto_opts,
            threads,
            cpu_limit: self.cpu_limit,
            decode_threads,
            encode,
            debug_view: self.debug_view,
            view: self.view,
            stream: self.stream,
            sinks: self.sinks,
            stop: self.stop,
            read_timeout: self.read_timeout,
            progress: self.progress,
            fault: Fault::from_env(),
            realtime: self.realtime,
            reconnect: self.reconnect,
        })
    }
}

/// "frame 12 (byte 3456): corrupt packet".
pub fn describe_damage(d: &InputDamage) -> String {
    match d.byte_pos {
        Some(pos) => format!("frame {} (byte {pos}): {}", d.at_frame, d.message),
        None => format!("frame {}: {}", d.at_frame, d.message),
    }
}

/// Both paths name the same existing file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

#[cfg(test)]
mod tests;
