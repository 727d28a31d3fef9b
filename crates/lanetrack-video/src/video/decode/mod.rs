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
//! The audio side (`audio_side`) and the conversion of pictures to what the stages read
//! (`conform`) are modules of their own; the rest, over 600 lines, stays together: the reader's
//! state (demuxer, decoder, frame count, damage log, skipping) is used by every step of reading
//! a packet, and apart each step would need all of it.

use std::path::{Path, PathBuf};

use ffmpeg::codec::threading;
use ffmpeg::{ffi, media};
use ffmpeg_next as ffmpeg;

use super::rotate::Rotation;
use super::source::{check_readable_file, stdin_nonblocking, Source};
use super::stream::{
    choose_video_stream, coded_size, color_info, describe_stream, describe_streams, display_matrix,
    is_attached_picture, set_discard,
};
use super::watch::ReadWatch;
use super::{log, DamageKind, DecodedFrame, FrameTime, InputDamage, VideoError, VideoInfo};
use crate::frame::Yuv420;

mod audio_side;
mod conform;
mod continuity;
use audio_side::AudioSide;
use conform::Scaler;
use continuity::Continuity;

/// Consecutive unreadable packets after which we stop reading instead of hoping for more.
const MAX_CONSECUTIVE_READ_ERRORS: usize = 64;
/// Damage records kept per input; a badly broken file must not grow memory without bound.
const MAX_DAMAGE_RECORDS: usize = 100;
/// How far the audio is read ahead of the video (seconds of stream time): enough for the muxer to
/// interleave, little enough that audio waiting for its video stays small. Audio more than this
/// past the last video frame is not read: there is no picture to go with it.
const AUDIO_LEAD_S: f64 = 1.0;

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
    /// Ends a read that waits too long or after a stop (FFmpeg's interrupt callback).
    watch: ReadWatch,
    /// Keeps the timestamps going on where the input's jump (joined segments).
    continuity: Continuity,
}

/// Which frames a reader decodes besides the reference frames ([`VideoReader::decode_only`]):
/// asked with each video packet's time (seconds; `None`: the packet has none).
pub type WantedFrames = Box<dyn FnMut(Option<f64>) -> bool + Send>;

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
    /// URL of a stored file (http, ftp…) can; standard input, a pipe, a FIFO or a live stream
    /// (udp, rtp, rtsp…) cannot: what one reader took is gone, and a second listener on a UDP
    /// port fails to bind it.
    pub fn can_reopen(path: &Path) -> bool {
        match Source::of(path) {
            Source::Stdin => false,
            Source::Url => super::source::is_stored_url(path),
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
        Self::open_stream_sized(path, |_| threads, stream)
    }

    /// Like [`Self::open_stream`], its decoding threads chosen by `threads_for` from the video
    /// stream's coded size (width, height), known only once the file is open: a pipe cannot
    /// be opened twice to look first.
    ///
    /// # Errors
    /// As [`Self::open_stream`].
    pub fn open_stream_sized(
        path: &Path,
        threads_for: impl FnOnce((usize, usize)) -> usize,
        stream: Option<usize>,
    ) -> Result<Self, VideoError> {
        Self::open_watched(path, threads_for, stream, ReadWatch::default())
    }

    /// Like [`Self::open_stream_sized`], every read (the opening one too) ended by `watch`: at
    /// once after [`ReadWatch::stop`], or when one waits longer than its timeout. A read ended so
    /// is the end of the input: the frames read before it are decoded as usual.
    ///
    /// # Errors
    /// As [`Self::open_stream`]; stopped or timed out before the streams were known, the
    /// open fails.
    // Over 120 lines: opening, the stream's choice, its colour and display matrix and the
    // decoder's set-up run on one input context in the order FFmpeg requires, each error
    // naming the file.
    pub fn open_watched(
        path: &Path,
        threads_for: impl FnOnce((usize, usize)) -> usize,
        stream: Option<usize>,
        watch: ReadWatch,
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
        if source == Source::Stdin {
            stdin_nonblocking();
        }
        watch.begin_read();
        let input =
            ffmpeg::format::input_with_interrupt(&source.ffmpeg_name(path), watch.callback());
        watch.end_read();
        let input = input.map_err(|e| match e {
            // Ended by the watch: FFmpeg says only "Immediate exit requested".
            ffmpeg::Error::Exit if watch.timed_out() => VideoError::OpenTimedOut {
                path: path.to_path_buf(),
                secs: watch.timeout().map_or(0.0, |t| t.as_secs_f64()),
            },
            ffmpeg::Error::Exit if watch.stopped() => VideoError::OpenStopped {
                path: path.to_path_buf(),
            },
            e => VideoError::ffmpeg(path, "cannot open as video", e),
        })?;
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
        let threads = threads_for(coded_size(&stream));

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
        let sar = decoder.aspect_ratio();
        let sample_aspect_ratio =
            (sar.numerator() > 0 && sar.denominator() > 0 && sar.numerator() != sar.denominator())
                .then(|| match rotation.degrees() {
                    // Turned a quarter, a pixel's width becomes its height.
                    90 | 270 => sar.invert(),
                    _ => sar,
                });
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
            sample_aspect_ratio,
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
            watch,
            continuity: Continuity::default(),
        })
    }

    /// Read no audio at all (no video is written, or its audio is dropped): the audio streams
    /// are then discarded like any other unused stream.
    pub fn without_audio(&mut self) {
        self.audio = AudioSide::Off;
        let video = self.stream_index;
        set_discard(&mut self.input, |i| i == video);
    }

    /// End reading: the read under way and every later one end at once, as at the end of the
    /// input, so the frames already sent to the decoder are still given (then `None`).
    pub fn stop_reading(&mut self) {
        self.watch.stop();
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
        self.continuity.reset();
        self.audio_continuity_reset();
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
            // Stopped before the first frame: no packet more, not even those FFmpeg buffered
            // while probing (returned without any I/O, so the interrupt callback never sees
            // them), so nothing is written. Later, packets already buffered are still taken
            // (everything received is kept) until a read needs I/O and the callback ends it.
            if self.watch.stopped() && self.frames_out == 0 {
                return self.send_eof();
            }
            let mut packet = ffmpeg::Packet::empty();
            self.watch.begin_read();
            let read = packet.read(&mut self.input);
            self.watch.end_read();
            match read {
                Ok(()) => {
                    self.consecutive_read_errors = 0;
                    let in_tb = self.input.stream(packet.stream()).map(|s| s.time_base());
                    let jump = in_tb.and_then(|tb| self.continuity.fix(&mut packet, tb));
                    if let (Some(j), true) = (jump, packet.stream() == self.stream_index) {
                        self.warnings.push(format!(
                            "timestamps jump {} by {:.3} s at input time {:.3} s (near frame \
                             {}; joined segments or a clock reset?): the output goes on \
                             without a gap",
                            if j.by_s < 0.0 { "back" } else { "ahead" },
                            j.by_s.abs(),
                            j.at_s,
                            self.frames_out
                        ));
                    }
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
                // The watch ended the read (a stop, or no data for too long): the input ends
                // here, and what was read is decoded and kept.
                Err(ffmpeg::Error::Exit) if self.watch.stopped() || self.watch.timed_out() => {
                    if self.watch.timed_out() && !self.watch.stopped() {
                        let secs = self.watch.timeout().map_or(0.0, |t| t.as_secs_f64());
                        self.warnings.push(format!(
                            "no data came for {secs} s (--timeout); the input ends there and \
                             every frame received was kept"
                        ));
                    }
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
