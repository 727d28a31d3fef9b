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
pub use pipeline::{
    Fault, NoProgress, OutputView, PipelineError, Progress, FAULT_ENV, FIXED_FPS_ENV,
};
