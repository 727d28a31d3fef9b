//! lanetrack's video side: FFmpeg decoding and encoding ([`video`]), the threaded pipeline that
//! runs the lane core over every frame, the view estimated from frames sampled over a file
//! ([`view`]), and [`Pipeline`], the library's entry point, which does what `lanetrack run`
//! does and can hand every frame's numbers to a closure as they are produced.
//!
//! The workers read FFmpeg's decoded picture in place through the core's `frame::Planes`;
//! everything after them works on packed `frame::Yuv420` frames.

// The core's modules under their own names, so that paths inside this crate read as they do in
// the core (`crate::lane::…`).
pub(crate) use lanetrack_core::{
    camera, color, config, detector, frame, hough, lane, output, overlay, plot, remap, report,
};

pub mod api;
pub(crate) mod pipeline;
pub mod video;
pub mod view;

pub use api::{Pipeline, RunError, RunSummary, WarpMode};
pub use pipeline::{NoProgress, OutputView, PipelineError, Progress};

/// The test hooks the integration tests drive the binary with (the `test-hooks` feature).
#[cfg(feature = "test-hooks")]
pub mod hooks {
    pub use crate::pipeline::{FAULT_ENV, FIXED_FPS_ENV};
}

/// Whether the test hook `LANETRACK_FAULT` names `stage` (for the stages the binary runs itself,
/// such as writing the summary); always false without the `test-hooks` feature.
#[doc(hidden)]
pub fn fault_injected(stage: &str) -> bool {
    pipeline::Fault::from_env().is_some_and(|f| f.stage == stage)
}
