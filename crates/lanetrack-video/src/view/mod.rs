//! The camera's view of the road, as the core estimates it ([`lanetrack_core::view`]), plus
//! what needs a video: frames sampled over a file ([`sample`]) and the view estimated from them,
//! per stretch of the file ([`video`]).

pub use lanetrack_core::view::*;

pub mod sample;
pub mod video;

pub use sample::{sample_stream, sample_video, SamplePlan, Sampled};
pub use video::{video_view, video_views, views_from, VideoViewError, ViewSegment};
