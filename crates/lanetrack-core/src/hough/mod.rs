//! The straight-lane detector (`lanetrack run --detector hough`, and `calibrate-warp`'s line
//! finder): the luma plane of the region of interest, Canny edges, the progressive probabilistic
//! Hough transform, left and right segments by lean, outliers removed per side by the
//! interquartile-range rule, one mean line per side, their vanishing point and a turn hint, and
//! a light Kalman tracker of the two lines.
//!
//! | file | owns |
//! | --- | --- |
//! | `config` | the `[hough]` section and `DetectorKind` |
//! | `canny` | blur, Sobel, non-maximum suppression, hysteresis |
//! | `pht` | the probabilistic Hough transform: segments from edges |
//! | `lines` | segments → two lines (lean, side, IQR rule, weighted mean) |
//! | `detector` | one video's region of interest and working plane; one frame's measurement |
//! | `error` | `HoughError`, why the detector cannot be set up |
//! | `tracker` | the two lines over time (random-walk Kalman filter per line) |
//!
//! Everything works on the Y plane of [`crate::frame::Yuv420`]: no colour conversion.

pub(crate) mod canny;
pub mod config;
pub mod detector;
mod error;
pub mod lines;
pub(crate) mod pht;
pub mod tracker;

pub use config::{DetectorKind, HoughConfig};
pub use detector::{HoughBuffers, HoughDetector, HoughMeasurement, HoughRejection, Turn};
pub use error::HoughError;
pub use lines::{Line, Verdict};
pub use tracker::{LinesOutput, LinesTracker};

/// `Send`: measurements cross from the workers to the in-order stage, detectors are shared.
const _: fn() = || {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<HoughMeasurement>();
    assert_send_sync::<HoughBuffers>();
    assert_send_sync::<HoughDetector>();
};
