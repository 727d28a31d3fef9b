//! The lane finder's set-up errors, a leaf so the warp and the geometry that raise them need not
//! import the lane finder that uses them.

use crate::range::RangeError;

/// Errors of the lane-finding stages (all at set-up time: per-frame failures are measurements
/// with `detected = false`, not errors).
#[derive(Debug, thiserror::Error)]
pub enum LaneError {
    #[error(transparent)]
    InvalidConfig(#[from] RangeError),
    #[error("the warp source points do not define a plane-to-plane map (collinear or repeated)")]
    DegenerateWarp,
    #[error("camera calibrated at {}x{} cannot be used for {}x{} video (different aspect ratio)", camera.0, camera.1, frame.0, frame.1)]
    CameraSize {
        camera: (u32, u32),
        frame: (usize, usize),
    },
    #[error("invalid frame size {width}x{height} (expected at least 16x16)")]
    FrameSize { width: usize, height: usize },
}
