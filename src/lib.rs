//! lanetrack: dashcam video in, annotated lane-tracking video out.
//!
//! The library owns every stage; the `lanetrack` binary only parses flags, shows progress and
//! maps errors to exit codes. Frames are planar YUV 4:2:0 from decoding to encoding: the workers
//! read FFmpeg's decoded picture in place through [`frame::Planes`], everything after them works
//! on packed [`frame::Yuv420`] frames, so the lane maths and the overlay build and test without
//! FFmpeg.
//!
//! To process a video from Rust, start with [`Pipeline`]: it does what `lanetrack run` does, and
//! can hand every frame's numbers to a closure as they are produced.

pub mod api;
pub mod batch;
pub mod calib;
pub mod camera;
pub mod color;
pub mod config;
pub(crate) mod cpu;
pub mod departure;
pub(crate) mod detector;
pub mod eval;
pub mod frame;
pub mod hough;
pub mod lane;
/// `--inputs-from` manifests: one input a line (public for the binary's batch runs).
pub mod manifest;
// Public because the binary's subcommands write their files through it too. (Its docs are all
// inside it: rustdoc resolves the links of a module documented in both places from here.)
pub mod output;
pub mod overlay;
pub(crate) mod pipeline;
pub mod plot;
pub mod range;
pub(crate) mod remap;
pub mod remote;
pub mod report;
pub mod rng;
pub mod shard;
pub mod synth;
pub mod track;
pub mod video;
pub mod view;

pub use api::{Pipeline, RunError, RunSummary, WarpMode};
pub use pipeline::{
    Fault, NoProgress, OutputView, PipelineError, Progress, FAULT_ENV, FIXED_FPS_ENV,
};
pub use remap::Yuv420Remap;

/// Kernels re-exported for the criterion benches and the integration tests, which are separate
/// crates. Not part of the API: they change without notice.
#[doc(hidden)]
pub mod internals {
    pub use crate::hough::canny::{canny, normal_angles, CannyScratch, EDGE};
    pub use crate::hough::pht::{segments, PhtParams, PhtScratch};
}
