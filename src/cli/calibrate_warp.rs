//! `lanetrack calibrate-warp`: the bird's-eye warp for a new camera, from one straight-road picture.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::config::Config;
use lanetrack::lane::autowarp::estimate_warp;
use lanetrack::lane::still::yuv420_from_rgb;
use lanetrack::output::PendingFile;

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
    config.lane.warp = est.warp.clone();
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
