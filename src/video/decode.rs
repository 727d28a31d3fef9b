//! Demux and decode the best video stream into [`DecodedFrame`]s (FFmpeg's own reference-counted
//! pictures, read in place through [`Planes`]) or, copied, into [`Yuv420`] frames.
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
//! Over 600 lines: the reader's state (demuxer, decoder, scaler, frame count and damage log) is
//! used by every step of reading a packet; apart, each step would need all of it.

use std::path::{Path, PathBuf};

use ffmpeg::codec::threading;
use ffmpeg::format::Pixel;
use ffmpeg::software::scaling;
use ffmpeg::{ffi, media, Rational};
use ffmpeg_next as ffmpeg;

use super::rotate::{rotate_plane, Rotation};
use super::{log, VideoError};
use crate::color::{ColorInfo, Matrix};
use crate::frame::{Planes, Yuv420};

/// Consecutive unreadable packets after which we stop reading instead of hoping for more.
const MAX_CONSECUTIVE_READ_ERRORS: usize = 64;
/// Damage records kept per input; a badly broken file must not grow memory without bound.
const MAX_DAMAGE_RECORDS: usize = 100;
/// How far the audio is read ahead of the video (seconds of stream time): enough for the muxer to
/// interleave, little enough that audio waiting for its video stays small. Audio more than this
/// past the last video frame is not read: there is no picture to go with it.
const AUDIO_LEAD_S: f64 = 1.0;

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
}

impl DamageKind {
    /// The input could not be read to its end: what was read was processed and kept, but the
    /// run is not a success. Skipped packets in the middle are not this.
    pub fn cuts_input_short(self) -> bool {
        matches!(self, DamageKind::ReadError | DamageKind::EndsEarly)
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

/// A `SwsContext` wrapper that may move between threads.
struct Scaler {
    ctx: scaling::Context,
    key: (Pixel, u32, u32),
}
// SAFETY: an SwsContext holds no thread-local state; we only ever use it from one thread at a
// time (the reader is owned by the decode thread), which is all FFmpeg requires.
unsafe impl Send for Scaler {}

/// A decoded picture as FFmpeg returned it: reference-counted, rows padded to FFmpeg's strides,
/// always 8-bit 4:2:0 at the stream's size (the reader converts other formats). Stages read it
/// where it lies ([`Self::planes`]) instead of a packed copy (1.4 MB per 720p frame), and give
/// it back ([`Self::release`]) as soon as they are done, so FFmpeg's buffer pool stays small.
pub struct DecodedFrame {
    frame: ffmpeg::frame::Video,
    color: ColorInfo,
}

impl DecodedFrame {
    /// A frame with no picture yet, to decode into.
    pub fn new() -> Self {
        DecodedFrame {
            frame: ffmpeg::frame::Video::empty(),
            color: ColorInfo::default(),
        }
    }

    /// The picture, or `None` before a decode and after [`Self::release`].
    pub fn planes(&self) -> Option<Planes<'_>> {
        let f = &self.frame;
        if !matches!(f.format(), Pixel::YUV420P | Pixel::YUVJ420P) || f.planes() < 3 {
            return None;
        }
        let (w, h) = (f.width() as usize, f.height() as usize);
        // ffmpeg-next sizes `data(i)` as stride × plane height, which `Planes::new` checks
        // covers every row (and that no stride is narrower than its plane).
        Some(Planes::new(
            w,
            h,
            self.color,
            (f.data(0), f.stride(0)),
            (f.data(1), f.stride(1)),
            (f.data(2), f.stride(2)),
        ))
    }

    /// Drop the reference to the picture's buffer (back to FFmpeg's pool); the frame stays
    /// ready for the next decode.
    pub fn release(&mut self) {
        // A fresh AVFrame rather than `av_frame_unref` through the FFI: ffmpeg-next has no safe
        // unref, and the allocation of a few hundred bytes is nothing next to a frame's work.
        self.frame = ffmpeg::frame::Video::empty();
    }
}

impl Default for DecodedFrame {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for DecodedFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DecodedFrame")
            .field("format", &self.frame.format())
            .field("width", &self.frame.width())
            .field("height", &self.frame.height())
            .field("color", &self.color)
            .finish()
    }
}

/// An open input file with its video decoder.
pub struct VideoReader {
    path: PathBuf,
    input: ffmpeg::format::context::Input,
    decoder: ffmpeg::decoder::Video,
    stream_index: usize,
    info: VideoInfo,
    /// Where [`Self::next_frame`] decodes before copying.
    spare: DecodedFrame,
    scaler: Option<Scaler>,
    eof_sent: bool,
    frames_out: u64,
    last_pts: Option<i64>,
    damage: Vec<InputDamage>,
    consecutive_read_errors: usize,
    /// Decoding errors met while draining the decoder (a bound, should it never say EOF).
    errors_after_eof: usize,
    /// Decoding threads asked for (0: automatic).
    threads: usize,
    audio: AudioSide,
    /// The turn applied to every frame, and the size the decoder gives before it.
    rotation: Rotation,
    decoded_size: (usize, usize),
    /// The latest video packet time read so far (seconds), which the audio is kept ahead of.
    video_read_s: f64,
    /// Things that did not stop decoding and are not damage to the video (audio trouble).
    warnings: Vec<String>,
    /// [`Self::decode_only`]'s choice of frames, and the decoder's `skip_frame` as last set.
    wanted: Option<WantedFrames>,
    skip: ffmpeg::codec::discard::Discard,
    /// [`Self::skip_to_keyframe_after`]: video packets are dropped until a keyframe after this
    /// time (seconds).
    key_after: Option<f64>,
}

/// Which frames a reader decodes besides the reference frames ([`VideoReader::decode_only`]):
/// asked with each video packet's time (seconds; `None`: the packet has none).
pub type WantedFrames = Box<dyn FnMut(Option<f64>) -> bool + Send>;

/// Where the audio packets come from.
enum AudioSide {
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

struct AudioDemuxer {
    input: ffmpeg::format::context::Input,
    /// Time base of each audio stream, by stream index.
    time_bases: Vec<(usize, Rational)>,
    /// Time of the latest audio packet read (seconds).
    last_s: f64,
    done: bool,
    read_errors: usize,
}

impl VideoReader {
    /// Open `path` and its best video stream, with frame-threaded decoding on every core.
    ///
    /// # Errors
    /// A missing file, a directory, an empty file, something FFmpeg cannot read, or a file with no
    /// video stream: each a [`VideoError`] naming the file.
    pub fn open(path: &Path) -> Result<Self, VideoError> {
        Self::open_with_threads(path, 0)
    }

    /// Whether `path` can be opened again after a first reader has read from it: a file or a
    /// URL can, standard input, a pipe or a FIFO cannot (what one reader took is gone).
    pub fn can_reopen(path: &Path) -> bool {
        match Source::of(path) {
            Source::Stdin => false,
            Source::Url => true,
            Source::Local => {
                !path.to_string_lossy().starts_with("pipe:")
                    && std::fs::metadata(path).map_or(true, |m| m.is_file())
            }
        }
    }

    /// Whether FFmpeg decodes on the calling thread (one decoding thread), so a call to
    /// [`Self::next_frame`] is all computation rather than mostly waiting for its frame threads.
    pub fn decodes_on_caller(&self) -> bool {
        self.threads == 1
    }

    /// Like [`Self::open`] with `threads` decoding threads (0: one per core). A caller that
    /// limits its own threads (`lanetrack run --threads`, files decoded side by side) limits
    /// the decoder's too, or FFmpeg's frame threads take the cores back.
    ///
    /// # Errors
    /// As [`Self::open`].
    pub fn open_with_threads(path: &Path, threads: usize) -> Result<Self, VideoError> {
        Self::open_stream(path, threads, None)
    }

    /// Like [`Self::open_with_threads`], decoding video stream `stream` (its index in the file)
    /// instead of the one with the most pixels.
    ///
    /// # Errors
    /// As [`Self::open`], and [`VideoError::NoSuchStream`] when `stream` is not a video stream.
    pub fn open_stream(
        path: &Path,
        threads: usize,
        stream: Option<usize>,
    ) -> Result<Self, VideoError> {
        log::init();
        let source = Source::of(path);
        let reopenable = match source {
            Source::Local => check_readable_file(path)?,
            Source::Stdin | Source::Url => false,
        };
        // Until the decoder is open, FFmpeg's log lines are this file's (see `log::opening`).
        let _opening = log::opening();
        log::clear();
        let input = ffmpeg::format::input(&source.ffmpeg_name(path))
            .map_err(|e| VideoError::ffmpeg(path, "cannot open as video", e))?;
        let chosen = choose_video_stream(&input, stream).ok_or_else(|| VideoError::NoSuchStream {
            path: path.to_path_buf(),
            index: stream.unwrap_or(0),
            streams: describe_streams(&input),
        });
        let stream = match chosen {
            Ok(i) => input.stream(i).ok_or_else(|| VideoError::NoSuchStream {
                path: path.to_path_buf(),
                index: i,
                streams: describe_streams(&input),
            })?,
            Err(e) if stream.is_some() => return Err(e),
            Err(_) => {
                let found: Vec<String> = input
                    .streams()
                    .map(|s| format!("{:?}", s.parameters().medium()).to_lowercase())
                    .collect();
                let found = if found.is_empty() {
                    "no streams".into()
                } else {
                    found.join(", ")
                };
                return Err(VideoError::NoVideoStream {
                    path: path.to_path_buf(),
                    found,
                });
            }
        };
        let stream_index = stream.index();
        let stream_description = describe_stream(&stream);
        let time_base = stream.time_base();
        let frame_rate = stream.rate();
        let avg_frame_rate = stream.avg_frame_rate();
        let frames_hint = (stream.frames() > 0).then_some(stream.frames() as u64);
        let start_pts = (stream.start_time() != ffi::AV_NOPTS_VALUE).then_some(stream.start_time());
        // Only the stream's own duration: the container's is the longest stream's, and audio
        // that runs on past the video would make a complete file look cut off.
        let expected_end_s = (stream.duration() > 0)
            .then(|| (start_pts.unwrap_or(0) + stream.duration()) as f64 * f64::from(time_base));
        let duration_s = if stream.duration() > 0 {
            Some(stream.duration() as f64 * f64::from(time_base))
        } else if input.duration() > 0 {
            Some(input.duration() as f64 / f64::from(ffi::AV_TIME_BASE))
        } else {
            None
        };
        let display_matrix = display_matrix(&stream);

        let mut ctx = ffmpeg::codec::context::Context::from_parameters(stream.parameters())
            .map_err(|e| VideoError::ffmpeg(path, "read video stream parameters", e))?;
        // The library API defaults to one decoding thread (the CLI uses all cores); frame threads
        // with count 0 means "one per core".
        ctx.set_threading(threading::Config {
            kind: threading::Type::Frame,
            count: threads,
            ..Default::default()
        });
        let mut decoder = ctx.decoder().video().map_err(|e| {
            VideoError::ffmpeg(path, "open video decoder (codec not supported?)", e)
        })?;
        decoder.set_packet_time_base(time_base);

        let decoded_size = (decoder.width() as usize, decoder.height() as usize);
        if decoded_size.0 == 0 || decoded_size.1 == 0 {
            return Err(VideoError::Unsupported {
                path: path.to_path_buf(),
                reason: format!(
                    "video stream has no size ({}x{})",
                    decoded_size.0, decoded_size.1
                ),
            });
        }
        // Lane finding needs the road the right way up: a turn the display matrix asks for is
        // applied to the frames; any other matrix (a mirror, an odd angle) is passed on.
        let turn = display_matrix
            .as_ref()
            .and_then(Rotation::from_display_matrix);
        let rotation = turn.unwrap_or(Rotation::None);
        let display_matrix = display_matrix.filter(|_| turn.is_none());
        let (width, height) = rotation.size(decoded_size.0, decoded_size.1);
        let color = color_info(
            decoder.format(),
            decoder.color_space(),
            decoder.color_range(),
        );
        let audio_streams = input
            .streams()
            .filter(|s| s.parameters().medium() == media::Type::Audio)
            .map(|s| s.index())
            .collect();
        let codec_name = decoder
            .codec()
            .map(|c| c.name().to_string())
            .unwrap_or_default();
        let info = VideoInfo {
            width,
            height,
            frame_rate,
            avg_frame_rate,
            time_base,
            frames_hint,
            stream_index,
            stream_description,
            start_pts,
            expected_end_s,
            duration_s,
            color,
            display_matrix,
            rotation: rotation.degrees(),
            audio_streams,
            codec_name,
        };
        let mut warnings = Vec::new();
        for s in input.streams() {
            let (i, kind) = (s.index(), s.parameters().medium());
            if kind == media::Type::Video && i != stream_index && !is_attached_picture(&s) {
                warnings.push(format!(
                    "{} processed; {} not (choose with --stream N)",
                    info.stream_description,
                    describe_stream(&s)
                ));
            } else if kind == media::Type::Subtitle {
                warnings.push(format!(
                    "{} not kept: the annotated MP4 carries no subtitles",
                    describe_stream(&s)
                ));
            }
        }
        let mut input = input;
        let audio_streams = &info.audio_streams;
        set_discard(&mut input, |i| {
            i == stream_index || audio_streams.contains(&i)
        });
        let audio = if info.audio_streams.is_empty() {
            AudioSide::Off
        } else if reopenable {
            AudioSide::Pending
        } else {
            // Standard input, a pipe or a URL: a second reader would take bytes from the first
            // (or fetch it all again), so the audio comes with the video.
            AudioSide::Shared
        };
        Ok(VideoReader {
            path: path.to_path_buf(),
            input,
            decoder,
            stream_index,
            info,
            spare: DecodedFrame::new(),
            scaler: None,
            eof_sent: false,
            frames_out: 0,
            last_pts: None,
            damage: Vec::new(),
            consecutive_read_errors: 0,
            errors_after_eof: 0,
            threads,
            audio,
            rotation,
            decoded_size,
            video_read_s: f64::NEG_INFINITY,
            warnings,
            wanted: None,
            skip: ffmpeg::codec::discard::Discard::Default,
            key_after: None,
        })
    }

    /// Read no audio at all (no video is written, or its audio is dropped): the audio streams
    /// are then discarded like any other unused stream.
    pub fn without_audio(&mut self) {
        self.audio = AudioSide::Off;
        let video = self.stream_index;
        set_discard(&mut self.input, |i| i == video);
    }

    /// Trouble that did not stop decoding and is not damage to the video (audio that could not
    /// be read to its end).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    pub fn info(&self) -> &VideoInfo {
        &self.info
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The input container, for setting up stream copy of its audio.
    pub fn input(&self) -> &ffmpeg::format::context::Input {
        &self.input
    }

    /// Damage met so far (corrupt packets, read errors, early end).
    pub fn damage(&self) -> &[InputDamage] {
        &self.damage
    }

    /// Jump to the keyframe at or before `seconds` from the start (the next frame decoded is
    /// that keyframe, or the first frame after it), for readers that sample a file rather than
    /// play it through (the automatic bird's-eye view). Returns `false`, and changes nothing
    /// that was not already lost, when the input cannot seek (a pipe, some raw streams): the
    /// caller then reads on from where it is.
    pub fn seek_to(&mut self, seconds: f64) -> bool {
        let ts = (seconds.max(0.0) * f64::from(ffi::AV_TIME_BASE)) as i64;
        if self.input.seek(ts, ..ts + 1).is_err() {
            return false;
        }
        // Frames queued before the jump belong to the old position.
        self.decoder.flush();
        self.eof_sent = false;
        self.last_pts = None;
        true
    }

    /// How many keyframes the container's index lists for the video stream (MP4 and MOV list
    /// every frame when the file is opened), or `None` when it lists none (no index: a stream
    /// such as MPEG-TS, which is only known by reading it). For readers that sample a file:
    /// seeking is no use in a file with one keyframe.
    pub fn indexed_keyframes(&self) -> Option<usize> {
        let stream = self.input.stream(self.stream_index)?;
        // SAFETY: `st` is a stream of `self.input`, which outlives this call and is not used
        // by anything else during it; each entry is read at once, before any other call on
        // the context could move the index. `avformat_index_get_entry` only reads the stream
        // (its `*mut` parameter is FFmpeg's older API, not a write).
        unsafe {
            let st = stream.as_ptr();
            let n = ffi::avformat_index_get_entries_count(st);
            if n <= 0 {
                return None;
            }
            let keyframes = (0..n)
                .filter(|&i| {
                    let e = ffi::avformat_index_get_entry(st.cast_mut(), i);
                    !e.is_null() && (*e).flags() & ffi::AVINDEX_KEYFRAME != 0
                })
                .count();
            Some(keyframes)
        }
    }

    /// Read on to the first keyframe whose time is after `seconds`, dropping the video packets
    /// before it undecoded (which costs next to nothing), and decode every frame from there.
    /// For readers that sample a file: the frames still in the decoder are dropped, so the next
    /// frame decoded is that keyframe.
    ///
    /// Packets are dropped here rather than by the decoder's `skip_frame`: a decoder that
    /// reorders frames (a stream with B-frames) gives a keyframe only after the packets that
    /// follow it are sent, so a decoder told to skip non-keyframes until it gives one had
    /// already dropped the frames after it, and the next frames decoded came from the next
    /// keyframes on (measured on x264's defaults: a landing's "next" frames were a second
    /// further on, where another sampling reader had landed).
    pub fn skip_to_keyframe_after(&mut self, seconds: f64) {
        // The frames still in the decoder come before the jump: none of them is wanted (nor
        // drained at the end of the file if no keyframe follows), and the keyframe must come
        // out first.
        self.decoder.flush();
        self.key_after = Some(seconds);
    }

    /// Decode only the frames `wanted` asks for (called with each video packet's time in
    /// seconds, `None` when the packet has none) and those other frames are predicted from;
    /// the rest (non-reference frames, such as most B-frames of a stream that has them) are
    /// read and dropped undecoded. The frames that are decoded are exactly what a full decode
    /// gives them, since nothing decoded depends on what is skipped. For a reader that takes
    /// frames spread through a file it cannot seek in (the automatic view on a short clip):
    /// on a stream with B-frames (x264's defaults) about half the frames need no decoding, on
    /// one without (most dashcams) every frame is still decoded. `None`: every frame again.
    pub fn decode_only(&mut self, wanted: Option<WantedFrames>) {
        self.wanted = wanted;
        self.set_skip(ffmpeg::codec::discard::Discard::Default);
    }

    fn set_skip(&mut self, skip: ffmpeg::codec::discard::Discard) {
        if self.skip != skip {
            self.decoder.skip_frame(skip);
            self.skip = skip;
        }
    }

    /// Decode the next frame into `out` (reshaped to the stream's size), a packed copy of
    /// [`Self::next_decoded`]'s picture. Audio packets read on the way go to `on_audio`. Returns
    /// `None` at the end of the stream, after draining the decoder.
    ///
    /// # Errors
    /// As [`Self::next_decoded`].
    pub fn next_frame(
        &mut self,
        out: &mut Yuv420,
        on_audio: &mut dyn FnMut(ffmpeg::Packet),
    ) -> Result<Option<FrameTime>, VideoError> {
        let mut spare = std::mem::take(&mut self.spare);
        let decoded = self.next_decoded(&mut spare, on_audio);
        if let (Ok(Some(_)), Some(p)) = (&decoded, spare.planes()) {
            out.copy_from(&p);
        }
        spare.release();
        self.spare = spare;
        decoded
    }

    /// Decode the next frame into `out` without copying it: `out` holds FFmpeg's picture (4:2:0
    /// at the stream's size; other formats and mid-stream size changes are converted) until it
    /// is released or decoded into again. Audio packets read on the way go to `on_audio`.
    /// Returns `None` at the end of the stream, after draining the decoder.
    ///
    /// # Errors
    /// Only failures that make further decoding impossible; damaged data is recorded in
    /// [`damage`](Self::damage) and decoding goes on.
    pub fn next_decoded(
        &mut self,
        out: &mut DecodedFrame,
        on_audio: &mut dyn FnMut(ffmpeg::Packet),
    ) -> Result<Option<FrameTime>, VideoError> {
        loop {
            // `avcodec_receive_frame` drops whatever `out` held first.
            match self.decoder.receive_frame(&mut out.frame) {
                Ok(()) => {
                    let time = self.frame_time(&out.frame);
                    self.conform(out)?;
                    self.frames_out += 1;
                    return Ok(Some(time));
                }
                Err(ffmpeg::Error::Eof) => {
                    self.check_complete();
                    return Ok(None);
                }
                Err(ffmpeg::Error::Other { errno }) if errno == ffi::EAGAIN => {}
                Err(e) => {
                    // A frame the decoder could not finish: note it and keep going. After the
                    // end of input too: with frame threads, the frames queued behind a bad one
                    // still drain (only EOF says nothing more will come).
                    self.note_damage(
                        DamageKind::DecodeFailed,
                        None,
                        format!("decoding failed: {e}"),
                    );
                    if self.eof_sent {
                        self.errors_after_eof += 1;
                        if self.errors_after_eof >= MAX_CONSECUTIVE_READ_ERRORS {
                            self.check_complete();
                            return Ok(None);
                        }
                        continue;
                    }
                }
            }
            if self.eof_sent {
                // The decoder said EAGAIN after EOF: nothing more will come.
                self.check_complete();
                return Ok(None);
            }
            self.feed_decoder(on_audio)?;
        }
    }

    /// Read packets until one has been sent to the decoder, or the end of input is signalled.
    fn feed_decoder(&mut self, on_audio: &mut dyn FnMut(ffmpeg::Packet)) -> Result<(), VideoError> {
        if matches!(self.audio, AudioSide::Pending) {
            self.start_audio();
        }
        let tb = f64::from(self.info.time_base);
        loop {
            let mut packet = ffmpeg::Packet::empty();
            match packet.read(&mut self.input) {
                Ok(()) => {
                    self.consecutive_read_errors = 0;
                    if packet.stream() == self.stream_index {
                        if let Some(t) = packet.dts().or(packet.pts()) {
                            self.video_read_s = self.video_read_s.max(t as f64 * tb);
                        }
                        self.pump_audio(self.video_read_s + AUDIO_LEAD_S, on_audio);
                        let pos = (packet.position() >= 0).then_some(packet.position() as u64);
                        // Set per packet: with frame threads FFmpeg copies `skip_frame` to
                        // the thread that decodes this packet when it is sent.
                        let t = packet.pts().map(|p| p as f64 * tb);
                        if let Some(after) = self.key_after {
                            // A keyframe without a time may be the one wanted: take it.
                            if !(packet.is_key() && t.is_none_or(|t| t > after)) {
                                continue;
                            }
                            self.key_after = None;
                        }
                        if let Some(skip) = self.wanted.as_mut().map(|wanted| {
                            use ffmpeg::codec::discard::Discard;
                            if wanted(t) {
                                Discard::Default
                            } else {
                                Discard::NonReference
                            }
                        }) {
                            self.set_skip(skip);
                        }
                        match self.decoder.send_packet(&packet) {
                            Ok(()) => return Ok(()),
                            Err(ffmpeg::Error::InvalidData) => {
                                let why =
                                    log::take_recent().unwrap_or_else(|| "invalid data".into());
                                self.note_damage(
                                    DamageKind::CorruptPacket,
                                    pos,
                                    format!("corrupt video packet skipped: {why}"),
                                );
                            }
                            Err(e) => {
                                self.note_damage(
                                    DamageKind::RejectedPacket,
                                    pos,
                                    format!("video packet rejected: {e}"),
                                );
                            }
                        }
                    } else if matches!(self.audio, AudioSide::Shared)
                        && self.info.audio_streams.contains(&packet.stream())
                    {
                        on_audio(packet);
                    }
                }
                Err(ffmpeg::Error::Eof) => {
                    // The audio that goes with the last frames (and a little after).
                    self.pump_audio(self.video_read_s + AUDIO_LEAD_S, on_audio);
                    return self.send_eof();
                }
                Err(e) => {
                    self.consecutive_read_errors += 1;
                    let why = log::take_recent()
                        .map(|d| format!(" ({d})"))
                        .unwrap_or_default();
                    self.note_damage(DamageKind::ReadError, None, format!("read error: {e}{why}"));
                    if self.consecutive_read_errors >= MAX_CONSECUTIVE_READ_ERRORS {
                        return self.send_eof();
                    }
                }
            }
        }
    }

    /// Open the audio's own demuxer, or fall back to reading it with the video.
    fn start_audio(&mut self) {
        match self.open_audio_demuxer() {
            Some(a) => {
                let video = self.stream_index;
                set_discard(&mut self.input, |i| i == video);
                self.audio = AudioSide::Split(Box::new(a));
            }
            None => self.audio = AudioSide::Shared,
        }
    }

    fn open_audio_demuxer(&self) -> Option<AudioDemuxer> {
        let _opening = log::opening();
        let input = ffmpeg::format::input(&self.path).ok();
        // Lines logged by this second open are not about anything the user asked for.
        log::clear();
        let mut input = input?;
        // The same file opened again has the same streams; checked anyway, since the writer
        // maps audio packets to its streams by index.
        let mut time_bases = Vec::new();
        for &i in &self.info.audio_streams {
            let (a, b) = (input.stream(i)?, self.input.stream(i)?);
            if a.parameters().id() != b.parameters().id() {
                return None;
            }
            time_bases.push((i, a.time_base()));
        }
        let audio = &self.info.audio_streams;
        set_discard(&mut input, |i| audio.contains(&i));
        Some(AudioDemuxer {
            input,
            time_bases,
            last_s: f64::NEG_INFINITY,
            done: false,
            read_errors: 0,
        })
    }

    /// Hand over audio packets until the audio is `until_s` seconds in (or ends). Audio trouble
    /// is a warning: it never stops the video.
    fn pump_audio(&mut self, until_s: f64, on_audio: &mut dyn FnMut(ffmpeg::Packet)) {
        let AudioSide::Split(a) = &mut self.audio else {
            return;
        };
        while !a.done && a.last_s <= until_s {
            let mut packet = ffmpeg::Packet::empty();
            match packet.read(&mut a.input) {
                Ok(()) => {
                    a.read_errors = 0;
                    let Some(&(_, tb)) = a.time_bases.iter().find(|(i, _)| *i == packet.stream())
                    else {
                        continue;
                    };
                    if let Some(t) = packet.dts().or(packet.pts()) {
                        a.last_s = a.last_s.max(t as f64 * f64::from(tb));
                    }
                    on_audio(packet);
                }
                Err(ffmpeg::Error::Eof) => a.done = true,
                Err(e) => {
                    a.read_errors += 1;
                    if a.read_errors >= MAX_CONSECUTIVE_READ_ERRORS {
                        a.done = true;
                        let at = if a.last_s.is_finite() {
                            format!("after {:.2} s", a.last_s.max(0.0))
                        } else {
                            "from the start".to_string()
                        };
                        self.warnings.push(format!(
                            "audio could not be read {at} ({e}); the video goes on without it"
                        ));
                    }
                }
            }
        }
    }

    fn send_eof(&mut self) -> Result<(), VideoError> {
        self.eof_sent = true;
        match self.decoder.send_eof() {
            Ok(()) => Ok(()),
            // With frame threads a bad packet's error surfaces on a later call, this one
            // included; FFmpeg has queued the end of stream before decoding, so the frames
            // still inside drain as usual. Damage, not a failure.
            Err(ffmpeg::Error::InvalidData) => {
                let why = log::take_recent().unwrap_or_else(|| "invalid data".into());
                self.note_damage(
                    DamageKind::CorruptAtEnd,
                    None,
                    format!("corrupt video data at the end: {why}"),
                );
                Ok(())
            }
            Err(e) => Err(VideoError::ffmpeg(&self.path, "flush video decoder", e)),
        }
    }

    fn note_damage(&mut self, kind: DamageKind, byte_pos: Option<u64>, message: String) {
        if self.damage.len() < MAX_DAMAGE_RECORDS {
            self.damage.push(InputDamage {
                kind,
                at_frame: self.frames_out,
                byte_pos,
                message,
            });
        }
    }

    /// A video that stops well before the time its container gives was cut off. Time, not a
    /// frame count: an edit list (a stream-copied cut) hides packets the count includes, and a
    /// fragmented MP4 has no count at all, only the sample durations of its fragments.
    fn check_complete(&mut self) {
        let Some(expected) = self.info.expected_end_s else {
            return;
        };
        if self.damage.iter().any(|d| d.kind == DamageKind::EndsEarly) {
            return;
        }
        let step = nominal_step(&self.info) as f64 * f64::from(self.info.time_base);
        let tb = f64::from(self.info.time_base);
        let start = self.info.start_pts.unwrap_or(0) as f64 * tb;
        // Where the last frame ends; nothing decoded ends at the stream's start.
        let reached = self.last_pts.map_or(start, |p| p as f64 * tb + step);
        // Two frames (at least 0.1 s) of slack: B-frame delay and rounding of durations.
        if reached + (2.0 * step).max(0.1) < expected {
            let msg = format!(
                "input ends early: decoded {} frames, {:.2} s of {:.2} s (file truncated?)",
                self.frames_out,
                (reached - start).max(0.0),
                expected - start
            );
            self.note_damage(DamageKind::EndsEarly, None, msg);
        }
    }

    fn frame_time(&mut self, frame: &ffmpeg::frame::Video) -> FrameTime {
        let tb = f64::from(self.info.time_base);
        // Best-effort timestamp; when it is missing or goes backwards, step one nominal frame.
        let step = nominal_step(&self.info);
        let pts = match (frame.timestamp(), self.last_pts) {
            (Some(p), Some(last)) if p <= last => last + step,
            (Some(p), _) => p,
            (None, Some(last)) => last + step,
            (None, None) => 0,
        };
        self.last_pts = Some(pts);
        FrameTime {
            pts,
            pts_s: pts as f64 * tb,
        }
    }

    /// Leave `out` 4:2:0 at the stream's size: as decoded when it is (no copy), else converted
    /// (other pixel formats, mid-stream size changes) into a picture of its own.
    fn conform(&mut self, out: &mut DecodedFrame) -> Result<(), VideoError> {
        out.color = self.info.color;
        self.conform_format(out)?;
        if self.rotation != Rotation::None {
            self.turn_upright(out);
        }
        Ok(())
    }

    /// Turn `out` (4:2:0 at the decoded size) by the stream's rotation, into a new picture.
    fn turn_upright(&mut self, out: &mut DecodedFrame) {
        let src = std::mem::replace(&mut out.frame, ffmpeg::frame::Video::empty());
        let (w, h) = (src.width() as usize, src.height() as usize);
        let (dw, dh) = self.rotation.size(w, h);
        let mut dst = ffmpeg::frame::Video::new(src.format(), dw as u32, dh as u32);
        for p in 0..3 {
            let (pw, ph) = (src.plane_width(p) as usize, src.plane_height(p) as usize);
            let (ss, ds) = (src.stride(p), dst.stride(p));
            rotate_plane(src.data(p), ss, pw, ph, dst.data_mut(p), ds, self.rotation);
        }
        dst.set_pts(src.pts());
        out.frame = dst;
    }

    /// Leave `out` 4:2:0 at the decoded size (before any rotation).
    fn conform_format(&mut self, out: &mut DecodedFrame) -> Result<(), VideoError> {
        let (w, h) = self.decoded_size;
        let raw = &out.frame;
        let fmt = raw.format();
        let same_size = raw.width() as usize == w && raw.height() as usize == h;
        if same_size && matches!(fmt, Pixel::YUV420P | Pixel::YUVJ420P) {
            return Ok(());
        }
        let target = if self.info.color.full_range {
            Pixel::YUVJ420P
        } else {
            Pixel::YUV420P
        };
        let key = (fmt, raw.width(), raw.height());
        if self.scaler.as_ref().is_none_or(|s| s.key != key) {
            let ctx = scaling::Context::get(
                fmt,
                key.1,
                key.2,
                target,
                w as u32,
                h as u32,
                scaling::Flags::BILINEAR,
            )
            .map_err(|e| VideoError::ffmpeg(&self.path, "set up pixel format conversion", e))?;
            self.scaler = Some(Scaler { ctx, key });
        }
        // The decoded picture is the source; `out` gets a new one, allocated by the scaler
        // (rare formats only: the common case above returns before this).
        let raw = std::mem::replace(&mut out.frame, ffmpeg::frame::Video::empty());
        if let Some(s) = self.scaler.as_mut() {
            s.ctx
                .run(&raw, &mut out.frame)
                .map_err(|e| VideoError::ffmpeg(&self.path, "convert pixel format", e))?;
        }
        Ok(())
    }
}

/// Demux only the streams `keep` says (the others are skipped without being read where the
/// container allows, and can neither stop nor slow the ones used).
fn set_discard(input: &mut ffmpeg::format::context::Input, keep: impl Fn(usize) -> bool) {
    for i in 0..input.nb_streams() as usize {
        if let Some(mut s) = input.stream_mut(i) {
            let d = if keep(i) {
                ffi::AVDiscard::AVDISCARD_DEFAULT
            } else {
                ffi::AVDiscard::AVDISCARD_ALL
            };
            // SAFETY: the stream belongs to `input`, held mutably; `discard` is a plain field
            // the demuxer reads before each packet.
            unsafe { (*s.as_mut_ptr()).discard = d };
        }
    }
}

fn nominal_step(info: &VideoInfo) -> i64 {
    let rate = if info.frame_rate.numerator() > 0 {
        info.frame_rate
    } else {
        info.avg_frame_rate
    };
    if rate.numerator() <= 0 || rate.denominator() <= 0 {
        return 1;
    }
    // One frame in stream time-base units, at least 1.
    let step = f64::from(rate.invert()) / f64::from(info.time_base);
    (step.round() as i64).max(1)
}

/// "stream 1: h264 1280x720", "stream 2: audio aac".
fn describe_stream(s: &ffmpeg::format::stream::Stream) -> String {
    let par = s.parameters();
    let codec = par.id().name();
    // SAFETY: the parameters belong to the stream, valid while `s` is.
    let (w, h) = unsafe { ((*par.as_ptr()).width, (*par.as_ptr()).height) };
    match par.medium() {
        media::Type::Video => format!("stream {}: {codec} {w}x{h}", s.index()),
        m => format!(
            "stream {}: {} {codec}",
            s.index(),
            format!("{m:?}").to_lowercase()
        ),
    }
}

fn describe_streams(input: &ffmpeg::format::context::Input) -> String {
    let all: Vec<String> = input.streams().map(|s| describe_stream(&s)).collect();
    if all.is_empty() {
        "no streams".into()
    } else {
        all.join(", ")
    }
}

/// A cover picture stored as a video stream (MP4/MKV artwork), never the video.
fn is_attached_picture(s: &ffmpeg::format::stream::Stream) -> bool {
    s.disposition()
        .contains(ffmpeg::format::stream::Disposition::ATTACHED_PIC)
}

/// The video stream to decode: `wanted` if it is one; else, as FFmpeg's command line chooses,
/// the one with the most pixels (a dashcam's thumbnail track may come first), ties going to
/// FFmpeg's best-stream pick, then to the first.
fn choose_video_stream(
    input: &ffmpeg::format::context::Input,
    wanted: Option<usize>,
) -> Option<usize> {
    let is_video = |s: &ffmpeg::format::stream::Stream| {
        s.parameters().medium() == media::Type::Video && !is_attached_picture(s)
    };
    if let Some(n) = wanted {
        return input.stream(n).filter(is_video).map(|s| s.index());
    }
    let pixels = |s: &ffmpeg::format::stream::Stream| {
        let par = s.parameters();
        // SAFETY: the parameters belong to the stream, valid while `s` is.
        let (w, h) = unsafe { ((*par.as_ptr()).width, (*par.as_ptr()).height) };
        i64::from(w.max(0)) * i64::from(h.max(0))
    };
    let best = input.streams().best(media::Type::Video).map(|s| s.index());
    let most = input.streams().filter(is_video).map(|s| pixels(&s)).max()?;
    let tied: Vec<usize> = input
        .streams()
        .filter(|s| is_video(s) && pixels(s) == most)
        .map(|s| s.index())
        .collect();
    match best {
        Some(b) if tied.contains(&b) => Some(b),
        _ => tied.first().copied(),
    }
}

/// What kind of input a path names.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Source {
    /// `-`: standard input.
    Stdin,
    /// `scheme://...`: FFmpeg's own protocols (http, https, rtsp, ...).
    Url,
    /// A path: a file, a pipe or FIFO, a device.
    Local,
}

impl Source {
    fn of(path: &Path) -> Source {
        let s = path.to_string_lossy();
        if s == "-" {
            return Source::Stdin;
        }
        // A URL scheme: letters, digits, `+ - .`, starting with a letter, before `://`.
        match s.split_once("://") {
            Some((scheme, _))
                if scheme.len() > 1
                    && scheme.starts_with(|c: char| c.is_ascii_alphabetic())
                    && scheme
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c)) =>
            {
                Source::Url
            }
            _ => Source::Local,
        }
    }

    /// The name to hand FFmpeg.
    fn ffmpeg_name(self, path: &Path) -> PathBuf {
        match self {
            Source::Stdin => PathBuf::from("pipe:0"),
            Source::Url | Source::Local => path.to_path_buf(),
        }
    }
}

/// Check a local input before FFmpeg sees it (its errors say less); `Ok(true)` for a regular
/// file, which may be opened a second time (for its audio), `Ok(false)` for a pipe, FIFO or
/// device, which is read once, as it comes.
fn check_readable_file(path: &Path) -> Result<bool, VideoError> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(VideoError::NotFound(path.to_path_buf()))
        }
        Err(e) => {
            return Err(VideoError::Unreadable {
                path: path.to_path_buf(),
                source: e,
            })
        }
    };
    if meta.is_dir() {
        return Err(VideoError::IsDirectory(path.to_path_buf()));
    }
    let unreadable = |source| VideoError::Unreadable {
        path: path.to_path_buf(),
        source,
    };
    if !meta.is_file() {
        // Opening a FIFO blocks until its writer comes, and closing it again could make the
        // writer fail: ask for permission instead. Its size says nothing (always 0).
        let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes())
            .map_err(|e| unreadable(std::io::Error::new(std::io::ErrorKind::InvalidInput, e)))?;
        // SAFETY: access(2) reads the NUL-terminated path and touches nothing else.
        if unsafe { libc::access(c.as_ptr(), libc::R_OK) } != 0 {
            return Err(unreadable(std::io::Error::last_os_error()));
        }
        return Ok(false);
    }
    if meta.len() == 0 {
        return Err(VideoError::Empty(path.to_path_buf()));
    }
    // Open it ourselves first: FFmpeg reports permission problems as a bare errno.
    std::fs::File::open(path).map_err(unreadable)?;
    Ok(true)
}

fn color_info(fmt: Pixel, space: ffmpeg::color::Space, range: ffmpeg::color::Range) -> ColorInfo {
    use ffmpeg::color::{Range, Space};
    let matrix = match space {
        Space::BT709 => Matrix::Bt709,
        Space::BT2020NCL | Space::BT2020CL => Matrix::Bt2020,
        // Untagged and everything else: BT.601, as FFmpeg itself assumes.
        _ => Matrix::Bt601,
    };
    let jpeg_format = matches!(
        fmt,
        Pixel::YUVJ420P | Pixel::YUVJ422P | Pixel::YUVJ444P | Pixel::YUVJ440P
    );
    ColorInfo {
        matrix,
        full_range: jpeg_format || range == Range::JPEG,
    }
}

/// The stream's display matrix side data, if any (phone video's rotation lives there).
fn display_matrix(stream: &ffmpeg::format::stream::Stream) -> Option<[i32; 9]> {
    // Read through the FFI: ffmpeg-next's side-data iterator panics on side-data kinds it does
    // not know, and all we need is one well-defined kind.
    // SAFETY: the stream pointer is valid for the life of `stream`; FFmpeg guarantees
    // `side_data` has `nb_side_data` entries and each entry's `data` has `size` bytes.
    unsafe {
        let st = stream.as_ptr();
        let n = (*st).nb_side_data.max(0) as usize;
        for i in 0..n {
            let sd = &*(*st).side_data.add(i);
            if sd.type_ == ffi::AVPacketSideDataType::AV_PKT_DATA_DISPLAYMATRIX && sd.size >= 36 {
                let bytes = std::slice::from_raw_parts(sd.data, 36);
                let mut m = [0i32; 9];
                for (k, v) in m.iter_mut().enumerate() {
                    *v = i32::from_ne_bytes([
                        bytes[4 * k],
                        bytes[4 * k + 1],
                        bytes[4 * k + 2],
                        bytes[4 * k + 3],
                    ]);
                }
                return Some(m);
            }
        }
    }
    None
}
