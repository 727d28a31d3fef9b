//! `lanetrack calibrate-warp`: the bird's-eye warp for a new camera, from one straight-road picture.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::config::Config;
use lanetrack::lane::still::yuv420_from_rgb;
use lanetrack::lane::BirdsEyeWarp;
use lanetrack::output::PendingFile;
use lanetrack::view::{estimate_warp, measure_dashes};

#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  lanetrack calibrate-warp straight.jpg --camera camera.toml -o warp.toml\n  \
    lanetrack run drive.mp4 --camera camera.toml --config warp.toml"
)]
pub struct CalibrateWarpArgs {
    /// A picture (JPEG/PNG) of a straight, flat road with both lane lines visible.
    pub image: PathBuf,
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

pub fn run(args: CalibrateWarpArgs) -> anyhow::Result<ExitCode> {
    let mut config = match &args.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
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
    let est = estimate_warp(&frame, &config.lane.warp, &config.hough)
        .with_context(|| format!("{}: cannot find the warp", args.image.display()))?;
    if !(args.dash_period_m.is_finite() && (1.0..=100.0).contains(&args.dash_period_m)) {
        super::usage!(
            "invalid --dash-period-m {} (expected 1 to 100)",
            args.dash_period_m
        );
    }
    config.lane.warp = est.warp.clone();
    // Metres along the road: from the dashes seen in the new bird's-eye view when there are
    // enough of them, else the starting config's value stands (and says so).
    let warp = &mut config.lane.warp;
    let birdseye = BirdsEyeWarp::new(warp, frame.width, frame.height, None)
        .with_context(|| format!("{}: the warp found is unusable", args.image.display()))?;
    let mut view = lanetrack::frame::Yuv420::new(0, 0, frame.color);
    birdseye.remap.apply(&frame, &mut view);
    let cols = [
        warp.dst_margin * warp.width as f64,
        (1.0 - warp.dst_margin) * warp.width as f64,
    ];
    match measure_dashes(&view, cols, (warp.width / 40).max(2), args.dash_period_m) {
        Some(m) if (5.0..=200.0).contains(&m.view_length_m) => {
            eprintln!(
                "lanetrack: view length {:.1} m from the dashes ({} period(s) of {:.0} rows at {} m)",
                m.view_length_m, m.periods, m.period_rows, args.dash_period_m
            );
            warp.view_length_m = m.view_length_m;
        }
        _ => eprintln!(
            "lanetrack: no two whole dashes in view; view_length_m stays {} m",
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
