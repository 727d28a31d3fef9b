//! Errors and warnings of the camera domain: reading, validating and rescaling camera models.

use std::path::PathBuf;

use thiserror::Error;

/// Something wrong with a camera model or its file. Every variant names the file (or other
/// source) and the key, so a user can find the line to fix.
#[derive(Debug, Error)]
pub enum CameraError {
    #[error("read camera file {path}: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("write camera file {path}: {source}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "camera file {path}: not a lanetrack TOML, OpenCV YAML/XML or ROS camera_info YAML file"
    )]
    UnknownFormat { path: PathBuf },
    #[error("camera file {path}: line {line}: {problem}")]
    Syntax {
        path: PathBuf,
        line: usize,
        problem: String,
    },
    #[error("camera file {path}: {source}")]
    Toml {
        path: PathBuf,
        #[source]
        source: toml::de::Error,
    },
    #[error("camera file {path}: unsupported version {version} (expected {expected})")]
    Version {
        path: PathBuf,
        version: u32,
        expected: u32,
    },
    #[error("camera file {path}: missing key `{key}`")]
    MissingKey { path: PathBuf, key: String },
    #[error("camera file {path}: key `{key}`: {problem}")]
    BadValue {
        path: PathBuf,
        key: String,
        problem: String,
    },
    #[error(
        "camera file {path}: distortion model `{model}` is not supported (expected plumb_bob)"
    )]
    UnsupportedModel { path: PathBuf, model: String },
    #[error(
        "{source_name}: the distortion (k1, k2, p1, p2, k3 = {coefficients:?}) is not monotonic \
         over the {}x{} image: it folds over near pixel ({:.0}, {:.0}), so it cannot be undone \
         (expected a distortion that can be undone over the image, its outer corners aside)",
        size.0, size.1, at.0, at.1
    )]
    NotInvertible {
        source_name: String,
        coefficients: [f64; 5],
        at: (f64, f64),
        size: (u32, u32),
    },
    #[error(
        "{source_name}: the distortion (k1, k2, p1, p2, k3 = {coefficients:?}) moves pixel \
         ({:.0}, {:.0}) of the {}x{} image to {:.0} % of its distance from the principal point \
         (expected {:.0} % to {:.0} %: no dashcam lens bends that much; is a coefficient \
         mistyped?)",
        at.0, at.1, size.0, size.1, 100.0 * ratio, 100.0 * range.0, 100.0 * range.1
    )]
    ImplausibleDistortion {
        source_name: String,
        coefficients: [f64; 5],
        at: (f64, f64),
        size: (u32, u32),
        ratio: f64,
        range: (f64, f64),
    },
    #[error("{source_name}: {key} = {value} is out of range (expected {expected})")]
    InvalidParameter {
        source_name: String,
        key: &'static str,
        value: f64,
        expected: String,
    },
    #[error(
        "calibration made at {}x{} cannot be used at {}x{}: the aspect ratio differs \
         (a crop, not a rescale; calibrate at this resolution)",
        from.0, from.1, to.0, to.1
    )]
    AspectMismatch { from: (u32, u32), to: (u32, u32) },
}

/// Something the caller should show the user but that does not stop the work.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Warning {
    /// The calibration was scaled from another resolution.
    Rescaled { from: (u32, u32), to: (u32, u32) },
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Warning::Rescaled { from, to } => write!(
                f,
                "camera calibrated at {}x{}, scaled to {}x{}: valid only if the video is the \
                 same sensor area resampled",
                from.0, from.1, to.0, to.1
            ),
        }
    }
}
