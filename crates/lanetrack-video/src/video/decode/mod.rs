//! Demux and decode the best video stream into [`DecodedFrame`](crate::video::DecodedFrame)s
//! (FFmpeg's own reference-counted pictures, read in place through
//! [`Planes`](crate::frame::Planes)) or, copied, into [`Yuv420`](crate::frame::Yuv420) frames.
//!
//! Packets are read one at a time (not with `Input::packets()`, whose iterator ends silently on
//! I/O errors) so that the end of file, damaged data and real read errors are told apart.
//!
//! Audio is read by a second demuxer on the same file, kept a little ahead of the video, and
//! handed to the caller untouched. One demuxer for both would stop the video wherever the audio
//! stops: a dashcam file cut off by power loss often holds its audio after the video, and the
//! demuxer, which goes by time across streams, ends at the first audio sample past the cut.
//! Streams that are not used at all are discarded, so they cannot stop the video either.
//!
//! The reader's state (demuxer, decoder, frame count, damage log, skipping) is one struct
//! (`reader`), used by every step of reading a packet; each step is a file of methods on it:
//! opening an input (`open`), reading packets into frames (`read`), the audio side
//! (`audio_side`), the conversion of pictures to what the stages read (`conform`) and a
//! stream's first packets kept and decoded again after it was sampled (`lookahead`), and a live
//! stream opened again when its connection drops (`reconnect`).

mod audio_side;
mod conform;
mod continuity;
mod lookahead;
mod open;
mod read;
mod reader;
mod reconnect;

pub use lookahead::Buffered;
pub use reader::{VideoReader, WantedFrames};
