//! lanetrack's lane core: everything between a decoded picture and an annotated one, with no
//! FFmpeg. Frames are planar YUV 4:2:0 ([`frame::Yuv420`]); the lens model ([`camera`]) and its
//! remap ([`remap`]) correct them; the lane finder ([`lane`]) and the straight-line finder
//! ([`hough`]) look for paint in a bird's-eye view whose warp [`view`] estimates from the
//! pictures themselves; [`track`] follows the lines over time; [`overlay`] draws the answer.
//!
//! The tools that make and score ground truth live here too, because they need nothing else:
//! [`synth`] renders roads with known lanes (the core's own tests use it), [`eval`] scores
//! reports against such truth, [`calib`] computes a camera model from chessboard pictures, and
//! [`plot`] draws a report's time series. Video in and out, and the threaded pipeline, are the
//! `lanetrack-video` crate's.

pub mod calib;
pub mod camera;
pub mod color;
pub mod config;
#[doc(hidden)]
pub mod cpu;
pub mod departure;
pub mod detector;
pub mod eval;
pub mod frame;
pub mod hough;
pub mod lane;
pub mod markings;
// Public because the binary's subcommands write their files through it too. (Its docs are all
// inside it: rustdoc resolves the links of a module documented in both places from here.)
pub mod output;
pub mod overlay;
pub mod plot;
pub mod range;
pub mod remap;
pub mod report;
pub mod rng;
pub mod stats;
pub mod synth;
pub mod track;
pub mod view;

pub use remap::Yuv420Remap;

/// Kernels re-exported for the criterion benches and the integration tests, which are separate
/// crates. Not part of the API: they change without notice.
#[cfg(feature = "test-hooks")]
#[doc(hidden)]
pub mod internals {
    pub use crate::hough::canny::{canny, normal_angles, CannyScratch, EDGE};
    pub use crate::hough::pht::{segments, PhtParams, PhtScratch};
}
