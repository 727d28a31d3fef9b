//! A stream's first seconds read twice: once to sample them for the automatic view, then again
//! by the run, from the packets kept the first time ([`VideoReader::start_lookahead`]), so the
//! report and the video of an input that can be read only once still start at its first frame.

use ffmpeg_next as ffmpeg;

use super::reader::{AudioSide, Lookahead, VideoReader};

/// What a lookahead kept: how much of the stream was held in memory before its view was known.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Buffered {
    /// Video packets (frames) kept.
    pub frames: usize,
    /// Stream time from the first of them to the last, seconds.
    pub seconds: f64,
    /// Bytes of packets (video and audio) kept.
    pub bytes: usize,
    /// Whether the lookahead stopped because it reached its bound in bytes.
    pub full: bool,
}

impl VideoReader {
    /// Keep every packet read from now on (at most `limit` bytes; [`Self::lookahead_full`] says
    /// when that is reached) until [`Self::replay_lookahead`], which makes the reader decode
    /// them again from the first. For a caller that must look at a stream's first frames
    /// before it processes them and cannot open it again. Returns `false`, and keeps nothing,
    /// when the reader has already given frames or reads its audio through a demuxer of its own
    /// (a file, which can be opened again instead).
    pub fn start_lookahead(&mut self, limit: usize) -> bool {
        if self.frames_out > 0 || matches!(self.audio, AudioSide::Split(_) | AudioSide::Pending) {
            return false;
        }
        self.lookahead = Lookahead {
            recording: true,
            limit,
            ..Lookahead::default()
        };
        true
    }

    /// The lookahead holds as many bytes as it may: read no further before replaying it.
    pub fn lookahead_full(&self) -> bool {
        self.lookahead.recording && self.lookahead.bytes >= self.lookahead.limit
    }

    /// Decode the kept packets again from the first: the next frame given is the stream's first
    /// again, with the same time, and after the kept packets reading goes on from the input
    /// (or ends where it ended). The frame choice of [`Self::decode_only`] and any skipping are
    /// undone. What was found wrong with the packets is found again as they are decoded again,
    /// so only the input's own trouble (read errors, a timeout) is kept from the first pass. `None` when no
    /// lookahead was started.
    pub fn replay_lookahead(&mut self) -> Option<Buffered> {
        let l = &mut self.lookahead;
        if !l.recording {
            return None;
        }
        l.recording = false;
        let buffered = Buffered {
            frames: l.video_packets,
            seconds: l.span_s.map_or(0.0, |(a, b)| b - a),
            bytes: l.bytes,
            full: l.bytes >= l.limit,
        };
        // Frames queued inside the decoder belong to the first pass (and after the end of input
        // it must be flushed before it takes packets again).
        self.decoder.flush();
        self.eof_sent = false;
        self.errors_after_eof = 0;
        self.frames_out = 0;
        self.last_pts = None;
        self.key_after = None;
        self.decode_only(None);
        self.damage.retain(|d| d.kind.of_the_input());
        Some(buffered)
    }

    /// Packets kept by a lookahead are still being given again: the frames decoded now were
    /// received a while ago, held while the stream was sampled.
    pub fn replaying(&self) -> bool {
        !self.lookahead.recording && !self.lookahead.packets.is_empty()
    }

    /// During a replay, the next kept packet.
    pub(super) fn replayed_packet(&mut self) -> Option<ffmpeg::Packet> {
        if self.lookahead.recording {
            return None;
        }
        self.lookahead.packets.pop_front()
    }

    /// The replay has given every kept packet and the input had ended while they were kept.
    pub(super) fn replay_ended(&self) -> bool {
        !self.lookahead.recording && self.lookahead.input_ended
    }

    /// While a lookahead records: keep `packet` (already given continuous timestamps, so the
    /// replay needs no second correction).
    pub(super) fn keep_packet(&mut self, packet: &ffmpeg::Packet) {
        let l = &mut self.lookahead;
        if !l.recording {
            return;
        }
        l.bytes += packet.size();
        if packet.stream() == self.stream_index {
            l.video_packets += 1;
            if let Some(t) = packet.pts() {
                let t = t as f64 * f64::from(self.info.time_base);
                let (a, b) = l.span_s.unwrap_or((t, t));
                l.span_s = Some((a.min(t), b.max(t)));
            }
        }
        l.packets.push_back(packet.clone());
    }

    /// The input ended; while a lookahead records, the replay is to end there too.
    pub(super) fn note_input_end(&mut self) {
        if self.lookahead.recording {
            self.lookahead.input_ended = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use crate::video::{DecodedFrame, FrameTime, VideoReader};

    fn sample() -> VideoReader {
        let clip = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/sample.mp4");
        let mut r = VideoReader::open_with_threads(&clip, 2).unwrap();
        // A file's audio comes from a demuxer of its own; without it the reader is read once,
        // as a stream's is.
        r.without_audio();
        r
    }

    /// Each frame's time and a checksum of its luma, up to `limit` frames.
    fn frames(r: &mut VideoReader, limit: usize) -> Vec<(FrameTime, u64)> {
        let mut f = DecodedFrame::new();
        let mut out = Vec::new();
        while out.len() < limit {
            let Some(t) = r.next_decoded(&mut f, &mut |_| {}).unwrap() else {
                break;
            };
            let p = f.planes().unwrap();
            let (y, stride) = p.y();
            let sum = (0..p.height())
                .flat_map(|row| &y[row * stride..row * stride + p.width()])
                .fold(0u64, |h, &b| h.wrapping_mul(31).wrapping_add(u64::from(b)));
            out.push((t, sum));
        }
        out
    }

    #[test]
    fn the_frames_read_ahead_are_given_again_from_the_first_then_the_rest() {
        let all = frames(&mut sample(), usize::MAX);
        assert_eq!(all.len(), 125);
        let mut r = sample();
        assert!(r.start_lookahead(64 << 20));
        // Read as the sampler reads: only some frames decoded.
        r.decode_only(Some(Box::new(|_| false)));
        let ahead = frames(&mut r, 40);
        assert_eq!(ahead.len(), 40);
        let kept = r.replay_lookahead().unwrap();
        assert!(
            kept.frames >= 40 && kept.bytes > 0 && !kept.full,
            "{kept:?}"
        );
        assert!(kept.seconds > 1.0, "{kept:?}");
        assert_eq!(frames(&mut r, usize::MAX), all);
        assert!(r.damage().is_empty(), "{:?}", r.damage());
    }

    #[test]
    fn an_input_that_ends_while_read_ahead_ends_again_after_the_replay() {
        let all = frames(&mut sample(), usize::MAX);
        let mut r = sample();
        assert!(r.start_lookahead(64 << 20));
        assert_eq!(frames(&mut r, usize::MAX).len(), 125);
        let kept = r.replay_lookahead().unwrap();
        assert_eq!(kept.frames, 125);
        assert_eq!(frames(&mut r, usize::MAX), all);
    }

    #[test]
    fn the_bound_is_said_and_a_reader_that_gave_frames_keeps_none() {
        let mut r = sample();
        assert!(r.start_lookahead(1));
        assert!(!r.lookahead_full());
        frames(&mut r, 1);
        assert!(r.lookahead_full());
        assert!(r.replay_lookahead().unwrap().full);
        frames(&mut r, 1);
        // Its first frames were given: they cannot be kept any more.
        assert!(!r.start_lookahead(64 << 20));
        assert!(r.replay_lookahead().is_none());
        // And a file's own audio reader (read by a demuxer of its own) rules one out.
        let clip = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/sample.mp4");
        let mut with_audio = VideoReader::open_with_threads(&clip, 1).unwrap();
        assert!(!with_audio.start_lookahead(64 << 20));
    }
}
