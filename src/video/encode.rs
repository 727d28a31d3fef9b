//! Encode [`Yuv420`] frames with libx264 into a container (MP4 first), copying audio unchanged.
//!
//! Timing rules measured on this machine (see `docs/ARCHITECTURE.md`): the encoder's time base is
//! 1/r_frame_rate (the stream's 1/15360 makes x264 write a bogus frame rate into the SPS, and
//! 1/avg_frame_rate distorts VFR timing); pts are rescaled from the input and kept strictly
//! increasing (x264 rejects repeats); the muxer may change the stream time base in
//! `write_header`, so it is read back afterwards.

use std::path::{Path, PathBuf};

use ffmpeg::format::Pixel;
use ffmpeg::{codec, encoder, ffi, Dictionary, Rational, Rescale};
use ffmpeg_next as ffmpeg;

use super::{VideoError, VideoInfo};
use crate::frame::Yuv420;

/// Encoder choices the user can make.
#[derive(Clone, Debug)]
pub struct EncodeSettings {
    /// x264 preset (`ultrafast` … `placebo`).
    pub preset: String,
    /// x264 constant rate factor, 0–51.
    pub crf: f32,
    /// Copy the input's audio streams unchanged.
    pub copy_audio: bool,
    /// libx264's threads; 0: one per core (its `auto`).
    pub threads: usize,
}

impl Default for EncodeSettings {
    fn default() -> Self {
        EncodeSettings {
            preset: "veryfast".into(),
            crf: 20.0,
            copy_audio: true,
            threads: 0,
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
        let enc_tb = frame_rate.invert();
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
        if global_header {
            enc.set_flags(codec::Flags::GLOBAL_HEADER);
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
        if let Some(m) = info.display_matrix {
            set_display_matrix(&mut ost, &m);
        }

        let mut audio = Vec::new();
        if let (true, Some(input)) = (settings.copy_audio, input) {
            for &in_index in &info.audio_streams {
                let Some(ist) = input.stream(in_index) else {
                    continue;
                };
                let mut aost = octx
                    .add_stream(encoder::find(codec::Id::None))
                    .map_err(|e| VideoError::ffmpeg(path, "add audio stream", e))?;
                aost.set_parameters(ist.parameters());
                // SAFETY: the stream's codecpar is valid; a zero tag lets the muxer pick its own
                // (the input container's tag may be invalid in the output container).
                unsafe { (*aost.parameters().as_mut_ptr()).codec_tag = 0 };
                audio.push(AudioMap {
                    in_index,
                    out_index: aost.index(),
                    in_tb: ist.time_base(),
                    out_tb: Rational::new(0, 1),
                });
            }
        }

        octx.write_header()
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

        let mut out_pts = pts.rescale(self.in_tb, self.enc_tb);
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

    /// Mux one audio packet of the input unchanged (ignored if its stream is not copied).
    ///
    /// # Errors
    /// The muxer fails to write.
    pub fn write_audio(&mut self, mut packet: ffmpeg::Packet) -> Result<(), VideoError> {
        let Some(map) = self.audio.iter().find(|a| a.in_index == packet.stream()) else {
            return Ok(());
        };
        packet.rescale_ts(map.in_tb, map.out_tb);
        packet.set_stream(map.out_index);
        packet.set_position(-1);
        packet
            .write_interleaved(&mut self.octx)
            .map_err(|e| VideoError::ffmpeg(&self.path, "write audio packet", e))
    }

    /// Flush the encoder and write the trailer. Without this the file is not playable: that is
    /// why it consumes `self` and is never done in `Drop`.
    ///
    /// # Errors
    /// The encoder or muxer fails while flushing.
    pub fn finish(mut self) -> Result<u64, VideoError> {
        self.encoder
            .send_eof()
            .map_err(|e| VideoError::ffmpeg(&self.path, "flush video encoder", e))?;
        self.drain()?;
        self.octx
            .write_trailer()
            .map_err(|e| VideoError::ffmpeg(&self.path, "write output trailer", e))?;
        Ok(self.frames)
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

/// r_frame_rate when it is sane, else the average rate, else 25 fps.
fn usable_frame_rate(info: &VideoInfo) -> Rational {
    let sane = |r: Rational| {
        r.numerator() > 0 && r.denominator() > 0 && (0.1..=1000.0).contains(&f64::from(r))
    };
    if sane(info.frame_rate) {
        info.frame_rate.reduce()
    } else if sane(info.avg_frame_rate) {
        info.avg_frame_rate.reduce()
    } else {
        Rational::new(25, 1)
    }
}

fn color_tags(info: &VideoInfo) -> (ffmpeg::color::Space, ffmpeg::color::Range) {
    use crate::color::Matrix;
    use ffmpeg::color::{Range, Space};
    let space = match info.color.matrix {
        Matrix::Bt601 => Space::BT470BG,
        Matrix::Bt709 => Space::BT709,
        Matrix::Bt2020 => Space::BT2020NCL,
    };
    let range = if info.color.full_range {
        Range::JPEG
    } else {
        Range::MPEG
    };
    (space, range)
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

fn set_display_matrix(ost: &mut ffmpeg::format::stream::StreamMut, m: &[i32; 9]) {
    // SAFETY: av_stream_new_side_data returns a buffer of the requested size owned by the stream
    // (or null on allocation failure, in which case rotation is simply not kept).
    unsafe {
        let p = ffi::av_stream_new_side_data(
            ost.as_mut_ptr(),
            ffi::AVPacketSideDataType::AV_PKT_DATA_DISPLAYMATRIX,
            36,
        );
        if !p.is_null() {
            let bytes: Vec<u8> = m.iter().flat_map(|v| v.to_ne_bytes()).collect();
            std::ptr::copy_nonoverlapping(bytes.as_ptr(), p, 36);
        }
    }
}
