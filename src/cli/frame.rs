//! `lanetrack frame`: run the lane stages on one still picture, optionally writing every stage.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use lanetrack::frame::Yuv420;
use lanetrack::lane::search::SearchTrace;
use lanetrack::lane::still::{gray_image, rgb_from_yuv420, yuv420_from_rgb, STILL_COLOR};
use lanetrack::lane::warp::undistort_remap;
use lanetrack::lane::{BirdsEyeBuffers, LaneConfig, LaneFinder, LightTrace};
use lanetrack::overlay::draw_debug_pip;

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack frame road.jpg -o road.lanes.png --camera camera.toml\n  lanetrack frame road.jpg -o road.lanes.png --stages stages/   # every stage as a picture"
)]
pub struct FrameArgs {
    /// Input picture (JPEG or PNG).
    pub image: PathBuf,
    /// Output picture with the lane drawn (PNG or JPEG by extension).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Lane config (TOML); defaults apply to missing keys.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Camera calibration file: the picture is undistorted before measuring.
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Write each stage as a PNG into this directory.
    #[arg(long)]
    pub stages: Option<PathBuf>,
    /// The bird's-eye view: `auto` estimates it from the picture (the two lane lines and
    /// where they meet), `config` takes the config's `[warp]` (or the built-in Udacity one)
    /// as it is. Default: the config's `[warp] src` when it sets one, else `auto`.
    #[arg(long, value_name = "auto|config")]
    pub warp: Option<lanetrack::WarpMode>,
    /// Without --camera: the horizontal field of view assumed by the automatic view, degrees.
    /// Default 60.
    #[arg(long, value_name = "DEG")]
    pub fov: Option<f64>,
}

pub fn run(args: FrameArgs) -> anyhow::Result<ExitCode> {
    // The same file as `run --config`; the [tracker] section has no use on a single still.
    let full = match &args.config {
        Some(p) => lanetrack::config::Config::load(p)?,
        None => lanetrack::config::Config::default(),
    };
    if let Some(f) = args.fov {
        super::check_flag("--fov", f, lanetrack::view::HFOV_DEG_RANGE)?;
    }
    let img = image::open(&args.image)
        .with_context(|| format!("read picture {}", args.image.display()))?
        .to_rgb8();
    let mut frame = yuv420_from_rgb(&img, STILL_COLOR);
    let camera_model = args
        .camera
        .as_deref()
        .map(|p| super::load_camera(p, frame.width, frame.height))
        .transpose()?;
    let camera = camera_model.as_ref();
    let config = match picture_view(&args, &full, &frame, camera) {
        Ok(c) => c,
        Err(why) => return no_view(&args, frame, &why),
    };
    let finder = LaneFinder::new(&config, frame.width, frame.height, camera)
        .context("set up lane finder")?;
    let mut buffers = BirdsEyeBuffers::default();
    let mut light = LightTrace::default();
    finder.prepare_traced(&frame, &mut buffers, Some(&mut light));
    let mut trace = SearchTrace::default();
    let meas = finder.measure_traced(&buffers, None, Some(&mut trace));

    if let Some(dir) = &args.stages {
        std::fs::create_dir_all(dir).with_context(|| format!("create {}", dir.display()))?;
        let undistort = undistort_remap(camera, frame.width, frame.height)?;
        let mut und = frame.clone();
        undistort.apply(&frame, &mut und);
        save_rgb(&rgb_from_yuv420(&und), &dir.join("1-undistorted.png"))?;
        save_rgb(&rgb_from_yuv420(&light.raw), &dir.join("2-birdseye.png"))?;
        // One picture per light-adaptation step that ran on this still (its luma).
        let m = &buffers.masks;
        for (step, plane) in &light.steps {
            let p = dir.join(format!("2-light-{step}.png"));
            gray_image(plane, m.width, m.height)
                .save(&p)
                .with_context(|| format!("write {}", p.display()))?;
        }
        for (name, plane) in [
            ("3-white.png", &m.white),
            ("4-yellow.png", &m.yellow),
            ("5-gradient.png", &m.gradient),
            ("6-combined.png", &m.combined),
        ] {
            let p = dir.join(name);
            gray_image(plane, m.width, m.height)
                .save(&p)
                .with_context(|| format!("write {}", p.display()))?;
        }
        // The debug PiP at 1:1 (thumbnail height = view height) on a canvas just wide enough.
        let style = lanetrack::overlay::OverlayStyle::of_finder(&finder, STILL_COLOR);
        let view = &buffers.view;
        let mut wide = Yuv420::new(2 * view.width + 24, view.height + 16, STILL_COLOR);
        let fits = meas.fit.left[0]
            .is_finite()
            .then_some((&meas.fit.left, &meas.fit.right));
        draw_debug_pip(&mut wide, view, m, &trace, fits, &style, view.height);
        save_rgb(&rgb_from_yuv420(&wide), &dir.join("7-windows-fits.png"))?;
    }

    let steps = buffers.light.steps();
    if !steps.is_empty() {
        let l = &buffers.light;
        println!(
            "light: {} (gamma {:.2}, haze transmission {:.2}, mask floors x{:.2})",
            steps.join(", "),
            l.gamma,
            l.transmission,
            l.threshold_scale
        );
    }
    lanetrack::overlay::draw_measurement(&mut frame, &finder, &meas);
    save_rgb(&rgb_from_yuv420(&frame), &args.output)?;
    if meas.detected {
        println!(
            "detected: radius {:.0} m, offset {:+.2} m, width {:.2} m, pixels {}/{}",
            meas.radius_m, meas.offset_m, meas.lane_width_m, meas.pixels.left, meas.pixels.right
        );
    } else {
        let reason = meas.reason.map(|r| r.to_string()).unwrap_or_default();
        println!("not detected: {reason}");
    }
    Ok(ExitCode::SUCCESS)
}

/// A picture in which no road was found to set the view: written back with the reason on it and
/// no lane (as `run` does on a video with no road: a view made for another camera would draw a
/// lane in the wrong place), and the verdict says why.
fn no_view(args: &FrameArgs, mut frame: Yuv420, why: &str) -> anyhow::Result<ExitCode> {
    if let Some(dir) = &args.stages {
        // Nothing was measured: the picture is the only stage there is.
        std::fs::create_dir_all(dir).with_context(|| format!("create {}", dir.display()))?;
        save_rgb(&rgb_from_yuv420(&frame), &dir.join("1-undistorted.png"))?;
    }
    lanetrack::overlay::Hud::for_frame_height(frame.height)
        .draw_text_lines(&mut frame, &[lanetrack::overlay::NO_ROAD.to_string()]);
    save_rgb(&rgb_from_yuv420(&frame), &args.output)?;
    println!("not detected: no view: {why}");
    Ok(ExitCode::SUCCESS)
}

/// The lane config with the bird's-eye view the picture is measured in: the configured one, or
/// (no `[warp] src`, or `--warp auto`) the automatic view estimated from the picture itself,
/// as `run` estimates a video's. `Err`: no road found to estimate it from (the reason).
fn picture_view(
    args: &FrameArgs,
    full: &lanetrack::config::Config,
    frame: &Yuv420,
    camera: Option<&lanetrack::camera::CameraModel>,
) -> Result<LaneConfig, String> {
    use lanetrack::view::{AutoWarpOptions, ViewEstimator};
    use lanetrack::WarpMode;
    let mut config = full.lane.clone();
    let auto = match args.warp.unwrap_or_default() {
        WarpMode::Auto => true,
        WarpMode::Config => false,
        WarpMode::ConfigElseAuto => !full.warp_src_given,
    };
    if !auto {
        return Ok(config);
    }
    // The estimator looks for straight lines, so it sees the picture as the lane finder will:
    // undistorted.
    let undistorted;
    let picture = match camera {
        Some(cam) => {
            let mut und = frame.clone();
            lanetrack::camera::undistort_remap(cam).apply(frame, &mut und);
            undistorted = und;
            &undistorted
        }
        None => frame,
    };
    let mut opts = AutoWarpOptions {
        lane_width_m: config.warp.lane_width_m,
        ..AutoWarpOptions::default()
    };
    if let Some(f) = args.fov {
        opts.hfov_deg = f;
    }
    let estimator = ViewEstimator::new(
        picture.width,
        picture.height,
        &config.warp,
        &full.hough,
        &opts,
    )
    .camera_focal(camera.map(|c| c.fx));
    match estimator.picture(picture) {
        Ok(est) => {
            let (vx, vy) = est.vanishing_point;
            eprintln!(
                "lanetrack: view estimated from the picture: vanishing point ({vx:.0}, {vy:.0}), \
                 {:.1} m long from the focal length ({:.0} px), lane width {:.2} m assumed",
                est.warp.view_length_m, est.focal_px, est.warp.lane_width_m
            );
            config.warp = est.warp;
            Ok(config)
        }
        Err(e) => {
            eprintln!(
                "lanetrack: warning: {}: {e}; no lane is measured (a [warp] in --config, or \
                 `--warp config` for the built-in Udacity view, sets the view)",
                args.image.display()
            );
            Err(e.to_string())
        }
    }
}

fn save_rgb(img: &image::RgbImage, path: &Path) -> anyhow::Result<()> {
    img.save(path)
        .with_context(|| format!("write {}", path.display()))
}
