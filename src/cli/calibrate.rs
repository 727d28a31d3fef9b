//! `lanetrack calibrate`: chessboard photos in, camera TOML out.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use lanetrack::calib::{self, BoardSize, BoardSpec, CalibOptions};
use lanetrack::camera::{CameraFile, CameraModel, CAMERA_FILE_VERSION};

#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanetrack calibrate photos/*.jpg --board 9x6 -o camera.toml --preview preview/\n  lanetrack calibrate --import opencv.yaml -o camera.toml"
)]
pub struct CalibrateArgs {
    /// Chessboard photos (JPEG or PNG), all from the same camera mode.
    pub images: Vec<PathBuf>,
    /// Inner corners of the chessboard, COLSxROWS (a board of 10x7 squares is 9x6).
    #[arg(long)]
    #[arg(required_unless_present = "import")]
    pub board: Option<BoardSize>,
    /// Side of one square in millimetres (sets the unit of the board poses only).
    #[arg(long, default_value_t = 25.0)]
    pub square_mm: f64,
    /// Where to write the camera model (TOML).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write, per used image, the detected corners and the undistorted photo here.
    #[arg(long)]
    pub preview: Option<PathBuf>,
    /// Keep k3 at zero (OpenCV's CALIB_FIX_K3): steadier when the boards cover little of the
    /// frame, since k3 then trades off against k2.
    #[arg(long)]
    pub fix_k3: bool,
    /// Also use boards cut off by the frame edge (at least half the corners labelled).
    #[arg(long)]
    pub allow_partial: bool,
    /// Instead of calibrating, read an existing camera file (lanetrack TOML, OpenCV YAML/XML,
    /// ROS camera_info YAML), validate it and write it as lanetrack TOML.
    #[arg(long, value_name = "CAMERA_FILE", conflicts_with_all = ["images", "preview"])]
    pub import: Option<PathBuf>,
}

pub fn run(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    if let Some(src) = &args.import {
        return import(src, &args.output);
    }
    let Some(size) = args.board else {
        anyhow::bail!("--board COLSxROWS is required");
    };
    let board = BoardSpec::new(size.cols, size.rows, args.square_mm)?;
    let options = CalibOptions {
        fix_k3: args.fix_k3,
        allow_partial: args.allow_partial,
        ..CalibOptions::default()
    };
    let (cal, reports) = calib::calibrate_images(&args.images, &board, &options)?;
    let (w, h) = (cal.camera.image_width, cal.camera.image_height);

    println!(
        "board {}x{} inner corners, {} mm squares",
        board.cols, board.rows, board.square_mm
    );
    for r in &reports {
        let name = calib::file_name(&r.path);
        let size_note = if (r.width, r.height) != (w, h) {
            format!(
                " [{}x{}, within {} px of {w}x{h}: used as is]",
                r.width,
                r.height,
                calib::SIZE_TOLERANCE_PX
            )
        } else {
            String::new()
        };
        match &r.outcome {
            Ok(_) => {
                let v = cal.views.iter().find(|v| v.name == name);
                let (rms, n, partial) = v
                    .map(|v| (v.rms_px, v.detection.corners.len(), !v.detection.complete))
                    .unwrap_or((f64::NAN, 0, false));
                let part = if partial { " (partial board)" } else { "" };
                println!("  {name}: used, {n} corners{part}, RMS {rms:.3} px{size_note}");
            }
            Err(reason) => println!("  {name}: skipped: {reason}{size_note}"),
        }
    }
    let c = &cal.camera;
    println!(
        "used {} of {} images; overall RMS reprojection error {:.3} px ({} LM iterations)",
        cal.views.len(),
        reports.len(),
        cal.rms_px,
        cal.iterations
    );
    println!("image {w}x{h}");
    println!(
        "fx {:.3}  fy {:.3}  cx {:.3}  cy {:.3}",
        c.fx, c.fy, c.cx, c.cy
    );
    println!(
        "k1 {:.6}  k2 {:.6}  p1 {:.6}  p2 {:.6}  k3 {:.6}",
        c.k1, c.k2, c.p1, c.p2, c.k3
    );

    if let Some(dir) = &args.preview {
        write_previews(dir, &cal, &reports)?;
    }
    let file = CameraFile {
        version: CAMERA_FILE_VERSION,
        camera: cal.camera,
        rms_px: Some(cal.rms_px),
        board_cols: Some(board.cols),
        board_rows: Some(board.rows),
        square_mm: Some(board.square_mm),
        images_used: cal.views.iter().map(|v| v.name.clone()).collect(),
    };
    file.save(&args.output)?;
    println!("wrote {}", args.output.display());
    Ok(ExitCode::SUCCESS)
}

/// `--import`: validate a camera file of any supported format and write it as TOML.
fn import(src: &Path, output: &Path) -> anyhow::Result<ExitCode> {
    let camera = CameraModel::load(src)?;
    let file = CameraFile {
        version: CAMERA_FILE_VERSION,
        camera,
        rms_px: None,
        board_cols: None,
        board_rows: None,
        square_mm: None,
        images_used: Vec::new(),
    };
    file.save(output)?;
    println!(
        "{}: {}x{}, fx {:.3} fy {:.3} cx {:.3} cy {:.3}, k1 {:.6} k2 {:.6} p1 {:.6} p2 {:.6} k3 {:.6}",
        src.display(),
        camera.image_width,
        camera.image_height,
        camera.fx,
        camera.fy,
        camera.cx,
        camera.cy,
        camera.k1,
        camera.k2,
        camera.p1,
        camera.p2,
        camera.k3
    );
    println!("wrote {}", output.display());
    Ok(ExitCode::SUCCESS)
}

fn write_previews(
    dir: &Path,
    cal: &calib::Calibration,
    reports: &[calib::ImageReport],
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("create preview directory {}", dir.display()))?;
    // `cal.views` holds the used images in input order, as do the `Ok` reports.
    let used = reports.iter().filter(|r| r.outcome.is_ok());
    for (v, r) in cal.views.iter().zip(used) {
        // Read again rather than kept from the calibration: holding every colour photo in
        // memory for an optional output is not worth it.
        let src = &r.path;
        let img = image::open(src)
            .with_context(|| format!("read image {}", src.display()))?
            .to_rgb8();
        let stem = Path::new(&v.name)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| v.name.clone());
        let corners = dir.join(format!("{stem}_corners.png"));
        calib::preview::draw_corners(&img, &v.detection)
            .save(&corners)
            .with_context(|| format!("write preview {}", corners.display()))?;
        let und = dir.join(format!("{stem}_undistorted.jpg"));
        calib::preview::undistort_rgb(&cal.camera, &img)
            .save(&und)
            .with_context(|| format!("write preview {}", und.display()))?;
    }
    println!("wrote previews to {}", dir.display());
    Ok(())
}
