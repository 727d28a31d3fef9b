//! Audio that the output container cannot carry as it is (dashcam MOV and AVI files hold PCM or
//! ADPCM, some FLAC) is decoded and encoded again as AAC with FFmpeg's own encoder, so the
//! annotated video keeps its sound.
//!
//! FFmpeg's AAC encoder takes planar float samples in frames of exactly `frame_size` samples
//! (the last one may be shorter); decoders hand out frames of any length in their own sample
//! format. [`AacTranscoder`] converts each decoded frame to planar `f32` ([`planar_f32_from`]),
//! queues the samples and cuts encoder frames from the queue. The sample rate and channel count
//! are kept (AAC takes every rate dashcams use), so no resampling is needed.
//!
//! Timing: every decoded frame is placed at its own timestamp ([`place`]), not after the samples
//! queued before it. A hole in the input (a recorder that paused its audio, a lost stretch) is
//! filled with silence, so the sounds after it keep their times; samples that overlap what is
//! queued are dropped. Timestamp jitter below [`JITTER_S`] is ignored, so packets rounded to the
//! millisecond (MKV) are not cut apart by slivers of silence.

use ffmpeg::format::{sample::Type, Sample};
use ffmpeg::{codec, decoder, encoder, ffi, ChannelLayout, Rational, Rescale};
use ffmpeg_next as ffmpeg;

/// Whether `id` goes into an MP4 unchanged: what FFmpeg's MP4 muxer accepts without
/// `-strict experimental` and players read (PCM has no MP4 tag at all, FLAC is experimental).
pub(crate) fn mp4_carries(id: codec::Id) -> bool {
    use codec::Id;
    matches!(
        id,
        Id::AAC | Id::MP3 | Id::MP2 | Id::AC3 | Id::EAC3 | Id::ALAC | Id::OPUS
    )
}

/// Timestamp differences up to this (seconds) are jitter, not holes or overlaps: MKV rounds to
/// 1 ms, and a correction this small is inaudible (lip sync is noticed from about 40 ms).
const JITTER_S: f64 = 0.010;

/// Holes up to this long (seconds) are filled with silence; a longer jump (a clock reset the
/// continuity check let through) moves the timeline instead, so a bad timestamp cannot make the
/// queue allocate hours of zeros. Ten seconds of silence is 1.9 MB per channel at 48 kHz.
const MAX_SILENCE_S: f64 = 10.0;

/// Where a decoded frame's samples go on the output timeline (in samples).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Placement {
    /// Leading samples of the frame to drop: they fall before the output's start or on samples
    /// already queued.
    pub skip: usize,
    /// Silent samples to queue before the frame: a hole in the input.
    pub silence: usize,
    /// The frame starts a new stretch of timeline here (the first frame, or a jump too long to
    /// fill); what is queued is encoded first.
    pub restart_at: Option<i64>,
}

/// Place a frame whose first sample is at `at` (`None`: no timestamp, it follows on) after the
/// queue ending at `end` (`None`: nothing placed yet), all in samples of the output timeline,
/// which starts at 0. Differences within `jitter` are ignored; holes longer than `max_silence`
/// restart the timeline instead of being filled.
pub(crate) fn place(end: Option<i64>, at: Option<i64>, jitter: i64, max_silence: i64) -> Placement {
    let follow = Placement {
        skip: 0,
        silence: 0,
        restart_at: None,
    };
    let Some(end) = end else {
        let at = at.unwrap_or(0);
        return Placement {
            skip: usize::try_from(-at).unwrap_or(0),
            restart_at: Some(at.max(0)),
            ..follow
        };
    };
    let Some(at) = at else {
        return follow;
    };
    let gap = at - end;
    if gap.abs() <= jitter {
        follow
    } else if gap < 0 {
        Placement {
            skip: usize::try_from(-gap).unwrap_or(0),
            ..follow
        }
    } else if gap <= max_silence {
        Placement {
            silence: usize::try_from(gap).unwrap_or(0),
            ..follow
        }
    } else {
        Placement {
            restart_at: Some(at),
            ..follow
        }
    }
}

/// Decoder → sample queue → FFmpeg's AAC encoder for one audio stream.
pub(crate) struct AacTranscoder {
    decoder: decoder::Audio,
    encoder: encoder::Audio,
    /// Samples waiting for a full encoder frame, one queue per channel.
    queue: Vec<Vec<f32>>,
    /// Timestamp (in 1/rate) of the first queued sample, once known.
    next_pts: Option<i64>,
    /// Samples past this (in 1/rate) are dropped: the end of the video ([`Self::end_at`]).
    end: Option<i64>,
    frame_size: usize,
    channels: usize,
    layout: ChannelLayout,
    rate: i32,
    decoded: ffmpeg::frame::Audio,
    packet: ffmpeg::Packet,
}

impl AacTranscoder {
    /// A transcoder for the input stream with `params` (time base `in_tb`).
    ///
    /// # Errors
    /// No decoder for the codec, or an AAC encoder that will not take its rate or channels: the
    /// reason, for a warning (the stream is then dropped, the video goes on).
    pub(crate) fn new(
        params: codec::Parameters,
        in_tb: Rational,
        global_header: bool,
    ) -> Result<Self, String> {
        let ctx = codec::context::Context::from_parameters(params)
            .map_err(|e| format!("read audio stream parameters: {e}"))?;
        let mut decoder = ctx
            .decoder()
            .audio()
            .map_err(|e| format!("open audio decoder: {e}"))?;
        decoder.set_packet_time_base(in_tb);
        let channels = usize::from(decoder.channels());
        let rate = decoder.rate() as i32;
        if channels == 0 || rate <= 0 {
            return Err(format!("audio has {channels} channels at {rate} Hz"));
        }
        let layout = match decoder.channel_layout() {
            l if l.channels() as usize == channels => l,
            _ => ChannelLayout::default(channels as i32),
        };
        let codec = encoder::find_by_name("aac").ok_or("this FFmpeg has no AAC encoder")?;
        let mut enc = codec::context::Context::new_with_codec(codec)
            .encoder()
            .audio()
            .map_err(|e| format!("set up AAC encoder: {e}"))?;
        enc.set_rate(rate);
        enc.set_channel_layout(layout);
        enc.set_channels(channels as i32);
        enc.set_format(Sample::F32(Type::Planar));
        // 64 kb/s per channel is transparent enough for road noise and speech, at most 320.
        enc.set_bit_rate((64_000 * channels).min(320_000));
        enc.set_time_base(Rational::new(1, rate));
        if global_header {
            enc.set_flags(codec::Flags::GLOBAL_HEADER);
        }
        let encoder = enc
            .open_as(codec)
            .map_err(|e| format!("open AAC encoder ({channels} channels at {rate} Hz): {e}"))?;
        let frame_size = (encoder.frame_size() as usize).max(1);
        Ok(AacTranscoder {
            decoder,
            encoder,
            queue: vec![Vec::new(); channels],
            next_pts: None,
            end: None,
            frame_size,
            channels,
            layout,
            rate,
            decoded: ffmpeg::frame::Audio::empty(),
            packet: ffmpeg::Packet::empty(),
        })
    }

    /// The opened encoder, for the output stream's parameters.
    pub(crate) fn encoder(&self) -> &encoder::Audio {
        &self.encoder
    }

    /// The encoder's time base (one tick per sample).
    pub(crate) fn time_base(&self) -> Rational {
        Rational::new(1, self.rate)
    }

    /// Drop every sample from `seconds` on the output timeline (the end of the video) onwards,
    /// including those of packets pushed later.
    pub(crate) fn end_at(&mut self, seconds: f64) {
        let end = (seconds * f64::from(self.rate)).round() as i64;
        self.end = Some(end);
        let keep = usize::try_from(end - self.next_pts.unwrap_or(0)).unwrap_or(0);
        for q in &mut self.queue {
            q.truncate(keep);
        }
    }

    /// Decode `packet` (timestamps already shifted to the output's start, in the input stream's
    /// time base `in_tb`) and encode what is ready; encoded packets go to `out`.
    ///
    /// # Errors
    /// Decoding or encoding failed: the reason, for a warning.
    pub(crate) fn push(
        &mut self,
        packet: &ffmpeg::Packet,
        in_tb: Rational,
        out: &mut dyn FnMut(&mut ffmpeg::Packet) -> Result<(), String>,
    ) -> Result<(), String> {
        match self.decoder.send_packet(packet) {
            Ok(()) => {}
            // One damaged packet costs its samples, not the stream.
            Err(ffmpeg::Error::InvalidData) => return Ok(()),
            Err(e) => return Err(format!("decode audio: {e}")),
        }
        self.receive_decoded(in_tb, out)?;
        self.encode_ready(false, out)
    }

    /// Drain the decoder and the encoder (the last frame may be short).
    ///
    /// # Errors
    /// As for [`Self::push`].
    pub(crate) fn finish(
        &mut self,
        in_tb: Rational,
        out: &mut dyn FnMut(&mut ffmpeg::Packet) -> Result<(), String>,
    ) -> Result<(), String> {
        if self.decoder.send_eof().is_ok() {
            self.receive_decoded(in_tb, out)?;
        }
        self.encode_ready(true, out)?;
        self.encoder
            .send_eof()
            .map_err(|e| format!("flush AAC encoder: {e}"))?;
        self.receive_encoded(out)
    }

    fn receive_decoded(
        &mut self,
        in_tb: Rational,
        out: &mut dyn FnMut(&mut ffmpeg::Packet) -> Result<(), String>,
    ) -> Result<(), String> {
        loop {
            match self.decoder.receive_frame(&mut self.decoded) {
                Ok(()) => {}
                Err(ffmpeg::Error::Other { errno }) if errno == ffi::EAGAIN => return Ok(()),
                Err(ffmpeg::Error::Eof) => return Ok(()),
                // A frame the decoder could not finish: its samples are lost, the rest goes on.
                Err(ffmpeg::Error::InvalidData) => continue,
                Err(e) => return Err(format!("decode audio: {e}")),
            }
            let f = &self.decoded;
            if usize::from(f.channels()) != self.channels || f.rate() as i32 != self.rate {
                return Err(format!(
                    "audio changed from {} channels at {} Hz to {} at {} mid-stream",
                    self.channels,
                    self.rate,
                    f.channels(),
                    f.rate()
                ));
            }
            let at = f
                .timestamp()
                .map(|pts| pts.rescale(in_tb, self.time_base()));
            let end = self.next_pts.map(|p| p + self.queue[0].len() as i64);
            let rate = f64::from(self.rate);
            let p = place(
                end,
                at,
                (JITTER_S * rate) as i64,
                (MAX_SILENCE_S * rate) as i64,
            );
            if let Some(start) = p.restart_at {
                self.restart(start, out)?;
            }
            for q in &mut self.queue {
                q.resize(q.len() + p.silence, 0.0);
            }
            let f = &self.decoded;
            let planes: Vec<&[u8]> = (0..f.planes()).map(|i| f.data(i)).collect();
            let before = self.queue[0].len();
            planar_f32_from(f.format(), &planes, f.samples(), &mut self.queue)
                .map_err(|fmt| format!("audio sample format {fmt} cannot be converted for AAC"))?;
            let n = p.skip.min(self.queue[0].len() - before);
            let keep = self.end.map_or(usize::MAX, |e| {
                usize::try_from(e - self.next_pts.unwrap_or(0)).unwrap_or(0)
            });
            for q in &mut self.queue {
                q.drain(before..before + n);
                q.truncate(keep);
            }
        }
    }

    /// Start the timeline again at `start` (in 1/rate): the queued samples are padded with
    /// silence to whole encoder frames and encoded first, since only the stream's last frame may
    /// be short.
    fn restart(
        &mut self,
        start: i64,
        out: &mut dyn FnMut(&mut ffmpeg::Packet) -> Result<(), String>,
    ) -> Result<(), String> {
        let queued = self.queue[0].len();
        if queued > 0 {
            let padded = queued.div_ceil(self.frame_size) * self.frame_size;
            for q in &mut self.queue {
                q.resize(padded, 0.0);
            }
            self.encode_ready(false, out)?;
        }
        self.next_pts = Some(start);
        Ok(())
    }

    /// Encode every full frame in the queue (and the rest when `last`).
    fn encode_ready(
        &mut self,
        last: bool,
        out: &mut dyn FnMut(&mut ffmpeg::Packet) -> Result<(), String>,
    ) -> Result<(), String> {
        while self.queue[0].len() >= self.frame_size || (last && !self.queue[0].is_empty()) {
            let n = self.queue[0].len().min(self.frame_size);
            let mut frame = ffmpeg::frame::Audio::empty();
            frame.set_channels(self.channels as u16);
            // SAFETY: `alloc` sets the format, length and layout and asks FFmpeg for buffers;
            // whether it got them is checked next.
            unsafe { frame.alloc(Sample::F32(Type::Planar), n, self.layout) };
            if frame.planes() != self.channels {
                return Err("cannot allocate an audio frame".into());
            }
            frame.set_rate(self.rate as u32);
            for (c, q) in self.queue.iter_mut().enumerate() {
                frame.plane_mut::<f32>(c)[..n].copy_from_slice(&q[..n]);
                q.drain(..n);
            }
            let pts = self.next_pts.unwrap_or(0);
            frame.set_pts(Some(pts));
            self.next_pts = Some(pts + n as i64);
            self.encoder
                .send_frame(&frame)
                .map_err(|e| format!("encode AAC: {e}"))?;
            self.receive_encoded(out)?;
        }
        Ok(())
    }

    fn receive_encoded(
        &mut self,
        out: &mut dyn FnMut(&mut ffmpeg::Packet) -> Result<(), String>,
    ) -> Result<(), String> {
        loop {
            match self.encoder.receive_packet(&mut self.packet) {
                Ok(()) => out(&mut self.packet)?,
                Err(ffmpeg::Error::Other { errno }) if errno == ffi::EAGAIN => return Ok(()),
                Err(ffmpeg::Error::Eof) => return Ok(()),
                Err(e) => return Err(format!("encode AAC: {e}")),
            }
        }
    }
}

/// Append `samples` samples of every channel, stored as `format` in `planes` (one plane per
/// channel when planar, one interleaved plane when packed), to `dst` (one queue per channel)
/// as `f32` in [-1, 1].
///
/// # Errors
/// A format with no conversion here (64-bit integers, `None`), or planes too short for
/// `samples`: the format's name.
pub(crate) fn planar_f32_from(
    format: Sample,
    planes: &[&[u8]],
    samples: usize,
    dst: &mut [Vec<f32>],
) -> Result<(), &'static str> {
    let channels = dst.len();
    let (width, convert): (usize, fn(&[u8]) -> f32) = match format {
        Sample::U8(_) => (1, |b| (f32::from(b[0]) - 128.0) / 128.0),
        Sample::I16(_) => (2, |b| f32::from(i16::from_ne_bytes([b[0], b[1]])) / 32768.0),
        Sample::I32(_) => (4, |b| {
            (i32::from_ne_bytes([b[0], b[1], b[2], b[3]]) as f64 / 2_147_483_648.0) as f32
        }),
        Sample::F32(_) => (4, |b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]])),
        Sample::F64(_) => (8, |b| {
            f64::from_ne_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32
        }),
        Sample::I64(_) | Sample::None => return Err(format.name()),
    };
    let planar = matches!(
        format,
        Sample::U8(Type::Planar)
            | Sample::I16(Type::Planar)
            | Sample::I32(Type::Planar)
            | Sample::F32(Type::Planar)
            | Sample::F64(Type::Planar)
    );
    if planar {
        if planes.len() < channels || planes.iter().any(|p| p.len() < samples * width) {
            return Err(format.name());
        }
        for (q, plane) in dst.iter_mut().zip(planes) {
            q.extend(plane[..samples * width].chunks_exact(width).map(convert));
        }
    } else {
        let frame = width * channels;
        let Some(plane) = planes.first().filter(|p| p.len() >= samples * frame) else {
            return Err(format.name());
        };
        for s in plane[..samples * frame].chunks_exact(frame) {
            for (q, b) in dst.iter_mut().zip(s.chunks_exact(width)) {
                q.push(convert(b));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_i16_is_split_into_channels_and_scaled() {
        let samples: [i16; 6] = [0, -32768, 16384, 32767, -16384, 1];
        let bytes: Vec<u8> = samples.iter().flat_map(|s| s.to_ne_bytes()).collect();
        let mut dst = vec![Vec::new(), Vec::new()];
        planar_f32_from(Sample::I16(Type::Packed), &[&bytes], 3, &mut dst).unwrap();
        assert_eq!(dst[0], vec![0.0, 0.5, -0.5]);
        assert_eq!(dst[1], vec![-1.0, 32767.0 / 32768.0, 1.0 / 32768.0]);
    }

    #[test]
    fn planar_formats_keep_their_planes() {
        let left: Vec<u8> = [0.25f32, -0.75]
            .iter()
            .flat_map(|s| s.to_ne_bytes())
            .collect();
        let right: Vec<u8> = [1.0f32, 0.0].iter().flat_map(|s| s.to_ne_bytes()).collect();
        let mut dst = vec![vec![9.0], Vec::new()];
        planar_f32_from(Sample::F32(Type::Planar), &[&left, &right], 2, &mut dst).unwrap();
        assert_eq!(
            dst[0],
            vec![9.0, 0.25, -0.75],
            "appended after what was queued"
        );
        assert_eq!(dst[1], vec![1.0, 0.0]);
        let u8s = [0u8, 128, 255];
        let mut mono = vec![Vec::new()];
        planar_f32_from(Sample::U8(Type::Planar), &[&u8s], 3, &mut mono).unwrap();
        assert_eq!(mono[0], vec![-1.0, 0.0, 127.0 / 128.0]);
    }

    #[test]
    fn short_planes_and_unknown_formats_are_errors() {
        let mut dst = vec![Vec::new(), Vec::new()];
        let four = [0u8; 4];
        assert!(planar_f32_from(Sample::I16(Type::Packed), &[&four], 2, &mut dst).is_err());
        assert!(planar_f32_from(Sample::I64(Type::Packed), &[&four], 0, &mut dst).is_err());
        assert!(dst.iter().all(Vec::is_empty));
    }

    #[test]
    fn frames_are_placed_by_their_timestamps() {
        let at = |skip, silence, restart_at| Placement {
            skip,
            silence,
            restart_at,
        };
        // The first frame starts the timeline; samples before the output's start are dropped.
        assert_eq!(place(None, Some(480), 10, 1000), at(0, 0, Some(480)));
        assert_eq!(place(None, Some(-64), 10, 1000), at(64, 0, Some(0)));
        assert_eq!(place(None, None, 10, 1000), at(0, 0, Some(0)));
        // Jitter within the tolerance, and frames without a timestamp, follow on.
        assert_eq!(place(Some(4800), Some(4810), 10, 1000), at(0, 0, None));
        assert_eq!(place(Some(4800), Some(4790), 10, 1000), at(0, 0, None));
        assert_eq!(place(Some(4800), None, 10, 1000), at(0, 0, None));
        // A hole is filled with silence, an overlap dropped, a jump too long restarts.
        assert_eq!(place(Some(4800), Some(5600), 10, 1000), at(0, 800, None));
        assert_eq!(place(Some(4800), Some(4700), 10, 1000), at(100, 0, None));
        assert_eq!(
            place(Some(4800), Some(9000), 10, 1000),
            at(0, 0, Some(9000))
        );
    }

    #[test]
    fn mp4_carries_compressed_audio_but_not_pcm_or_flac() {
        assert!(mp4_carries(codec::Id::AAC));
        assert!(!mp4_carries(codec::Id::PCM_S16LE));
        assert!(!mp4_carries(codec::Id::ADPCM_IMA_WAV));
        assert!(!mp4_carries(codec::Id::FLAC));
    }
}
