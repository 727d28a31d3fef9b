//! lanetrack: dashcam video in, annotated lane-tracking video out.
//!
//! The work is done by two crates beside this one: `lanetrack-core`, the lane maths with no
//! FFmpeg (frames, colour, the lens model, paint, lane finding, the view's estimate, tracking,
//! drawing), and `lanetrack-video`, FFmpeg's decoding and encoding with the threaded pipeline.
//! This package is the `lanetrack` binary (flags, progress, exit codes) and the plumbing that
//! spreads files over the schedulers users already run: batches, shards, manifests and object
//! storage. Their modules are re-exported here under one name.
//!
//! To process a video from Rust, start with [`Pipeline`]: it does what `lanetrack run` does, and
//! can hand every frame's numbers to a closure as they are produced.

pub use lanetrack_core::{
    calib, camera, color, config, departure, eval, frame, hough, lane, output, overlay, plot,
    range, report, rng, synth, track, Yuv420Remap,
};
pub use lanetrack_video::{api, video, view};

pub mod batch;
/// `--inputs-from` manifests: one input a line (public for the binary's batch runs).
pub mod manifest;
pub mod remote;
pub mod shard;

pub use lanetrack_video::{
    NoProgress, OutputView, Pipeline, PipelineError, Progress, RunError, RunSummary, WarpMode,
};

// The README's library example, compiled and run by `cargo test` as a doctest, so that it stays
// true to the API.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeExample;
