//! Video in and out through FFmpeg (`ffmpeg-next`): decoding into FFmpeg's own pictures, read in
//! place as [`Planes`](crate::frame::Planes) (or copied into [`Yuv420`](crate::frame::Yuv420)
//! frames), encoding them with libx264 into MP4, and copying audio unchanged.
//!
//! Everything FFmpeg-specific stays in this module; the rest of the crate sees our own frame type
//! and plain numbers.

mod audio;
mod decode;
mod decoded;
mod encode;
mod error;
mod info;
mod log;
mod pipe;
mod rotate;
mod source;
mod stream;
mod tags;
mod watch;

use ffmpeg_next as ffmpeg;

pub use decode::{Buffered, VideoReader, WantedFrames};
pub use decoded::DecodedFrame;
pub use encode::{EncodeSettings, VideoWriter, X264_PRESETS};
pub use error::VideoError;
pub use info::{DamageKind, FrameTime, InputDamage, VideoInfo};
pub use log::init;
pub use watch::ReadWatch;

/// Re-exported so callers can pass audio packets between threads without naming ffmpeg-next.
pub type AudioPacket = ffmpeg::Packet;
