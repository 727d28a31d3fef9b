//! Opening an input: the file or stream checked, its video stream chosen, its colour, display
//! matrix and size read, and the decoder set up, each error naming the file.

use std::path::Path;

use ffmpeg::codec::threading;
use ffmpeg::{ffi, media};
use ffmpeg_next as ffmpeg;

use super::continuity::Continuity;
use super::reader::{AudioSide, Lookahead, VideoReader};
use crate::video::decoded::DecodedFrame;
use crate::video::error::VideoError;
use crate::video::info::VideoInfo;
use crate::video::log;
use crate::video::pipe::{open_ended, Pipe};
use crate::video::rotate::Rotation;
use crate::video::source::{check_readable_file, ffmpeg_url, input_options, Source};
use crate::video::stream::{
    choose_video_stream, coded_size, color_info, describe_stream, describe_streams, display_matrix,
    is_attached_picture, set_discard,
};
use crate::video::watch::ReadWatch;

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
            Source::Url => crate::video::source::is_stored_url(path),
            Source::Local => {
                !path.to_string_lossy().starts_with("pipe:")
                    && std::fs::metadata(path).map_or(true, |m| m.is_file())
            }
        }
    }

    /// Whether `path` is a live stream URL (udp, rtp, rtsp, rtmp, srt…): one whose sender goes
    /// at its own pace and cannot be made to wait, unlike a pipe's writer (held back while the
    /// pipe is full) or a stored file.
    pub fn is_live_stream(path: &Path) -> bool {
        Source::of(path) == Source::Url && !crate::video::source::is_stored_url(path)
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
        // The wait for a FIFO's writer is part of the opening read: the timeout counts it.
        watch.begin_read();
        let pipe = match source {
            Source::Stdin => Ok(Some(Pipe::stdin())),
            Source::Local if !reopenable => Pipe::fifo(path, &watch),
            Source::Local | Source::Url => Ok(None),
        };
        let input = pipe.and_then(|pipe| {
            let name = pipe
                .as_ref()
                .map_or_else(|| ffmpeg_url(path), Pipe::ffmpeg_name);
            ffmpeg::format::input_with_interrupt_and_dictionary(
                &name,
                watch.callback(),
                input_options(path),
            )
            .map(|input| (input, pipe))
            .map_err(|e| match e {
                // Ended by the watch: FFmpeg says only "Immediate exit requested".
                ffmpeg::Error::Exit if watch.timed_out() || watch.stopped() => {
                    open_ended(path, &watch)
                }
                e => VideoError::ffmpeg(path, "cannot open as video", e),
            })
        });
        watch.end_read();
        let (input, pipe) = input?;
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
            lookahead: Lookahead::default(),
            reconnecting: Default::default(),
            _pipe: pipe,
        })
    }
}
