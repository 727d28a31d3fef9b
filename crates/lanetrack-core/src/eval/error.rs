//! Why scoring failed: a leaf of its own, so that the readers (`records`, `stills`) return it
//! without importing the module root that calls them.

use std::path::PathBuf;

use thiserror::Error;

/// Why a report, a truth file or a labelled picture could not be scored.
#[derive(Debug, Error)]
pub enum EvalError {
    #[error("read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("parse {} line {line}: {source}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        source: serde_json::Error,
    },
    #[error("truth file {} has no frames (expected at least 1)", .0.display())]
    EmptyTruth(PathBuf),
    #[error("label file {} line {line}: {reason}", path.display())]
    Label {
        path: PathBuf,
        line: usize,
        reason: String,
    },
    #[error("picture {}: {source}", path.display())]
    Image {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("lane finder for picture {}: {source}", path.display())]
    Lane {
        path: PathBuf,
        source: crate::lane::LaneError,
    },
    // Boxed: the camera's error is several times the size of the others, and every
    // `Result<_, EvalError>` would carry its size.
    #[error("camera for picture {}: {source}", path.display())]
    Camera {
        path: PathBuf,
        source: Box<crate::camera::CameraError>,
    },
    #[error("write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}
