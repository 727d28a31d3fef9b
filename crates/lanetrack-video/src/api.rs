//! The library's front door: [`Pipeline`] does to one video what `lanetrack run` does.
//!
//! It opens the input, creates the outputs as [`PendingFile`]s (so a failed run leaves nothing
//! behind), loads the camera and the config, sets up the processing (the run's
//! `crate::detector`), runs the threaded pipeline and moves the finished files into place. Each frame's [`FrameRecord`] can be
//! handed to a closure or any [`FrameSink`] as it is produced, in frame order. The binary is a
//! thin layer over this: flags, signals, progress bars and exit codes stay there.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::camera::CameraModel;
use crate::config::Config;
use crate::hough::DetectorKind;
use crate::output::PendingFile;
use crate::pipeline::{self, Fault, NoProgress, OutputView, Processing, Progress, RunOptions};
use crate::plot::{self, PlotFormat, PlotSeries};
use crate::report::{FrameRecord, FrameSink, LaneStats, LiveSummary, ReportFile, Summary, Tee};
use crate::video::{EncodeSettings, InputDamage, VideoReader, VideoWriter};
use crate::view::AutoWarpOptions;
use camera::CameraSource;

mod camera;
mod error;
mod live;
mod stop;
mod threads;
mod warp;
pub use error::RunError;
pub use threads::MAX_THREADS;
use threads::{ffmpeg_threads, numbers_only_decode_threads};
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
    fault: Option<Fault>,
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
            fault: None,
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

    /// Test hook: make a stage fail at a frame (see [`Fault`]).
    #[doc(hidden)]
    pub fn fault(mut self, fault: Option<Fault>) -> Self {
        self.fault = fault;
        self
    }

    /// Run to the end of the input (or until stopped) and move the outputs into place.
    ///
    /// # Errors
    /// A bad setting, an input that cannot be opened, an output that cannot be created, or a
    /// failure while processing (the root cause, naming the file). On error no output file is
    /// left behind.
    pub fn run(self) -> Result<RunSummary, RunError> {
        let watch = crate::video::ReadWatch::new(self.read_timeout);
        let Some(stop) = self.stop else {
            return self.run_watched(watch);
        };
        stop::forwarded(stop, &watch.clone(), || self.run_watched(watch))
    }

    // Over 120 lines: it checks the settings, loads the files, chooses the view and runs the
    // pipeline; a run validated once into a plan that is only executed is where this is to go.
    fn run_watched(mut self, watch: crate::video::ReadWatch) -> Result<RunSummary, RunError> {
        let started = std::time::Instant::now();
        let threads = match self.threads {
            Some(n) if n == 0 || n > MAX_THREADS => return Err(RunError::Threads(n)),
            Some(n) => n,
            None => std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
        };
        if let Some(out) = &self.output {
            if same_file(&self.input, out) {
                return Err(RunError::OutputIsInput(out.clone()));
            }
        }
        if let Some(p) = &self.plot {
            PlotFormat::from_path(p)?;
        }
        let config = match &self.config {
            ConfigSource::Value(c) => (**c).clone(),
            ConfigSource::File(p) => Config::load(p)?,
        };
        let cpu_limit = match self.cpu_limit {
            Some(n) if n == 0 || n > MAX_THREADS => return Err(RunError::Threads(n)),
            limit => limit,
        };
        if let Some(n) = cpu_limit {
            let (decode, encode) = ffmpeg_threads(n);
            if self.decode_threads == 0 {
                self.decode_threads = decode;
            }
            if self.encode.threads == 0 {
                self.encode.threads = encode;
            }
        }
        let numbers_only = self.decode_threads == 0 && cpu_limit.is_none() && self.output.is_none();
        let asked = self.decode_threads;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let mut reader = VideoReader::open_watched(
            &self.input,
            |size| {
                if numbers_only {
                    numbers_only_decode_threads(cores, size)
                } else {
                    asked
                }
            },
            self.stream,
            watch,
        )?;
        if self.output.is_none() || !self.encode.copy_audio {
            // Audio that is not written is not read either (nor can it stop the video).
            reader.without_audio();
        }
        reader.reconnect_on_drop(self.reconnect);
        let info = reader.info().clone();

        // Outputs are created before the first frame, so a bad path fails at once, and written
        // to temporary files that only replace the targets when the run succeeds; but for a
        // live input, or when asked, the video is a fragmented MP4 written in place, so a run
        // killed outright still leaves what it recorded.
        self.encode.fragmented |= !VideoReader::can_reopen(&self.input);
        let pending_video = match (&self.output, self.encode.fragmented) {
            (Some(p), true) => Some(PendingFile::in_place(p)?),
            (Some(p), false) => Some(PendingFile::new(p)?),
            (None, _) => None,
        };
        let writer = match &pending_video {
            Some(p) => Some(VideoWriter::create(
                p.temp_path(),
                p.target(),
                &info,
                Some(reader.input()),
                &self.encode,
            )?),
            None => None,
        };
        let mut report = self.report.as_deref().map(ReportFile::create).transpose()?;

        let mut warnings = Vec::new();
        let camera = camera::load(self.camera.take(), &info, &mut warnings)?;
        let detector = self.detector.unwrap_or(config.hough.detector);
        let mut config = config;
        let (warp_record, later_views, buffered) = if detector == DetectorKind::Birdseye {
            let chosen = warp::choose_warp(
                self.warp_mode,
                &self.auto_opts,
                &mut reader,
                &mut config,
                camera.as_ref(),
                (threads, self.stop),
                &mut warnings,
            )?;
            (Some(chosen.record), chosen.later, chosen.buffered)
        } else {
            (None, Vec::new(), None)
        };
        let view_known_s = started.elapsed().as_secs_f64();
        let mut processing = Processing::new(&info, camera.as_ref(), &config, detector, self.view)
            .and_then(|p| {
                p.with_later_views(&info, camera.as_ref(), &config, detector, &later_views)
            })
            .map_err(|source| RunError::Processing {
                input: self.input.clone(),
                source,
            })?;
        processing.debug_view = self.debug_view;
        if let Some(w) = warp_record
            .as_ref()
            .filter(|w| w.source == crate::report::WarpOrigin::NoRoad)
        {
            let why = w.note.as_deref().unwrap_or("no road found");
            processing = processing.without_lane(format!("no view: {why}"));
        }
        let opts = RunOptions {
            threads,
            cpu_limit,
            stop: self.stop,
            fault: self.fault.take(),
            realtime: self.realtime,
            drop_when_behind: self.realtime || VideoReader::is_live_stream(&self.input),
        };
        let progress = self.progress.unwrap_or(&NoProgress);
        progress.start(info.frames_hint);

        // One pass over the records feeds the report file, the summary's statistics, the plot
        // and the caller's sinks.
        let mut stats = LaneStats::new();
        let mut series = self.plot.as_ref().map(|_| PlotSeries::new());
        let mut first = live::FirstRecord::new(started);
        let mut tee = Tee::new();
        tee.push(&mut stats);
        tee.push(&mut first);
        if let Some(r) = report.as_mut() {
            tee.push(r);
        }
        if let Some(s) = series.as_mut() {
            tee.push(s);
        }
        for s in self.sinks.iter_mut() {
            tee.push(s.as_mut());
        }
        let result = pipeline::run(reader, writer, &processing, Some(&mut tee), &opts, progress)
            .map_err(|source| RunError::Pipeline {
                input: self.input.clone(),
                source,
            })?;
        drop(tee);
        if let Some(n) = report.as_ref().and_then(ReportFile::reader_gone_at) {
            warnings.push(format!(
                "standard output (--report -) was closed by the program reading it at frame \
                 {n}; the report lines from there on were not written"
            ));
        }
        if result.frames == 0 && !result.interrupted {
            // The pending outputs are dropped, and so removed, on the way out.
            return Err(RunError::NoFrames {
                input: self.input.clone(),
                damage: result.damage,
            });
        }
        warnings.extend(
            result
                .warnings
                .iter()
                .map(|w| format!("{}: {w}", self.input.display())),
        );

        // Stopped before the first frame: there is nothing to keep, and an MP4 without a single
        // frame is not a playable video, so the outputs are dropped (and removed) instead.
        let (pending_video, report, series) = if result.interrupted && result.frames == 0 {
            (None, None, None)
        } else {
            (pending_video, report, series)
        };
        // Success (or a graceful stop): move the files into place.
        let output = pending_video.map(|p| p.commit()).transpose()?;
        let report_path = report.map(ReportFile::commit).transpose()?;
        if let (Some(path), Some(series)) = (&self.plot, &series) {
            let title = self.input.file_name().unwrap_or_default().to_string_lossy();
            plot::write_plot(path, series, &title)?;
        }
        let wall_s = result.wall.as_secs_f64();
        let summary = Summary {
            input: self.input.display().to_string(),
            input_file: crate::report::InputFile::of(&self.input),
            output: output.as_ref().map(|p| p.display().to_string()),
            frames: result.frames,
            wall_s,
            fps: result.frames as f64 / wall_s.max(1e-9),
            stages: result.stages,
            threads,
            width: info.width,
            height: info.height,
            video_stream: info.stream_description.clone(),
            rotation: info.rotation,
            interrupted: result.interrupted,
            input_damage: result.damage.iter().map(describe_damage).collect(),
            lane: Some(stats.finish()),
            warp: warp_record,
            latency: result.latency,
            live: (self.realtime || !VideoReader::can_reopen(&self.input)).then(|| LiveSummary {
                buffered: buffered.map(live::buffered_summary),
                view_known_s: buffered.map(|_| view_known_s),
                first_record_s: first.at_s(),
                dropped: result.dropped,
                reconnects: result.reconnects,
            }),
        };
        Ok(RunSummary {
            summary,
            damage: result.damage,
            warnings,
            report: report_path,
            warp: (detector == DetectorKind::Birdseye).then(|| config.lane.warp.clone()),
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
