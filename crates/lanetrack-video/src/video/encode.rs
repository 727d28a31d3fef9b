//! Encode [`Yuv420`] frames with libx264 into a container (MP4 first), with the input's audio:
//! copied unchanged where the container carries it, else encoded again as AAC (`audio.rs`).
//!
//! Timing: the encoder's time base is the input stream's own, so every frame keeps its input
//! time exactly (variable frame rate, MKV's milliseconds, MPEG-TS's 90 kHz); the frame rate
//! given to x264 is r_frame_rate (or the average rate when that is not plausible), which is what
//! it writes as the stream's rate. Output times start at the first frame: the video and the
//! audio are shifted by the first frame's time, so an MPEG-TS start time is no blank lead-in.
//! Pts are kept strictly increasing (x264 rejects repeats); the muxer may change the stream time
//! base in `write_header`, so it is read back afterwards. Audio is held until the video has
//! reached its time (`encode/audio_out.rs`) and what starts after the last frame is dropped, so the
//! audio ends with the video however the run ends.

use std::path::{Path, PathBuf};

use ffmpeg::format::Pixel;
use ffmpeg::{codec, encoder, ffi, Dictionary, Rational, Rescale};
use ffmpeg_next as ffmpeg;

use super::audio::{mp4_carries, AacTranscoder};
use super::error::VideoError;
use super::info::VideoInfo;
mod audio_out;
mod held;

use super::tags::{
    carry_chapters, carry_metadata, color_tags, encoder_time_base, set_display_matrix,
    usable_frame_rate,
};
use crate::frame::Yuv420;
use held::{mux_transcoded, HeldAudio};

/// Encoder choices the user can make.
#[derive(Clone, Debug)]
pub struct EncodeSettings {
    /// x264 preset (`ultrafast` … `placebo`).
    pub preset: String,
    /// x264 constant rate factor, 0–51.
    pub crf: f32,
    /// Keep the input's audio streams: copied unchanged, or as AAC when the container cannot
    /// carry them.
    pub copy_audio: bool,
    /// libx264's threads; 0: one per core (its `auto`).
    pub threads: usize,
    /// Write the MP4 fragmented (a fragment a second, each starting at a keyframe), so a file
    /// cut anywhere (a process killed, a power cut) plays up to its last finished fragment.
    pub fragmented: bool,
}

impl Default for EncodeSettings {
    fn default() -> Self {
        EncodeSettings {
            preset: "veryfast".into(),
            crf: 20.0,
            copy_audio: true,
            threads: 0,
            fragmented: false,
        }
    }
}

/// The x264 presets, for validating `--preset` before anything is opened.
pub const X264_PRESETS: [&str; 10] = [
    "ultrafast",
    "superfast",
    "veryfast",
    "faster",
    "fast",
    "medium",
    "slow",
    "slower",
    "veryslow",
    "placebo",
];

struct AudioMap {
    in_index: usize,
    out_index: usize,
    in_tb: Rational,
    out_tb: Rational,
    /// `None`: copied unchanged.
    transcode: Option<Box<AacTranscoder>>,
    /// Decoding or encoding failed: the stream gets no more packets (the video goes on).
    failed: bool,
}

/// An open output file: libx264 video stream plus copied audio streams.
pub struct VideoWriter {
    path: PathBuf,
    octx: ffmpeg::format::context::Output,
    encoder: encoder::Video,
    stream_index: usize,
    in_tb: Rational,
    enc_tb: Rational,
    ost_tb: Rational,
    src_w: usize,
    src_h: usize,
    frame: ffmpeg::frame::Video,
    packet: ffmpeg::Packet,
    last_pts: Option<i64>,
    audio: Vec<AudioMap>,
    /// The first frame's pts (input time base): the output's time zero.
    origin: Option<i64>,
    /// Audio waiting for the video to reach its time (all of it until the first frame fixes
    /// `origin`).
    held: HeldAudio,
    /// The latest frame's time and the step to it from the one before (seconds, input timeline):
    /// audio before the first is written, and the last frame is taken to last one step.
    video_s: f64,
    frame_step_s: f64,
    warnings: Vec<String>,
    frames: u64,
    /// libx264 threads asked for (0: automatic).
    threads: usize,
}

impl VideoWriter {
    /// Whether libx264 encodes on the calling thread (one thread), so writing a frame is all
    /// computation rather than mostly handing it to x264's own threads.
    pub fn encodes_on_caller(&self) -> bool {
        self.threads == 1
    }

    /// Create `path` (its extension picks the container) for frames shaped like `info`, copying
    /// the audio streams of `input` when `settings.copy_audio`. Errors name `shown_as` (the final
    /// target when `path` is a temporary file).
    ///
    /// Odd widths or heights are padded by one replicated column/row: 4:2:0 H.264 needs even sizes.
    ///
    /// # Errors
    /// The container or encoder cannot be set up (unknown extension, libx264 missing, bad preset).
    // Over 120 lines: the container, the encoder's options, the colour tags and each copied
    // audio stream are set up on one output context in the order FFmpeg requires.
    pub fn create(
        path: &Path,
        shown_as: &Path,
        info: &VideoInfo,
        input: Option<&ffmpeg::format::context::Input>,
        settings: &EncodeSettings,
    ) -> Result<Self, VideoError> {
        super::log::init();
        super::log::clear();
        let mut octx = ffmpeg::format::output(&path)
            .map_err(|e| VideoError::ffmpeg(shown_as, "create output container", e))?;
        let path = shown_as;
        let global_header = octx
            .format()
            .flags()
            .contains(ffmpeg::format::Flags::GLOBAL_HEADER);
        let codec = encoder::find_by_name("libx264").ok_or_else(|| VideoError::Unsupported {
            path: path.to_path_buf(),
            reason: "this FFmpeg has no libx264 encoder".into(),
        })?;

        let frame_rate = usable_frame_rate(info);
        let enc_tb = encoder_time_base(info, frame_rate);
        let (enc_w, enc_h) = (
            info.width.next_multiple_of(2),
            info.height.next_multiple_of(2),
        );

        let mut ost = octx
            .add_stream(codec)
            .map_err(|e| VideoError::ffmpeg(path, "add video stream", e))?;
        let stream_index = ost.index();
        let mut enc = codec::context::Context::new_with_codec(codec)
            .encoder()
            .video()
            .map_err(|e| VideoError::ffmpeg(path, "set up video encoder", e))?;
        enc.set_width(enc_w as u32);
        enc.set_height(enc_h as u32);
        enc.set_format(Pixel::YUV420P);
        enc.set_time_base(enc_tb);
        enc.set_frame_rate(Some(frame_rate));
        let (space, range) = color_tags(info);
        enc.set_colorspace(space);
        enc.set_color_range(range);
        // Kept so anamorphic video is not squeezed (x264 writes it into the stream's VUI).
        if let Some(sar) = info.sample_aspect_ratio {
            enc.set_aspect_ratio(sar);
        }
        if global_header {
            enc.set_flags(codec::Flags::GLOBAL_HEADER);
        }
        if settings.fragmented {
            // A keyframe, and so a fragment, every second: what a cut can lose.
            let fps = f64::from(frame_rate).round().max(1.0);
            enc.set_gop(fps as u32);
        }
        let mut opts = Dictionary::new();
        opts.set("preset", &settings.preset);
        opts.set("crf", &format!("{}", settings.crf));
        // The library API defaults libx264 to one thread; the CLI's default is one per core.
        match settings.threads {
            0 => opts.set("threads", "auto"),
            n => opts.set("threads", &n.to_string()),
        }
        let encoder = enc
            .open_with(opts)
            .map_err(|e| VideoError::ffmpeg(path, "open libx264 encoder", e))?;
        // Parameters must come from the opened encoder so the MP4 gets its extradata (SPS/PPS).
        ost.set_parameters(&encoder);
        ost.set_time_base(enc_tb);
        ost.set_avg_frame_rate(frame_rate);
        if let Some(sar) = info.sample_aspect_ratio {
            // SAFETY: a plain field of the stream we just added; the MP4 muxer reads it (with
            // the codec parameters') for the track's display size.
            unsafe { (*ost.as_mut_ptr()).sample_aspect_ratio = sar.into() };
        }
        if let Some(m) = info.display_matrix {
            set_display_matrix(&mut ost, &m);
        }

        let mut audio = Vec::new();
        let mut warnings = Vec::new();
        if let (true, Some(input)) = (settings.copy_audio, input) {
            for &in_index in &info.audio_streams {
                let Some(ist) = input.stream(in_index) else {
                    continue;
                };
                let id = ist.parameters().id();
                // A fragmented MP4 refuses AAC as MPEG-TS carries it (ADTS headers; FFmpeg's
                // automatic aac_adtstoasc does not reach the fragmented muxer): encoded again,
                // it is raw AAC with its configuration in the stream header.
                let copy = carries(&octx, id) && !settings.fragmented;
                let transcode = if copy {
                    None
                } else {
                    match AacTranscoder::new(ist.parameters(), ist.time_base(), global_header) {
                        Ok(t) => Some(Box::new(t)),
                        Err(why) => {
                            warnings.push(format!(
                                "audio stream {in_index} ({}) dropped: {why}",
                                codec_name(id)
                            ));
                            continue;
                        }
                    }
                };
                let mut aost = match &transcode {
                    None => {
                        let mut aost = octx
                            .add_stream(encoder::find(codec::Id::None))
                            .map_err(|e| VideoError::ffmpeg(path, "add audio stream", e))?;
                        aost.set_parameters(ist.parameters());
                        // SAFETY: the stream's codecpar is valid; a zero tag lets the muxer pick
                        // its own (the input container's may be invalid in the output's).
                        unsafe { (*aost.parameters().as_mut_ptr()).codec_tag = 0 };
                        aost
                    }
                    Some(t) => {
                        let mut aost = octx
                            .add_stream(t.encoder().codec())
                            .map_err(|e| VideoError::ffmpeg(path, "add audio stream", e))?;
                        aost.set_parameters(t.encoder());
                        aost
                    }
                };
                if let Some(t) = &transcode {
                    aost.set_time_base(t.time_base());
                    warnings.push(format!(
                        "audio stream {in_index} ({}) encoded as AAC: the output container \
                         cannot carry it as it is",
                        codec_name(id)
                    ));
                }
                audio.push(AudioMap {
                    in_index,
                    out_index: aost.index(),
                    in_tb: ist.time_base(),
                    out_tb: Rational::new(0, 1),
                    transcode,
                    failed: false,
                });
            }
        }

        if let Some(input) = input {
            let mut streams = vec![(info.stream_index, stream_index)];
            streams.extend(audio.iter().map(|a| (a.in_index, a.out_index)));
            carry_metadata(&mut octx, input, &streams);
            // The first frame is the output's time zero; the stream's start is where it is
            // for every file that has chapters (MP4, MOV, MKV start their video at it).
            let start_s = info.start_pts.unwrap_or(0) as f64 * f64::from(info.time_base);
            carry_chapters(&mut octx, input, start_s);
        }
        let mut muxer = Dictionary::new();
        if settings.fragmented {
            // No index at the end to wait for: a moov without samples, then one moof and mdat
            // per keyframe, each offset from its own start (what players and ffprobe read).
            // `delay_moov`: the moov comes with the first fragment, once the encoder's delay is
            // known, so the video still starts at time 0 (an empty moov written up front has no
            // edit list, and put the first frame at 0.08 s: x264's B-frame delay).
            muxer.set(
                "movflags",
                "frag_keyframe+empty_moov+delay_moov+default_base_moof",
            );
            // Each fragment reaches the file when it is cut, not when FFmpeg's 32 kB write
            // buffer next fills: a kill otherwise left the last fragment half there.
            muxer.set("flush_packets", "1");
        }
        octx.write_header_with(muxer)
            .map_err(|e| VideoError::ffmpeg(path, "write output header", e))?;
        // The muxer picks its own time bases in write_header (MP4: e.g. 1/12800).
        let ost_tb = octx
            .stream(stream_index)
            .map(|s| s.time_base())
            .unwrap_or(enc_tb);
        for a in &mut audio {
            a.out_tb = octx
                .stream(a.out_index)
                .map(|s| s.time_base())
                .unwrap_or(a.in_tb);
        }
        let frame = ffmpeg::frame::Video::new(Pixel::YUV420P, enc_w as u32, enc_h as u32);
        Ok(VideoWriter {
            path: path.to_path_buf(),
            octx,
            encoder,
            stream_index,
            in_tb: info.time_base,
            enc_tb,
            ost_tb,
            src_w: info.width,
            src_h: info.height,
            frame,
            packet: ffmpeg::Packet::empty(),
            last_pts: None,
            audio,
            origin: None,
            held: HeldAudio::default(),
            video_s: f64::NEG_INFINITY,
            frame_step_s: 1.0 / f64::from(frame_rate).max(1.0),
            warnings,
            frames: 0,
            threads: settings.threads,
        })
    }

    /// Frames accepted so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Encode one frame shown at `pts` (input stream time base).
    ///
    /// # Errors
    /// The frame does not match the stream's size, or the encoder or muxer fails.
    pub fn write_frame(&mut self, frame: &Yuv420, pts: i64) -> Result<(), VideoError> {
        if frame.width != self.src_w || frame.height != self.src_h {
            return Err(VideoError::Unsupported {
                path: self.path.clone(),
                reason: format!(
                    "frame is {}x{}, stream is {}x{}",
                    frame.width, frame.height, self.src_w, self.src_h
                ),
            });
        }
        // SAFETY: the frame was allocated by us; make_writable copies the buffer if the encoder
        // still holds a reference to it, so we never write into a picture it is reading.
        let r = unsafe { ffi::av_frame_make_writable(self.frame.as_mut_ptr()) };
        if r < 0 {
            return Err(VideoError::ffmpeg(
                &self.path,
                "reuse frame buffer",
                ffmpeg::Error::from(r),
            ));
        }
        fill_plane(&mut self.frame, 0, &frame.y, frame.width, frame.height);
        let (cw, ch) = (frame.chroma_width(), frame.chroma_height());
        fill_plane(&mut self.frame, 1, &frame.u, cw, ch);
        fill_plane(&mut self.frame, 2, &frame.v, cw, ch);

        let origin = *self.origin.get_or_insert(pts);
        let at_s = pts as f64 * f64::from(self.in_tb);
        if at_s > self.video_s && self.video_s.is_finite() {
            self.frame_step_s = at_s - self.video_s;
        }
        self.video_s = self.video_s.max(at_s);
        self.release_audio(self.video_s)?;
        let mut out_pts = (pts - origin).rescale(self.in_tb, self.enc_tb);
        if let Some(last) = self.last_pts {
            if out_pts <= last {
                out_pts = last + 1;
            }
        }
        self.last_pts = Some(out_pts);
        self.frame.set_pts(Some(out_pts));
        self.encoder
            .send_frame(&self.frame)
            .map_err(|e| VideoError::ffmpeg(&self.path, "encode video frame", e))?;
        self.frames += 1;
        self.drain()
    }

    /// What went wrong with the audio that did not stop the run, and audio that was encoded
    /// again or dropped.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Flush the encoder and write the trailer. Without this the file is not playable: that is
    /// why it consumes `self` and is never done in `Drop`.
    ///
    /// # Errors
    /// The encoder or muxer fails while flushing.
    pub fn finish(self) -> Result<u64, VideoError> {
        self.finish_with_warnings().map(|(frames, _)| frames)
    }

    /// [`Self::finish`], also handing back [`Self::warnings`] (the audio encoders' last words
    /// included).
    ///
    /// # Errors
    /// As for [`Self::finish`].
    pub fn finish_with_warnings(mut self) -> Result<(u64, Vec<String>), VideoError> {
        self.encoder
            .send_eof()
            .map_err(|e| VideoError::ffmpeg(&self.path, "flush video encoder", e))?;
        self.drain()?;
        self.end_audio()?;
        let (octx, path) = (&mut self.octx, &self.path);
        for map in &mut self.audio {
            let (out_index, in_tb, out_tb) = (map.out_index, map.in_tb, map.out_tb);
            let (Some(t), false) = (map.transcode.as_mut(), map.failed) else {
                continue;
            };
            let enc_tb = t.time_base();
            let r = mux_transcoded(path, octx, (enc_tb, out_tb, out_index), |out| {
                t.finish(in_tb, out)
            })?;
            if let Err(why) = r {
                let n = map.in_index;
                self.warnings
                    .push(format!("audio stream {n}: {why}; its end may be missing"));
            }
        }
        self.octx
            .write_trailer()
            .map_err(|e| VideoError::ffmpeg(&self.path, "write output trailer", e))?;
        Ok((self.frames, self.warnings))
    }

    fn drain(&mut self) -> Result<(), VideoError> {
        loop {
            match self.encoder.receive_packet(&mut self.packet) {
                Ok(()) => {
                    self.packet.set_stream(self.stream_index);
                    if self.packet.duration() <= 0 {
                        // FFmpeg 5.1 frames carry no duration; one frame interval is right for
                        // CFR and keeps the last frame's length sane for VFR.
                        self.packet.set_duration(1);
                    }
                    self.packet.rescale_ts(self.enc_tb, self.ost_tb);
                    self.packet
                        .write_interleaved(&mut self.octx)
                        .map_err(|e| VideoError::ffmpeg(&self.path, "write video packet", e))?;
                }
                Err(ffmpeg::Error::Other { errno }) if errno == ffi::EAGAIN => return Ok(()),
                Err(ffmpeg::Error::Eof) => return Ok(()),
                Err(e) => return Err(VideoError::ffmpeg(&self.path, "receive encoded packet", e)),
            }
        }
    }
}

/// Whether the output container takes `id` unchanged (MP4: see [`mp4_carries`]; others as
/// FFmpeg's muxer says).
fn carries(octx: &ffmpeg::format::context::Output, id: codec::Id) -> bool {
    let format = octx.format();
    let name = format.name();
    if name
        .split(',')
        .any(|n| matches!(n, "mp4" | "ipod" | "3gp" | "3g2" | "psp"))
    {
        return mp4_carries(id);
    }
    // SAFETY: the output format pointer is valid for the life of `octx`.
    unsafe {
        ffi::avformat_query_codec(
            format.as_ptr(),
            id.into(),
            ffi::FF_COMPLIANCE_NORMAL as std::ffi::c_int,
        ) == 1
    }
}

fn codec_name(id: codec::Id) -> &'static str {
    id.name()
}

/// Copy a tightly packed `w x h` plane into the frame's padded plane, replicating the last
/// column and row when the encoded size is one larger (odd input sizes).
fn fill_plane(frame: &mut ffmpeg::frame::Video, plane: usize, src: &[u8], w: usize, h: usize) {
    let stride = frame.stride(plane);
    let (pw, ph) = (
        frame.plane_width(plane) as usize,
        frame.plane_height(plane) as usize,
    );
    let data = frame.data_mut(plane);
    for row in 0..ph {
        let s = &src[row.min(h - 1) * w..][..w];
        let d = &mut data[row * stride..row * stride + pw];
        d[..w.min(pw)].copy_from_slice(&s[..w.min(pw)]);
        if pw > w {
            d[w..].fill(s[w - 1]);
        }
    }
}
