//! The reader's state, shared by the steps that fill it (`open`), read with it (`read`), feed
//! its audio (`audio_side`) and convert its pictures (`conform`): a leaf of its own, so that
//! each step is a file that imports this one and none imports another.

use std::path::PathBuf;

use ffmpeg::format::Pixel;
use ffmpeg::software::scaling;
use ffmpeg::Rational;
use ffmpeg_next as ffmpeg;

use super::continuity::Continuity;
use crate::video::decoded::DecodedFrame;
use crate::video::info::{InputDamage, VideoInfo};
use crate::video::pipe::Pipe;
use crate::video::rotate::Rotation;
use crate::video::watch::ReadWatch;

/// Consecutive unreadable packets after which we stop reading instead of hoping for more.
pub(super) const MAX_CONSECUTIVE_READ_ERRORS: usize = 64;
/// Damage records kept per input; a badly broken file must not grow memory without bound.
pub(super) const MAX_DAMAGE_RECORDS: usize = 100;
/// How far the audio is read ahead of the video (seconds of stream time): enough for the muxer to
/// interleave, little enough that audio waiting for its video stays small. Audio more than this
/// past the last video frame is not read: there is no picture to go with it.
pub(super) const AUDIO_LEAD_S: f64 = 1.0;

/// An open input file with its video decoder.
pub struct VideoReader {
    pub(super) path: PathBuf,
    pub(super) input: ffmpeg::format::context::Input,
    pub(super) decoder: ffmpeg::decoder::Video,
    pub(super) stream_index: usize,
    pub(super) info: VideoInfo,
    /// Where [`Self::next_frame`] decodes before copying.
    pub(super) spare: DecodedFrame,
    pub(super) scaler: Option<Scaler>,
    pub(super) eof_sent: bool,
    pub(super) frames_out: u64,
    pub(super) last_pts: Option<i64>,
    pub(super) damage: Vec<InputDamage>,
    pub(super) consecutive_read_errors: usize,
    /// Decoding errors met while draining the decoder (a bound, should it never say EOF).
    pub(super) errors_after_eof: usize,
    /// Decoding threads asked for (0: automatic).
    pub(super) threads: usize,
    pub(super) audio: AudioSide,
    /// The turn applied to every frame, and the size the decoder gives before it.
    pub(super) rotation: Rotation,
    pub(super) decoded_size: (usize, usize),
    /// The latest video packet time read so far (seconds), which the audio is kept ahead of.
    pub(super) video_read_s: f64,
    /// Things that did not stop decoding and are not damage to the video (audio trouble).
    pub(super) warnings: Vec<String>,
    /// [`Self::decode_only`]'s choice of frames, and the decoder's `skip_frame` as last set.
    pub(super) wanted: Option<WantedFrames>,
    pub(super) skip: ffmpeg::codec::discard::Discard,
    /// [`Self::skip_to_keyframe_after`]: video packets are dropped until a keyframe after this
    /// time (seconds).
    pub(super) key_after: Option<f64>,
    /// Ends a read that waits too long or after a stop (FFmpeg's interrupt callback).
    pub(super) watch: ReadWatch,
    /// Keeps the timestamps going on where the input's jump (joined segments).
    pub(super) continuity: Continuity,
    /// The packets kept while a stream is sampled, to be decoded again (`lookahead`).
    pub(super) lookahead: Lookahead,
    /// `--reconnect`'s state and the gaps it met (`reconnect`).
    pub(super) reconnecting: Reconnecting,
    /// The FIFO FFmpeg reads as `pipe:N`, closed only after `input` (fields drop in order).
    pub(super) _pipe: Option<Pipe>,
}

/// A stream's first packets, kept as they are read while its first seconds are sampled for the
/// view, then decoded again from the first one, so the run still starts at the first frame of
/// an input that can be read only once ([`VideoReader::start_lookahead`]). Compressed packets,
/// not pictures: a 720p stream's five seconds are a few megabytes, where its decoded frames
/// would be 170 MB (and would grow FFmpeg's frame pool for the rest of the run).
#[derive(Default)]
pub(super) struct Lookahead {
    /// Packets are being kept as they are read.
    pub(super) recording: bool,
    /// Kept packets, in the order read; during the replay, those not yet decoded again.
    pub(super) packets: std::collections::VecDeque<ffmpeg::Packet>,
    /// Bytes kept, and the most that may be.
    pub(super) bytes: usize,
    pub(super) limit: usize,
    /// Video packets kept, and the first and last of their times (seconds).
    pub(super) video_packets: usize,
    pub(super) span_s: Option<(f64, f64)>,
    /// The input ended (its end, a stop, the timeout, too many errors) while packets were kept:
    /// the replay ends there too, without reading the input again.
    pub(super) input_ended: bool,
}

/// Where the reader is in the reconnection's bookkeeping.
#[derive(Debug, Default)]
pub(super) struct Reconnecting {
    /// `--reconnect` was asked for (and the input is a live stream).
    pub(super) enabled: bool,
    /// When the last packet was read from the input.
    pub(super) last_read: Option<std::time::Instant>,
    pub(super) done: Vec<crate::report::Reconnect>,
    /// The latest reconnection still waits for its first packet (for the gap) or its first
    /// frame (for the frame numbers).
    pub(super) awaiting_packet: bool,
    pub(super) awaiting_frame: bool,
}

/// Which frames a reader decodes besides the reference frames ([`VideoReader::decode_only`]):
/// asked with each video packet's time (seconds; `None`: the packet has none).
pub type WantedFrames = Box<dyn FnMut(Option<f64>) -> bool + Send>;

/// Where the audio packets come from.
pub(super) enum AudioSide {
    /// Audio wanted; its demuxer is opened on the first read (a run that drops the audio says so
    /// before that, and then never pays for a second open).
    Pending,
    /// A demuxer of its own, so the video never waits on it or stops with it.
    Split(Box<AudioDemuxer>),
    /// The video's demuxer (the input could not be opened a second time).
    Shared,
    /// No audio wanted, or none there.
    Off,
}

pub(super) struct AudioDemuxer {
    pub(super) input: ffmpeg::format::context::Input,
    /// Time base of each audio stream, by stream index.
    pub(super) time_bases: Vec<(usize, Rational)>,
    /// Time of the latest audio packet read (seconds).
    pub(super) last_s: f64,
    pub(super) done: bool,
    pub(super) read_errors: usize,
    /// The audio's own timestamps kept continuous, as the video's are (see `continuity`).
    pub(super) continuity: Continuity,
}

/// A `SwsContext` wrapper that may move between threads.
pub(super) struct Scaler {
    pub(super) ctx: scaling::Context,
    pub(super) key: (Pixel, u32, u32),
}
// SAFETY: an SwsContext holds no thread-local state; we only ever use it from one thread at a
// time (the reader is owned by the decode thread), which is all FFmpeg requires.
unsafe impl Send for Scaler {}
