//! What the reader tells the rest of the crate: the video stream's facts, each frame's time, and
//! damage met in the input.

use ffmpeg::Rational;
use ffmpeg_next as ffmpeg;

use crate::color::ColorInfo;

/// What the video stream is, as far as the rest of the pipeline needs to know.
#[derive(Clone, Debug)]
pub struct VideoInfo {
    pub width: usize,
    pub height: usize,
    /// The stream's real base frame rate (`r_frame_rate`), used as the encoder's time base.
    pub frame_rate: Rational,
    pub avg_frame_rate: Rational,
    /// Time base of the input stream's timestamps.
    pub time_base: Rational,
    /// Frame count from the container, when it says (for progress only: edit lists hide packets
    /// it counts, and fragmented files have none).
    pub frames_hint: Option<u64>,
    /// Index of the decoded video stream in the input.
    pub stream_index: usize,
    /// That stream as the summary names it: "stream 1: h264 1280x720".
    pub stream_description: String,
    /// The video stream's first timestamp (input time base), when the container says.
    pub start_pts: Option<i64>,
    /// When the video should end, in seconds of stream time (its start plus its duration), when
    /// the container says: what the truncation check compares the last frame against.
    pub expected_end_s: Option<f64>,
    pub duration_s: Option<f64>,
    pub color: ColorInfo,
    /// The stream's display matrix, to be copied to the output: only one that is not a plain
    /// turn by a multiple of 90° (a turn is applied to the frames instead, see `rotation`).
    pub display_matrix: Option<[i32; 9]>,
    /// Degrees (clockwise) every frame was turned by to show it upright, as the stream's display
    /// matrix asked; `width` and `height` are the upright picture's.
    pub rotation: u32,
    /// The pixels' shape (sample aspect ratio) when not square, of the upright frames: an
    /// anamorphic 1440x1080 at 4:3 shows 16:9. `None`: square or unknown.
    pub sample_aspect_ratio: Option<Rational>,
    /// Indices of the input's audio streams, for stream copy.
    pub audio_streams: Vec<usize>,
    pub codec_name: String,
}

impl VideoInfo {
    /// A constant-rate stream of generated frames (no input file): frame `i` has pts `i`.
    pub fn generated(width: usize, height: usize, fps: f64, color: ColorInfo) -> Self {
        // Whole rates stay whole; others (29.97) keep three decimals, plenty for a time base.
        let frame_rate = if (fps - fps.round()).abs() < 1e-9 {
            Rational::new(fps.round() as i32, 1)
        } else {
            Rational::new((fps * 1000.0).round() as i32, 1000).reduce()
        };
        VideoInfo {
            width,
            height,
            frame_rate,
            avg_frame_rate: frame_rate,
            time_base: frame_rate.invert(),
            frames_hint: None,
            stream_index: 0,
            stream_description: String::new(),
            start_pts: None,
            expected_end_s: None,
            duration_s: None,
            color,
            display_matrix: None,
            rotation: 0,
            sample_aspect_ratio: None,
            audio_streams: Vec::new(),
            codec_name: String::new(),
        }
    }
}

/// When a decoded frame is to be shown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameTime {
    /// Timestamp in the input stream's time base.
    pub pts: i64,
    /// The same in seconds.
    pub pts_s: f64,
}

/// What kind of damage was met; callers decide on this, never on the message's wording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DamageKind {
    /// A video packet the decoder refused as invalid data; it was skipped.
    CorruptPacket,
    /// A video packet the decoder refused for another reason; it was skipped.
    RejectedPacket,
    /// A frame the decoder could not finish.
    DecodeFailed,
    /// Invalid data met while flushing the decoder at the end of the stream.
    CorruptAtEnd,
    /// The container could not be read at some point (an I/O or demuxer error).
    ReadError,
    /// The container promised more frames than it delivered: the file was cut off.
    EndsEarly,
    /// A live input sent nothing for longer than the read timeout (`--timeout`): the feed is
    /// dead, and the input ends there.
    TimedOut,
}

impl DamageKind {
    /// The input could not be read to its end: what was read was processed and kept, but the
    /// run is not a success. Skipped packets in the middle are not this.
    pub fn cuts_input_short(self) -> bool {
        matches!(
            self,
            DamageKind::ReadError | DamageKind::EndsEarly | DamageKind::TimedOut
        )
    }

    /// Met reading the input itself rather than in a packet: what a replay of kept packets
    /// cannot meet again.
    pub fn of_the_input(self) -> bool {
        matches!(self, DamageKind::ReadError | DamageKind::TimedOut)
    }
}

/// Something wrong with the input that did not stop decoding.
#[derive(Clone, Debug)]
pub struct InputDamage {
    pub kind: DamageKind,
    /// Index of the next frame to be returned when the damage was met.
    pub at_frame: u64,
    /// Byte position of the packet in the file, when known.
    pub byte_pos: Option<u64>,
    pub message: String,
}
