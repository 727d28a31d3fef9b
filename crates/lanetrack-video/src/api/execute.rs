//! [`RunPlan::execute`]: open the input, create the outputs as [`PendingFile`]s (so a failed run
//! leaves nothing behind), settle the view, run the threaded pipeline and move the finished
//! files into place. Every setting was checked when the plan was made.

use std::time::Instant;

use super::camera;
use super::error::RunError;
use super::live;
use super::plan::RunPlan;
use super::stop;
use super::threads::numbers_only_decode_threads;
use super::warp::{self, Chosen};
use super::{describe_damage, RunSummary};
use crate::camera::CameraModel;
use crate::hough::DetectorKind;
use crate::output::PendingFile;
use crate::pipeline::{self, NoProgress, Processing, RunOptions};
use crate::plot::{self, PlotSeries};
use crate::report::{LaneStats, LiveSummary, ReportFile, Summary, Tee, WarpOrigin};
use crate::video::{ReadWatch, VideoReader, VideoWriter};

/// The run's input, opened, and its outputs, created but not yet in place.
struct Opened {
    reader: VideoReader,
    pending_video: Option<PendingFile>,
    writer: Option<VideoWriter>,
    report: Option<ReportFile>,
}

/// What the pipeline did, and what its records fed.
struct Ran {
    result: pipeline::RunResult,
    stats: LaneStats,
    series: Option<PlotSeries>,
    first: live::FirstRecord,
    report: Option<ReportFile>,
}

impl RunPlan<'_> {
    /// Run to the end of the input (or until stopped) and move the outputs into place.
    ///
    /// # Errors
    /// An input that cannot be opened, an output that cannot be created, or a failure while
    /// processing (the root cause, naming the file). On error no output file is left behind.
    pub fn execute(self) -> Result<RunSummary, RunError> {
        let watch = ReadWatch::new(self.read_timeout);
        let Some(stop) = self.stop else {
            return self.execute_watched(watch);
        };
        stop::forwarded(stop, &watch.clone(), || self.execute_watched(watch))
    }

    fn execute_watched(mut self, watch: ReadWatch) -> Result<RunSummary, RunError> {
        let started = Instant::now();
        let mut opened = self.open(watch)?;
        let info = opened.reader.info().clone();
        let mut warnings = Vec::new();
        let camera = match self.camera.take() {
            Some((model, name)) => camera::scaled(model, &name, &info, &mut warnings)?,
            None => None,
        };
        let chosen = match (self.detector, self.estimate_view) {
            (DetectorKind::Birdseye, true) => warp::estimate(
                &self.auto_opts,
                &mut opened.reader,
                &self.config,
                camera.as_ref(),
                (self.threads, self.stop),
                &mut warnings,
            )?,
            (DetectorKind::Birdseye, false) => warp::configured(&self.config),
            // The straight-lane detector has no bird's-eye view.
            _ => Chosen::default(),
        };
        if let Some(first) = &chosen.first {
            self.config.lane.warp = first.clone();
        }
        let view_known_s = started.elapsed().as_secs_f64();
        let processing = self.processing(&info, camera.as_ref(), &chosen)?;
        let live_input = self.realtime || !VideoReader::can_reopen(&self.input);
        let Ran {
            result,
            stats,
            series,
            first,
            report,
        } = self.run_pipeline(
            opened.reader,
            opened.writer,
            opened.report,
            &processing,
            started,
        )?;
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
        let keep = !(result.interrupted && result.frames == 0);
        let output = opened
            .pending_video
            .filter(|_| keep)
            .map(PendingFile::commit)
            .transpose()?;
        let report_path = report
            .filter(|_| keep)
            .map(ReportFile::commit)
            .transpose()?;
        if let (Some(path), Some(series), true) = (&self.plot, &series, keep) {
            let title = self.input.file_name().unwrap_or_default().to_string_lossy();
            plot::write_plot(path, series, &title)?;
        }
        let wall_s = result.wall.as_secs_f64();
        let buffered = chosen.buffered;
        let summary = Summary {
            input: self.input.display().to_string(),
            input_file: crate::report::InputFile::of(&self.input),
            output: output.as_ref().map(|p| p.display().to_string()),
            frames: result.frames,
            wall_s,
            fps: result.frames as f64 / wall_s.max(1e-9),
            stages: result.stages,
            threads: self.threads,
            width: info.width,
            height: info.height,
            video_stream: info.stream_description.clone(),
            rotation: info.rotation,
            interrupted: result.interrupted,
            input_damage: result.damage.iter().map(describe_damage).collect(),
            lane: Some(stats.finish()),
            warp: chosen.record,
            latency: result.latency,
            live: live_input.then(|| LiveSummary {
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
            warp: (self.detector == DetectorKind::Birdseye).then(|| self.config.lane.warp.clone()),
        })
    }

    /// Open the input and create the outputs: before the first frame, so a bad path fails at
    /// once, and as temporary files that only replace the targets when the run succeeds; but
    /// for a live input, or when asked, the video is a fragmented MP4 written in place, so a
    /// run killed outright still leaves what it recorded.
    fn open(&mut self, watch: ReadWatch) -> Result<Opened, RunError> {
        let (numbers_only, asked) = (self.numbers_only, self.decode_threads);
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
                reader.info(),
                Some(reader.input()),
                &self.encode,
            )?),
            None => None,
        };
        let report = self.report.as_deref().map(ReportFile::create).transpose()?;
        Ok(Opened {
            reader,
            pending_video,
            writer,
            report,
        })
    }

    /// The per-frame processing for this video and view (no lane at all when no road was
    /// found for the view).
    fn processing(
        &self,
        info: &crate::video::VideoInfo,
        camera: Option<&CameraModel>,
        chosen: &Chosen,
    ) -> Result<Processing, RunError> {
        let (config, detector) = (&self.config, self.detector);
        let mut processing = Processing::new(info, camera, config, detector, self.view)
            .and_then(|p| p.with_later_views(info, camera, config, detector, &chosen.later))
            .map_err(|source| RunError::Processing {
                input: self.input.clone(),
                source,
            })?;
        processing.debug_view = self.debug_view;
        if let Some(w) = chosen
            .record
            .as_ref()
            .filter(|w| w.source == WarpOrigin::NoRoad)
        {
            let why = w.note.as_deref().unwrap_or("no road found");
            processing = processing.without_lane(format!("no view: {why}"));
        }
        Ok(processing)
    }

    /// Run the threaded pipeline, one pass over its records feeding the report file, the
    /// summary's statistics, the plot and the caller's sinks.
    fn run_pipeline(
        &mut self,
        reader: VideoReader,
        writer: Option<VideoWriter>,
        mut report: Option<ReportFile>,
        processing: &Processing,
        started: Instant,
    ) -> Result<Ran, RunError> {
        let opts = RunOptions {
            threads: self.threads,
            cpu_limit: self.cpu_limit,
            stop: self.stop,
            fault: self.fault.take(),
            realtime: self.realtime,
            drop_when_behind: self.realtime || VideoReader::is_live_stream(&self.input),
        };
        let progress = self.progress.unwrap_or(&NoProgress);
        progress.start(reader.info().frames_hint);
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
        let result = pipeline::run(reader, writer, processing, Some(&mut tee), &opts, progress)
            .map_err(|source| RunError::Pipeline {
                input: self.input.clone(),
                source,
            })?;
        drop(tee);
        Ok(Ran {
            result,
            stats,
            series,
            first,
            report,
        })
    }
}
