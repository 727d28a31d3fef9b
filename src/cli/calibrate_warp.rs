//! `lanetrack calibrate-warp`: the bird's-eye warp for a new camera, from one straight-road
//! picture or from many frames of a video (the estimator `run` uses when no warp is configured,
//! with more frames, and the spread of their estimates printed).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::config::Config;
use lanetrack::lane::still::yuv420_from_rgb;
use lanetrack::output::PendingFile;
use lanetrack::view::{AutoWarpOptions, ViewEstimator};

#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  lanetrack calibrate-warp straight.jpg --camera camera.toml -o warp.toml\n  \
    lanetrack run drive.mp4 --camera camera.toml --config warp.toml"
)]
pub struct CalibrateWarpArgs {
    /// A picture (JPEG/PNG) of a straight, flat road with both lane lines visible, or a video
    /// (any other file): then frames spread over it are used.
    pub image: PathBuf,
    /// Video only: start sampling this many seconds into it. Default 0.
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    pub start: f64,
    /// Video only: sample this many seconds from --start. Default: to the end.
    #[arg(long, value_name = "S")]
    pub length: Option<f64>,
    /// Video only, without --camera: the horizontal field of view assumed, degrees. Default 60.
    #[arg(long, value_name = "DEG")]
    pub fov: Option<f64>,
    /// Camera model: the picture is undistorted first (recommended).
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Start from this config (its other settings are kept). Default: built-in values.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Where to write the config with the new [warp] section.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Length of one dash plus one gap of the dashed lane line, metres: the view's length along
    /// the road is measured from it when a dashed line shows at least two whole dashes. 12 suits
    /// US highways (10 ft + 30 ft) and the 3 m + 9 m of many other roads; German motorways use 18.
    #[arg(long, default_value_t = 12.0, value_name = "M")]
    pub dash_period_m: f64,
}

/// Extensions read as still pictures; anything else is opened as a video.
const STILL_EXTENSIONS: &[&str] = &["jpg", "jpeg", "png", "bmp", "tif", "tiff", "webp"];

pub fn run(args: CalibrateWarpArgs) -> anyhow::Result<ExitCode> {
    let mut config = match &args.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    let still = args
        .image
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| STILL_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
    if !still {
        return run_video(&args, config);
    }
    let img = image::open(&args.image)
        .with_context(|| format!("read picture {}", args.image.display()))?
        .to_rgb8();
    let mut frame = yuv420_from_rgb(
        &img,
        ColorInfo {
            matrix: Matrix::Bt601,
            full_range: true,
        },
    );
    if let Some(p) = &args.camera {
        let cam = super::load_camera(p, frame.width, frame.height)?;
        let mut und = frame.clone();
        lanetrack::camera::undistort_remap(&cam).apply(&frame, &mut und);
        frame = und;
    }
    if !(args.dash_period_m.is_finite() && (1.0..=100.0).contains(&args.dash_period_m)) {
        super::usage!(
            "invalid --dash-period-m {} (expected 1 to 100)",
            args.dash_period_m
        );
    }
    let opts = AutoWarpOptions {
        dash_period_m: args.dash_period_m,
        ..AutoWarpOptions::default()
    };
    let estimator = ViewEstimator::new(
        frame.width,
        frame.height,
        &config.lane.warp,
        &config.hough,
        &opts,
    );
    let est = estimator
        .straight_road(&frame)
        .with_context(|| format!("{}: cannot find the warp", args.image.display()))?;
    config.lane.warp = est.warp.clone();
    // Metres along the road: from the dashes seen in the new bird's-eye view when a dashed
    // line shows a clear period, as the automatic view measures them; else the starting
    // config's value stands (and says so).
    let warp = &mut config.lane.warp;
    let length = estimator
        .dash_length(&frame, warp)
        .with_context(|| format!("{}: the warp found is unusable", args.image.display()))?;
    match length {
        Some(m) if (5.0..=200.0).contains(&m) => {
            eprintln!(
                "lanetrack: view length {m:.1} m from the dashes (a period of {} m)",
                args.dash_period_m
            );
            warp.view_length_m = m;
        }
        _ => eprintln!(
            "lanetrack: no dashed line with a clear period in view; view_length_m stays {} m",
            warp.view_length_m
        ),
    }
    config
        .lane
        .validate()
        .with_context(|| format!("{}: the warp found is unusable", args.image.display()))?;
    let (vx, vy) = est.vanishing_point;
    eprintln!(
        "lanetrack: vanishing point at ({vx:.0}, {vy:.0}); source points (fractions of the frame):"
    );
    for (name, p) in ["top-left", "top-right", "bottom-right", "bottom-left"]
        .iter()
        .zip(est.warp.src)
    {
        eprintln!("  {name:12} {:.4}, {:.4}", p[0], p[1]);
    }
    let (pending, mut w) = PendingFile::create_writer(&args.output)?;
    let text = format!(
        "# Written by lanetrack calibrate-warp from {} (vanishing point {vx:.0}, {vy:.0}).\n{}",
        args.image.display(),
        Config::to_toml(&config)
    );
    w.write_all(text.as_bytes())
        .and_then(|()| w.flush())
        .with_context(|| format!("write {}", args.output.display()))?;
    drop(w);
    pending.commit()?;
    eprintln!("lanetrack: wrote {}", args.output.display());
    Ok(ExitCode::SUCCESS)
}

/// `calibrate-warp` on a video: the automatic view from 40 points of the chosen stretch.
fn run_video(args: &CalibrateWarpArgs, mut config: Config) -> anyhow::Result<ExitCode> {
    use lanetrack::view::{video_view, SamplePlan};
    if let Some(f) = args.fov {
        super::check_flag("--fov", f, lanetrack::view::HFOV_DEG_RANGE)?;
    }
    if !(args.start.is_finite() && args.start >= 0.0) {
        super::usage!(
            "invalid --start {} (expected 0 or more seconds)",
            args.start
        );
    }
    if let Some(l) = args.length {
        if !(l.is_finite() && l > 0.0) {
            super::usage!("invalid --length {l} (expected more than 0 seconds)");
        }
    }
    let reader = lanetrack::video::VideoReader::open(&args.image)?;
    let info = reader.info().clone();
    drop(reader);
    let duration = info.duration_s.unwrap_or(0.0);
    if duration > 0.0 && args.start >= duration {
        super::usage!(
            "invalid --start {} (the video is {duration:.1} s long)",
            args.start
        );
    }
    let (from, to) = if duration > 0.0 {
        let end = args
            .length
            .map_or(duration, |l| (args.start + l).min(duration));
        (args.start / duration, end / duration)
    } else {
        (0.0, 1.0)
    };
    let camera = match &args.camera {
        Some(p) => Some(super::load_camera(p, info.width, info.height)?),
        None => None,
    };
    let plan = SamplePlan {
        points: 40,
        per_point: 2,
        gap: 3,
        from,
        to,
        stream: Some(info.stream_index),
        ..SamplePlan::default()
    };
    let mut opts = AutoWarpOptions {
        lane_width_m: config.lane.warp.lane_width_m,
        dash_period_m: args.dash_period_m,
        ..AutoWarpOptions::default()
    };
    if let Some(f) = args.fov {
        opts.hfov_deg = f;
    }
    let estimator = ViewEstimator::new(
        info.width,
        info.height,
        &config.lane.warp,
        &config.hough,
        &opts,
    )
    .camera_focal(camera.as_ref().map(|c| c.fx));
    let est = video_view(&estimator, &args.image, &plan, camera.as_ref())
        .with_context(|| format!("{}: cannot find the warp", args.image.display()))?;
    config.lane.warp = est.warp.clone();
    config
        .lane
        .validate()
        .with_context(|| format!("{}: the warp found is unusable", args.image.display()))?;
    let (vx, vy) = est.vanishing_point;
    let (sx, sy) = est.vp_spread_px;
    eprintln!(
        "lanetrack: {} of {} frames agree: vanishing point ({vx:.1}, {vy:.1}), spread (median \
         absolute deviation) {sx:.1} px across, {sy:.1} px down",
        est.frames_used, est.frames_sampled
    );
    eprintln!(
        "lanetrack: bonnet row {:.0}, view {:.1} m from the {} ({} frames), lane width {:.2} m assumed",
        est.bonnet_row,
        est.warp.view_length_m,
        match est.length_source {
            lanetrack::view::LengthSource::Dashes => "dashes",
            lanetrack::view::LengthSource::FocalLength => "focal length",
        },
        est.dash_frames,
        est.warp.lane_width_m
    );
    for (name, p) in ["top-left", "top-right", "bottom-right", "bottom-left"]
        .iter()
        .zip(est.warp.src)
    {
        eprintln!("  {name:12} {:.4}, {:.4}", p[0], p[1]);
    }
    let (pending, mut w) = PendingFile::create_writer(&args.output)?;
    let text = format!(
        "# Written by lanetrack calibrate-warp from {} ({} frames, vanishing point {vx:.1}, {vy:.1}).\n{}",
        args.image.display(),
        est.frames_used,
        Config::to_toml(&config)
    );
    w.write_all(text.as_bytes())
        .and_then(|()| w.flush())
        .with_context(|| format!("write {}", args.output.display()))?;
    drop(w);
    pending.commit()?;
    eprintln!("lanetrack: wrote {}", args.output.display());
    Ok(ExitCode::SUCCESS)
}
