//! Which bird's-eye view a run uses: the configured one, or one estimated from the video
//! before the first frame ([`crate::view`]; another from each place the camera moved for good;
//! a stream's from its first seconds, held in memory and then processed), and the summary's
//! record of it.

use std::path::Path;

use super::error::RunError;
use crate::camera::CameraModel;
use crate::config::Config;
use crate::lane::config::WarpConfig;
use crate::report::{Reestimate, WarpOrigin, WarpRecord};
use crate::video::{Buffered, VideoReader};
use crate::view::{
    sample_stream, video_views, views_from, AutoWarp, AutoWarpOptions, SamplePlan, VideoViewError,
    ViewError, ViewEstimator, ViewSegment,
};

/// Which bird's-eye view a run uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WarpMode {
    /// The config's `[warp] src` when it has one, else estimated from the video (the default).
    #[default]
    ConfigElseAuto,
    /// Estimated from the video even when the config has a trapezoid (`--warp auto`).
    Auto,
    /// The config's `[warp]` (or the built-in one) as it is, never estimated (`--warp config`).
    Config,
}

impl std::str::FromStr for WarpMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(WarpMode::Auto),
            "config" => Ok(WarpMode::Config),
            _ => Err(format!("invalid warp {s:?} (expected auto or config)")),
        }
    }
}

/// The views a run uses after its first, each from its start time (seconds of the stream), in
/// order: one per place where the camera moved for good.
pub(super) type LaterViews = Vec<(f64, WarpConfig)>;

/// The view a run uses ([`estimate`] or [`configured`]; none for the straight-lane detector).
#[derive(Default)]
pub(super) struct Chosen {
    /// The view of the file's beginning, when it was estimated (else the config's is used).
    pub first: Option<WarpConfig>,
    pub record: Option<WarpRecord>,
    pub later: LaterViews,
    /// What a stream's lookahead held in memory while its view was estimated.
    pub buffered: Option<Buffered>,
}

/// The config's view, as it is.
pub(super) fn configured(config: &Config) -> Chosen {
    Chosen {
        record: Some(WarpRecord::fixed(WarpOrigin::Config, &config.lane.warp)),
        ..Chosen::default()
    }
}

/// The run's bird's-eye view estimated from the video before the first frame (so the lane is
/// there from the first frame on; nothing needs processing twice), with the views estimated
/// again where the camera moved (each announced in `warnings`). A file is sampled by readers of
/// its own, spread over it; a stream that can be read only once (standard input, a FIFO, a live
/// URL) is sampled from its first seconds through the run's `reader`, which then gives those
/// frames again from the first. An estimate that finds no road says so in `warnings` and the
/// record ([`WarpOrigin::NoRoad`]), and the run then measures no lane. The estimate runs on the
/// run's `budget` of threads and gives up once its stop flag is set.
pub(super) fn estimate(
    opts: &AutoWarpOptions,
    reader: &mut VideoReader,
    config: &Config,
    camera: Option<&CameraModel>,
    budget: (usize, Option<&std::sync::atomic::AtomicBool>),
    warnings: &mut Vec<String>,
) -> Result<Chosen, RunError> {
    let input = reader.path().to_path_buf();
    let info = reader.info().clone();
    let started = std::time::Instant::now();
    // A trapezoid reaching outside the picture cannot be warped from: treat it as no road
    // rather than failing the run on a range check of a view the user never wrote.
    let inside = |est: &AutoWarp| {
        let src = est.warp.src;
        if src.iter().flatten().all(|v| (0.0..=1.0).contains(v)) {
            Ok(())
        } else {
            Err(ViewError::OutsidePicture(src))
        }
    };
    let mut estimator = ViewEstimator::new(
        info.width,
        info.height,
        &config.lane.warp,
        &config.hough,
        opts,
    )
    .camera_focal(camera.map(|c| c.fx))
    .threads(budget.0);
    let reopenable = VideoReader::can_reopen(&input);
    // A stream's samples are in memory once read, and the estimate from them takes a fraction
    // of a second: a stop while its first seconds were read still processes what was held,
    // which needs their view, so only a file's estimate (sampling it is the long part) stops.
    if let (Some(stop), true) = (budget.1, reopenable) {
        estimator = estimator.stop_flag(stop);
    }
    let plan = SamplePlan {
        stream: Some(info.stream_index),
        ..SamplePlan::default()
    };
    let (estimate, buffered) = if reopenable {
        let views = video_views(&estimator, &input, &plan, camera, &inside);
        (views, None)
    } else {
        // Read once: its first seconds are sampled through the run's own reader and kept, to
        // be decoded again by the run.
        let (sampled, buffered) =
            sample_stream(reader, &plan, camera, budget.1).map_err(|e| RunError::View {
                input: input.clone(),
                source: VideoViewError::Video(e),
            })?;
        let views = views_from(&estimator, &sampled, &inside).map_err(VideoViewError::View);
        (views, buffered)
    };
    let secs = started.elapsed().as_secs_f64();
    let (first, record, later) = record_views(estimate, secs, &input, config, warnings)?;
    Ok(Chosen {
        first,
        record: Some(record),
        later,
        buffered,
    })
}

/// The first of the views estimated, and the record of them all; or the record of none found.
fn record_views(
    estimate: Result<Vec<ViewSegment>, VideoViewError>,
    secs: f64,
    input: &Path,
    config: &Config,
    warnings: &mut Vec<String>,
) -> Result<(Option<WarpConfig>, WarpRecord, LaterViews), RunError> {
    match estimate {
        Ok(segments) => {
            let mut later = Vec::new();
            let mut first = None::<WarpConfig>;
            let mut record = None::<WarpRecord>;
            for seg in segments {
                match (&mut record, seg.moved) {
                    (Some(first), Some(m)) => {
                        first.reestimated.push(Reestimate {
                            from_s: seg.from_s,
                            moved_between_s: [m.between_s.0, m.between_s.1],
                            vp_shift_px: [m.shift_px.0, m.shift_px.1],
                            view: WarpRecord {
                                estimate_s: None,
                                ..auto_record(&seg.estimate, secs)
                            },
                        });
                        later.push((seg.from_s, seg.estimate.warp));
                    }
                    _ => {
                        first = Some(seg.estimate.warp.clone());
                        record = Some(auto_record(&seg.estimate, secs));
                    }
                }
            }
            let record = record.ok_or(RunError::View {
                input: input.to_path_buf(),
                source: ViewError::NoFrames.into(),
            })?;
            warnings.extend(
                record
                    .reestimate_lines()
                    .into_iter()
                    .map(|l| format!("{}: {l}", input.display())),
            );
            Ok((first, record, later))
        }
        Err(VideoViewError::Video(source)) => Err(RunError::View {
            input: input.to_path_buf(),
            source: VideoViewError::Video(source),
        }),
        // No road, or a frame too small to look for one: the run goes on and measures no lane
        // (the built-in view, made for the Udacity camera, would draw one with wrong metres on
        // any other), and says so.
        Err(VideoViewError::View(e)) => {
            warnings.push(format!(
                "{}: {e}; no lane is measured (a [warp] in --config, or `lanetrack \
                 calibrate-warp`, sets the view)",
                input.display()
            ));
            let mut r = WarpRecord::fixed(WarpOrigin::NoRoad, &config.lane.warp);
            r.note = Some(e.to_string());
            r.estimate_s = Some(secs);
            Ok((None, r, Vec::new()))
        }
    }
}

/// The summary's record of an estimated view.
pub fn auto_record(est: &AutoWarp, estimate_s: f64) -> WarpRecord {
    let (vx, vy) = est.vanishing_point;
    let mut r = WarpRecord::fixed(WarpOrigin::Auto, &est.warp);
    r.vanishing_point = Some([vx, vy]);
    r.vp_spread_px = Some([est.vp_spread_px.0, est.vp_spread_px.1]);
    r.horizon_row = Some(vy);
    r.bonnet_row = Some(est.bonnet_row);
    r.length_from = Some(
        match est.length_source {
            crate::view::LengthSource::Dashes => "dashes",
            crate::view::LengthSource::FocalLength => "focal_length",
        }
        .to_string(),
    );
    r.focal_px = Some(est.focal_px);
    r.frames_sampled = Some(est.frames_sampled);
    r.frames_used = Some(est.frames_used);
    r.estimate_s = Some(estimate_s);
    r
}
