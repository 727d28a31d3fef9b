//! Demux and decode the best video stream into [`DecodedFrame`]s (FFmpeg's own reference-counted
//! pictures, read in place through [`Planes`]) or, copied, into [`Yuv420`] frames.
//!
//! Packets are read one at a time (not with `Input::packets()`, whose iterator ends silently on
//! I/O errors) so that the end of file, damaged data and real read errors are told apart. Audio
//! packets met on the way are handed to the caller untouched for stream copy.
//!
//! Over 600 lines: the reader's state (demuxer, decoder, scaler, frame count and damage log) is
//! used by every step of reading a packet; apart, each step would need all of it.

use std::path::{Path, PathBuf};

use ffmpeg::codec::threading;
use ffmpeg::format::Pixel;
use ffmpeg::software::scaling;
use ffmpeg::{ffi, media, Rational};
use ffmpeg_next as ffmpeg;

use super::{log, VideoError};
use crate::color::{ColorInfo, Matrix};
use crate::frame::{Planes, Yuv420};

/// Consecutive unreadable packets after which we stop reading instead of hoping for more.
const MAX_CONSECUTIVE_READ_ERRORS: usize = 64;
/// Damage records kept per input; a badly broken file must not grow memory without bound.
const MAX_DAMAGE_RECORDS: usize = 100;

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
    /// Frame count from the container, when it says.
    pub frames_hint: Option<u64>,
    pub duration_s: Option<f64>,
    pub color: ColorInfo,
    /// The stream's display matrix (rotation), to be copied to the output.
    pub display_matrix: Option<[i32; 9]>,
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
            duration_s: None,
            color,
            display_matrix: None,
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
    /// Decoding threads asked for (0: automatic).
    threads: usize,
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
        log::init();
        check_readable_file(path)?;
        // Until the decoder is open, FFmpeg's log lines are this file's (see `log::opening`).
        let _opening = log::opening();
        log::clear();
        let input = ffmpeg::format::input(&path)
            .map_err(|e| VideoError::ffmpeg(path, "cannot open as video", e))?;
        let stream = match input.streams().best(media::Type::Video) {
            Some(s) => s,
            None => {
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
        let time_base = stream.time_base();
        let frame_rate = stream.rate();
        let avg_frame_rate = stream.avg_frame_rate();
        let frames_hint = (stream.frames() > 0).then_some(stream.frames() as u64);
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

        let (width, height) = (decoder.width() as usize, decoder.height() as usize);
        if width == 0 || height == 0 {
            return Err(VideoError::Unsupported {
                path: path.to_path_buf(),
                reason: format!("video stream has no size ({width}x{height})"),
            });
        }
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
            duration_s,
            color,
            display_matrix,
            audio_streams,
            codec_name,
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
            threads,
        })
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

    /// Decode keyframes only (`true`: every other packet is read and dropped undecoded, which
    /// costs next to nothing), or every frame again (`false`). For readers that sample a file.
    pub fn keyframes_only(&mut self, on: bool) {
        use ffmpeg::codec::discard::Discard;
        self.decoder.skip_frame(if on {
            Discard::NonKey
        } else {
            Discard::Default
        });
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
                    // A frame the decoder could not finish: note it and keep going.
                    self.note_damage(
                        DamageKind::DecodeFailed,
                        None,
                        format!("decoding failed: {e}"),
                    );
                    if self.eof_sent {
                        self.check_complete();
                        return Ok(None);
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
        loop {
            let mut packet = ffmpeg::Packet::empty();
            match packet.read(&mut self.input) {
                Ok(()) => {
                    self.consecutive_read_errors = 0;
                    if packet.stream() == self.stream_index {
                        let pos = (packet.position() >= 0).then_some(packet.position() as u64);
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
                    } else if self.info.audio_streams.contains(&packet.stream()) {
                        on_audio(packet);
                    }
                }
                Err(ffmpeg::Error::Eof) => return self.send_eof(),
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

    /// A container that promised more frames than it delivered was cut off.
    fn check_complete(&mut self) {
        if let Some(expected) = self.info.frames_hint {
            // A frame or two of slack: edit lists and B-frame delay can hide the last frames.
            if self.frames_out + 2 < expected
                && !self.damage.iter().any(|d| d.kind == DamageKind::EndsEarly)
            {
                let msg = format!(
                    "input ends early: decoded {} of {} frames (file truncated?)",
                    self.frames_out, expected
                );
                self.note_damage(DamageKind::EndsEarly, None, msg);
            }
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
        let (w, h) = (self.info.width, self.info.height);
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

fn check_readable_file(path: &Path) -> Result<(), VideoError> {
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
    if meta.len() == 0 {
        return Err(VideoError::Empty(path.to_path_buf()));
    }
    // Open it ourselves first: FFmpeg reports permission problems as a bare errno.
    std::fs::File::open(path)
        .map(drop)
        .map_err(|e| VideoError::Unreadable {
            path: path.to_path_buf(),
            source: e,
        })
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
