//! Errors of the calibration domain.

use std::path::PathBuf;

use thiserror::Error;

use crate::camera::CameraError;

#[derive(Debug, Error)]
pub enum CalibError {
    #[error("board `{spec}`: {problem}")]
    BadBoard { spec: String, problem: String },
    #[error("no calibration images given")]
    NoImages,
    #[error("read image {path}: {source}")]
    ReadImage {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
    #[error(
        "image {path} is {width}x{height}, but the other images are {expected_w}x{expected_h} \
         (all images must come from one camera mode; at most {tolerance} px difference is accepted)"
    )]
    SizeMismatch {
        path: PathBuf,
        width: u32,
        height: u32,
        expected_w: u32,
        expected_h: u32,
        tolerance: u32,
    },
    #[error("no {board} chessboard found in any of the {tried} images ({reasons})")]
    NoBoardFound {
        board: String,
        tried: usize,
        reasons: String,
    },
    #[error("only {used} usable board views (need at least {needed}); skipped: {reasons}")]
    TooFewViews {
        used: usize,
        needed: usize,
        reasons: String,
    },
    #[error("calibration is degenerate: {what}")]
    Degenerate { what: &'static str },
    #[error("calibration result is implausible: {0}")]
    Implausible(#[source] CameraError),
    #[error("write preview {path}: {source}")]
    WritePreview {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
}
