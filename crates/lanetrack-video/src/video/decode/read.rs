//! Reading an open input: packets demuxed one at a time, video sent to the decoder (skipping
//! what the caller does not want), frames received and timed, damage recorded, and seeking.

use std::path::Path;

use ffmpeg::ffi;
use ffmpeg_next as ffmpeg;

use super::reader::{
    AudioSide, VideoReader, WantedFrames, AUDIO_LEAD_S, MAX_CONSECUTIVE_READ_ERRORS,
    MAX_DAMAGE_RECORDS,
};
use crate::frame::Yuv420;
use crate::video::decoded::DecodedFrame;
use crate::video::error::VideoError;
use crate::video::info::{DamageKind, FrameTime, InputDamage, VideoInfo};
use crate::video::log;
use crate::video::stream::set_discard;

impl VideoReader {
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
                    self.note_frame(self.frames_out, time.pts_s);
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
    // Over 120 lines: each kind of packet and each way a read ends (its end, a stop, the
    // timeout, an error, each of the last three perhaps a reconnection) is one arm of the loop
    // over the reader's state; what an arm does beyond a line or two is a call.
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
            // A stream's first seconds, held while its view was found, were received: a stop
            // while they were read still processes them.
            if self.watch.stopped() && self.frames_out == 0 && !self.replaying() {
                return self.send_eof();
            }
            let Some((mut packet, read, replayed)) = self.next_packet() else {
                return self.send_eof();
            };
            match read {
                Ok(()) => {
                    self.consecutive_read_errors = 0;
                    let in_tb = self.input.stream(packet.stream()).map(|s| s.time_base());
                    let jump = in_tb
                        .filter(|_| !replayed)
                        .and_then(|tb| self.continuity.fix(&mut packet, tb));
                    self.keep_packet(&packet);
                    if !replayed {
                        let video = packet.stream() == self.stream_index;
                        self.note_read(packet.pts().filter(|_| video).map(|p| p as f64 * tb));
                    }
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
                Err(ffmpeg::Error::Eof) if self.reopen("the stream ended") => {}
                Err(ffmpeg::Error::Eof) => {
                    // The audio that goes with the last frames (and a little after).
                    self.pump_audio(self.video_read_s + AUDIO_LEAD_S, on_audio);
                    return self.send_eof();
                }
                // The watch ended the read (a stop, or no data for too long): the input ends
                // here, and what was read is decoded and kept.
                Err(ffmpeg::Error::Exit) if self.watch.stopped() || self.watch.timed_out() => {
                    let secs = self.watch.timeout().map_or(0.0, |t| t.as_secs_f64());
                    if !self.watch.stopped() && self.reopen(&format!("no data came for {secs} s")) {
                        continue;
                    }
                    if self.watch.timed_out() && !self.watch.stopped() {
                        // A dead feed: the run ends as one cut short, keeping what came.
                        self.note_damage(
                            DamageKind::TimedOut,
                            None,
                            format!("no data came for {secs} s (--timeout): the feed went silent"),
                        );
                    }
                    return self.send_eof();
                }
                Err(e) => {
                    self.consecutive_read_errors += 1;
                    let why = log::take_recent()
                        .map(|d| format!(" ({d})"))
                        .unwrap_or_default();
                    let message = format!("read error: {e}{why}");
                    self.note_damage(DamageKind::ReadError, None, message.clone());
                    if self.consecutive_read_errors >= MAX_CONSECUTIVE_READ_ERRORS
                        && !self.reopen(&message)
                    {
                        return self.send_eof();
                    }
                }
            }
        }
    }

    /// The next packet, whether reading it succeeded, and whether it is a lookahead's kept
    /// packet given again (its timestamps already made continuous) rather than one read from
    /// the input. `None`: a replay has reached the place where the input had ended.
    fn next_packet(&mut self) -> Option<(ffmpeg::Packet, Result<(), ffmpeg::Error>, bool)> {
        if let Some(p) = self.replayed_packet() {
            return Some((p, Ok(()), true));
        }
        if self.replay_ended() {
            return None;
        }
        let mut packet = ffmpeg::Packet::empty();
        self.watch.begin_read();
        let read = packet.read(&mut self.input);
        self.watch.end_read();
        Some((packet, read, false))
    }

    fn send_eof(&mut self) -> Result<(), VideoError> {
        self.note_input_end();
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
