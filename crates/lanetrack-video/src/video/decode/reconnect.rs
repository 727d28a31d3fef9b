//! `--reconnect`: a live stream whose connection dropped (its end came, a read failed, or no
//! data came for the timeout) is opened again and read on, its timestamps carried on from where
//! they were (`continuity`), and the gap recorded ([`Reconnect`]).

use std::time::{Duration, Instant};

use ffmpeg_next as ffmpeg;

use super::reader::{AudioSide, VideoReader};
use crate::report::Reconnect;
use crate::video::source::{ffmpeg_url, input_options};
use crate::video::stream::set_discard;

/// Tries at opening the stream again after each drop. Each waits at most `--timeout` for the
/// sender (for ever without one, until a stop), so with `--timeout 3` a sender has about
/// 5 × (3 + 1) s to come back before the run ends as one whose feed went silent.
const ATTEMPTS: usize = 5;
/// The pause between two tries, so that a server refusing at once is not asked in a busy loop.
const RETRY_PAUSE: Duration = Duration::from_secs(1);
/// Gaps recorded; a feed that drops all day must not grow the summary without bound.
const MAX_RECORDED: usize = 100;

impl VideoReader {
    /// Open a live stream again when its connection drops (see the module doc). Ignored for
    /// an input that is not a live stream URL.
    pub fn reconnect_on_drop(&mut self, on: bool) {
        self.reconnecting.enabled = on && Self::is_live_stream(&self.path);
    }

    /// The gaps met so far, in order.
    pub fn reconnects(&self) -> &[Reconnect] {
        &self.reconnecting.done
    }

    /// The connection dropped (`reason`): open the stream again. `false` when reconnecting is
    /// off, the run is stopping, or every try failed: the input then ends there.
    pub(super) fn reopen(&mut self, reason: &str) -> bool {
        if !self.reconnecting.enabled || self.watch.stopped() {
            return false;
        }
        self.close_input_io();
        for attempt in 0..ATTEMPTS {
            if attempt > 0 && !self.pause_before_retry() {
                return false;
            }
            self.watch.begin_read();
            let opened = ffmpeg::format::input_with_interrupt_and_dictionary(
                &ffmpeg_url(&self.path),
                self.watch.callback(),
                input_options(&self.path),
            );
            self.watch.end_read();
            let Ok(mut input) = opened else {
                if self.watch.stopped() {
                    return false;
                }
                continue;
            };
            let same = input.stream(self.stream_index).is_some_and(|s| {
                let p = s.parameters();
                p.id() == self.decoder.id() && p.medium() == ffmpeg::media::Type::Video
            });
            if !same {
                self.warnings.push(format!(
                    "reconnected, but video stream {} is not the {:?} stream it was; the input \
                     ends there",
                    self.stream_index,
                    self.decoder.id()
                ));
                return false;
            }
            let (video, audio) = (self.stream_index, &self.info.audio_streams);
            let shared_audio = matches!(self.audio, AudioSide::Shared);
            set_discard(&mut input, |i| {
                i == video || (shared_audio && audio.contains(&i))
            });
            self.input = input;
            self.watch.clear_timed_out();
            self.consecutive_read_errors = 0;
            let r = &mut self.reconnecting;
            if r.done.len() < MAX_RECORDED {
                r.done.push(Reconnect {
                    reason: reason.to_string(),
                    gap_s: 0.0,
                    last_frame_before: None,
                    first_frame_after: None,
                    resumed_at_s: 0.0,
                });
                r.awaiting_packet = true;
                r.awaiting_frame = true;
            }
            return true;
        }
        false
    }

    /// Close the lost connection's I/O before opening a new one: a UDP or SRT listener still
    /// bound to its port would make the new one fail to bind it. The demuxer is closed with
    /// the context when the new input replaces it (or at the end, when none could be opened,
    /// and nothing is read from it again: the input ends).
    fn close_input_io(&mut self) {
        // SAFETY: the context is `self.input`'s own, held mutably, and not in a read. Formats
        // without a file (`AVFMT_NOFILE`: RTSP, devices) keep their own connections and have
        // no `pb` of the library's; for the others `pb` is the context's, opened by
        // `avformat_open_input`, and `avio_closep` sets it to null, which
        // `avformat_close_input` accepts.
        unsafe {
            let ctx = self.input.as_mut_ptr();
            let iformat = (*ctx).iformat;
            let no_file = !iformat.is_null() && (*iformat).flags & ffmpeg::ffi::AVFMT_NOFILE != 0;
            if !no_file && !(*ctx).pb.is_null() {
                ffmpeg::ffi::avio_closep(&mut (*ctx).pb);
            }
        }
    }

    /// Wait between two tries; `false` when the run stops meanwhile.
    fn pause_before_retry(&self) -> bool {
        let until = Instant::now() + RETRY_PAUSE;
        while Instant::now() < until {
            if self.watch.stopped() {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        true
    }

    /// A packet was read from the input (`pts_s`: its time on the continuous timeline, for a
    /// video packet).
    pub(super) fn note_read(&mut self, video_pts_s: Option<f64>) {
        let now = Instant::now();
        let r = &mut self.reconnecting;
        if r.awaiting_packet {
            if let (Some(last), Some(gap)) = (r.last_read, r.done.last_mut()) {
                gap.gap_s = now.duration_since(last).as_secs_f64();
            }
            r.awaiting_packet = false;
        }
        if let (Some(t), true) = (video_pts_s, r.awaiting_frame) {
            if let Some(gap) = r.done.last_mut() {
                if gap.resumed_at_s == 0.0 {
                    gap.resumed_at_s = t;
                }
            }
        }
        r.last_read = Some(now);
    }

    /// Frame `index` at `pts_s` was decoded: the first at or after the stream went on fills
    /// the gap's frame numbers.
    pub(super) fn note_frame(&mut self, index: u64, pts_s: f64) {
        let r = &mut self.reconnecting;
        if !r.awaiting_frame {
            return;
        }
        let Some(gap) = r.done.last_mut() else {
            return;
        };
        // Frames the decoder still held from before the gap come out first.
        if r.awaiting_packet || pts_s + 1e-6 < gap.resumed_at_s {
            return;
        }
        gap.first_frame_after = Some(index);
        gap.last_frame_before = index.checked_sub(1);
        r.awaiting_frame = false;
    }
}
