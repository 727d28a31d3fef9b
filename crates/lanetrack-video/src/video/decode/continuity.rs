//! Timestamps made continuous where the input's jump: MPEG-TS segments joined with `cat` (each
//! starting again from its own zero), a camera whose clock was reset. Left as they were, the
//! video's frames were squeezed onto one frame step each and the copied audio went backwards,
//! which the MP4 muxer refuses ("non monotonically increasing dts"): the whole run failed.
//!
//! Each stream is followed on its own, as ffmpeg follows each input stream: a packet more than
//! [`BACK_S`] before the stream's last one, or more than [`AHEAD_S`] after it, starts a new
//! stretch, which is shifted to go on one packet after the last. All streams jump together at a
//! join, so each finds its own shift for the same cut, and they stay in sync within a packet.

use ffmpeg::Rational;
use ffmpeg_next as ffmpeg;

/// A step back this far is a new stretch, not reordering (ffmpeg's own test: 0.1 s).
const BACK_S: f64 = 0.1;
/// A step forward this far is a new stretch, not a gap in the recording (ffmpeg's
/// `-dts_delta_threshold` default: 10 s).
const AHEAD_S: f64 = 10.0;

#[derive(Clone, Copy, Debug)]
struct Clock {
    stream: usize,
    /// Added to every timestamp of the stream (its time base).
    shift: i64,
    /// The last packet's (shifted) decoding time, and its duration.
    last: i64,
    duration: i64,
}

/// Where a stream's timestamps jumped, for the warning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Jump {
    /// Output time (seconds) where the new stretch starts.
    pub at_s: f64,
    /// How far the input's timestamps jumped (seconds; negative: back).
    pub by_s: f64,
}

#[derive(Debug, Default)]
pub(super) struct Continuity {
    clocks: Vec<Clock>,
}

impl Continuity {
    /// Forget every stream's past (after a seek, whose jump is wanted).
    pub(super) fn reset(&mut self) {
        self.clocks.clear();
    }

    /// Shift `packet` (of a stream with time base `tb`) onto its stream's continuous timeline;
    /// `Some` where a new stretch starts.
    pub(super) fn fix(&mut self, packet: &mut ffmpeg::Packet, tb: Rational) -> Option<Jump> {
        let t = packet.dts().or(packet.pts())?;
        let secs = |v: i64| v as f64 * f64::from(tb);
        let stream = packet.stream();
        let k = match self.clocks.iter().position(|c| c.stream == stream) {
            Some(k) => k,
            None => {
                self.clocks.push(Clock {
                    stream,
                    shift: 0,
                    last: t,
                    duration: packet.duration().max(0),
                });
                return None;
            }
        };
        let c = &mut self.clocks[k];
        let mut jump = None;
        let step = secs(t + c.shift - c.last);
        if !(-BACK_S..=AHEAD_S).contains(&step) {
            let shift = c.last + c.duration.max(1) - t;
            jump = Some(Jump {
                at_s: secs(t + shift),
                by_s: secs(c.shift - shift),
            });
            c.shift = shift;
        }
        if c.shift != 0 {
            packet.set_pts(packet.pts().map(|p| p + c.shift));
            packet.set_dts(packet.dts().map(|d| d + c.shift));
        }
        c.last = c.last.max(t + c.shift);
        c.duration = packet.duration().max(0);
        jump
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn packet(stream: usize, t: i64, duration: i64) -> ffmpeg::Packet {
        let mut p = ffmpeg::Packet::empty();
        p.set_stream(stream);
        p.set_pts(Some(t));
        p.set_dts(Some(t));
        p.set_duration(duration);
        p
    }

    #[test]
    fn a_restart_from_zero_goes_on_after_the_last_packet_and_a_seek_forgets() {
        let tb = Rational::new(1, 1000);
        let mut c = Continuity::default();
        for t in [0, 40, 80, 120, 160, 200] {
            assert_eq!(c.fix(&mut packet(0, t, 40), tb), None);
        }
        // Reordering within 0.1 s is not a jump.
        assert_eq!(c.fix(&mut packet(0, 120, 40), tb), None);
        // A restart from zero, 0.2 s back, is.
        let mut p = packet(0, 0, 40);
        let j = c.fix(&mut p, tb).expect("a jump");
        assert_eq!(p.dts(), Some(240));
        assert!(
            (j.at_s - 0.24).abs() < 1e-9 && (j.by_s + 0.24).abs() < 1e-9,
            "{j:?}"
        );
        let mut p = packet(0, 40, 40);
        assert_eq!(c.fix(&mut p, tb), None);
        assert_eq!(p.pts(), Some(280));
        // Another stream finds its own shift.
        assert_eq!(c.fix(&mut packet(1, 500, 20), tb), None);
        // A jump 20 s ahead is a new stretch too.
        let mut p = packet(1, 20_500, 20);
        assert!(c.fix(&mut p, tb).is_some());
        assert_eq!(p.dts(), Some(520));
        c.reset();
        let mut p = packet(0, 5_000, 40);
        assert_eq!(c.fix(&mut p, tb), None);
        assert_eq!(p.dts(), Some(5_000));
    }
}
