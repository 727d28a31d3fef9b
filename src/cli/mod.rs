//! Subcommands of the binary: each turns raw flags into library calls.

pub mod alloc;
pub mod calibrate;
pub mod calibrate_warp;
pub mod completions;
pub mod config;
pub mod eval;
pub mod eval_stills;
pub mod frame;
pub mod man;
pub mod run;
pub mod synth;
pub mod synth_culane;

/// One line with the whole cause chain: "open input x.mp4: Invalid data found ...".
pub fn error_chain(e: &anyhow::Error) -> String {
    let mut s = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !s.contains(&c) {
            s.push_str(": ");
            s.push_str(&c);
        }
    }
    s
}

/// A flag value that cannot work, found before anything was opened: exit code 2, like clap's own.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// `bail!` for usage errors.
macro_rules! usage {
    ($($arg:tt)*) => {
        return Err(anyhow::Error::new($crate::cli::UsageError(format!($($arg)*))))
    };
}
pub(crate) use usage;

/// A flag's value checked against the range the library states for it (the one rule, written
/// once in `range` terms): out of range is a usage error, `invalid --fov 10 (expected 20 <= x
/// <= 170)`.
pub(crate) fn check_flag(
    flag: &str,
    value: impl Into<f64> + Copy,
    expected: lanetrack::range::Expected,
) -> anyhow::Result<()> {
    lanetrack::range::check_setting(flag, value, expected)
        .map_err(|e| anyhow::Error::new(UsageError(e.to_string())))
}

/// The bundled calibration of the Udacity camera (made by `lanetrack calibrate` from
/// `assets/camera_cal`), used with the bundled sample clip.
pub const SAMPLE_CAMERA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/udacity_camera.toml");

/// Load `--camera` and fit it to a `width x height` picture (a calibration made at another size
/// of the same aspect ratio is scaled, with a warning on stderr).
///
/// # Errors
/// The file cannot be read or parsed, holds absurd values, or has another aspect ratio.
pub fn load_camera(
    path: &std::path::Path,
    width: usize,
    height: usize,
) -> anyhow::Result<lanetrack::camera::CameraModel> {
    use anyhow::Context;
    let cam = lanetrack::camera::CameraModel::load(path)?;
    let (cam, warning) = cam
        .scaled_to(width as u32, height as u32)
        .with_context(|| format!("{}: camera does not fit the video", path.display()))?;
    if let Some(w) = warning {
        eprintln!("lanetrack: warning: {}: {w}", path.display());
    }
    Ok(cam)
}
