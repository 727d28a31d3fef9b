//! What a live run changes in the decoder's hand-off to the workers: frames paced by their
//! timestamps (`--realtime`), and, for an input that cannot wait, frames dropped before the lane
//! work when the pipeline is full and they are more than [`MAX_LAG_S`] behind the input's
//! clock, so the run never falls further behind than that and memory stays bounded.
//!
//! A dropped frame still gets its report line, in order: its time rides with the next frame
//! that is handed on (`WorkItem::dropped_before`), or, after the last one, with the run's end
//! (`Shared::tail_dropped`), and the tracking stage writes it before that frame's own.

use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TrySendError};

use super::process::WorkItem;
use super::shared::{Shared, POLL};
use crate::report::{FrameRecord, FrameSink, LatencyHistogram};

/// Dropped frames whose times wait for the next frame handed on. A run whose stages have all
/// stalled drops every frame; past this many in a row (43 minutes at 25 fps, 512 kB of times)
/// the decoder waits for the pipeline instead, so even a stage stuck for good cannot grow the
/// list without bound.
const MAX_PENDING_DROPS: usize = 1 << 16;

/// `--realtime`: the wall clock a file's frames are handed on by.
#[derive(Default)]
pub(super) struct Pace {
    /// When the first frame was handed on, and its time.
    start: Option<(Instant, f64)>,
}

impl Pace {
    /// Wait until the frame at `pts_s` is due: as long after the first frame as its timestamp
    /// is after the first one's. Ends early when the run aborts or is stopped.
    pub(super) fn wait(&mut self, shared: &Shared, pts_s: f64) {
        let (start, first) = *self.start.get_or_insert((Instant::now(), pts_s));
        let due = start + Duration::from_secs_f64((pts_s - first).max(0.0));
        loop {
            let now = Instant::now();
            if now >= due || shared.aborted() || shared.stopping() {
                return;
            }
            std::thread::sleep((due - now).min(POLL));
        }
    }
}

/// How a frame left the decoder.
pub(super) enum Handoff {
    /// On its way to the workers.
    Sent,
    /// Dropped: its buffers come back, for the next frame to be decoded into.
    Dropped(Box<WorkItem>),
    /// The workers have gone (the run is ending).
    Gone,
}

/// How far behind the input's own clock a frame may be and still wait for a place in the
/// pipeline rather than be dropped. Short waits cost nothing (a UDP socket's buffer or the
/// sender's holds the data meanwhile), and they are what the first frames need while the stages
/// build their tables: without this, a stream lost its first dozen frames to that start-up, and
/// to the burst of packets FFmpeg holds back while it probes a stream.
const MAX_LAG_S: f64 = 0.5;

/// The decoder's side of the hand-off: blocking sends, or for an input that cannot wait, sends
/// that drop a frame when the pipeline is full and the frame is behind the input's clock.
pub(super) struct Admission {
    /// Frames may be dropped (a live stream, or `--realtime`).
    droppable: bool,
    /// Times of the frames dropped since the last one handed on.
    pending: Vec<f64>,
    /// The input's clock: the smallest (arrival - timestamp) seen, seconds since `epoch`. A
    /// frame whose own difference is larger came that much later than the input's pace says.
    epoch: Instant,
    earliest: Option<f64>,
}

impl Admission {
    pub(super) fn new(droppable: bool) -> Self {
        Admission {
            droppable,
            pending: Vec::new(),
            epoch: Instant::now(),
            earliest: None,
        }
    }

    /// How far behind the input's clock a frame at `pts_s` handed on now is, seconds.
    fn lag(&mut self, pts_s: f64) -> f64 {
        let offset = self.epoch.elapsed().as_secs_f64() - pts_s;
        let earliest = self.earliest.map_or(offset, |e| e.min(offset));
        self.earliest = Some(earliest);
        offset - earliest
    }

    /// Hand `item` on. `must_keep`: the frame may not be dropped (a stream's first seconds,
    /// held while its view was found: processing them all is what they were held for).
    pub(super) fn hand_off(
        &mut self,
        shared: &Shared,
        (token_tx, token_rx): (&Sender<()>, &Receiver<()>),
        work_tx: &Sender<Box<WorkItem>>,
        mut item: Box<WorkItem>,
        must_keep: bool,
    ) -> Handoff {
        std::mem::swap(&mut item.dropped_before, &mut self.pending);
        self.pending.clear();
        let late = self.droppable && self.lag(item.time.pts_s) > MAX_LAG_S;
        let may_drop = late && !must_keep && item.dropped_before.len() < MAX_PENDING_DROPS;
        if !may_drop {
            return if shared.send(token_tx, ()) && shared.send(work_tx, item) {
                Handoff::Sent
            } else {
                Handoff::Gone
            };
        }
        // Single producer: a token or a place in the queue found free stays free until taken.
        match token_tx.try_send(()) {
            Ok(()) => {}
            Err(TrySendError::Full(())) => return self.drop_item(item),
            Err(TrySendError::Disconnected(())) => return Handoff::Gone,
        }
        match work_tx.try_send(item) {
            Ok(()) => Handoff::Sent,
            Err(TrySendError::Full(item)) => {
                // The token taken for it goes back.
                let _ = token_rx.try_recv();
                self.drop_item(item)
            }
            Err(TrySendError::Disconnected(_)) => Handoff::Gone,
        }
    }

    fn drop_item(&mut self, mut item: Box<WorkItem>) -> Handoff {
        std::mem::swap(&mut item.dropped_before, &mut self.pending);
        self.pending.push(item.time.pts_s);
        Handoff::Dropped(item)
    }

    /// The input has ended before frame `next_index`: the frames dropped after the last one
    /// handed on are reported at the end.
    pub(super) fn finish(self, shared: &Shared, next_index: u64) {
        if self.pending.is_empty() {
            return;
        }
        let first = next_index.saturating_sub(self.pending.len() as u64);
        if let Ok(mut tail) = shared.tail_dropped.lock() {
            *tail = Some((first, self.pending));
        }
    }
}

/// The tracking stage's side: the dropped frames' report lines, and the latency of the others.
pub(super) struct Outcome {
    latency: LatencyHistogram,
    dropped: u64,
}

impl Outcome {
    pub(super) fn new() -> Self {
        Outcome {
            latency: LatencyHistogram::new(),
            dropped: 0,
        }
    }

    /// Report the frames dropped just before frame `next` (their times in `dropped`, the last
    /// of them frame `next - 1`), emptying the list for the item's next use.
    pub(super) fn report_dropped(
        &mut self,
        next: u64,
        dropped: &mut Vec<f64>,
        report: Option<&mut (dyn FrameSink + '_)>,
    ) -> std::io::Result<()> {
        let first = next.saturating_sub(dropped.len() as u64);
        self.dropped += dropped.len() as u64;
        if let Some(r) = report {
            for (k, pts_s) in dropped.iter().enumerate() {
                r.frame(&FrameRecord::dropped(first + k as u64, *pts_s))?;
            }
        }
        dropped.clear();
        Ok(())
    }

    /// A processed frame's report line has been written.
    pub(super) fn written(&mut self, arrived: Option<Instant>) {
        if let Some(t) = arrived {
            self.latency.add(t.elapsed().as_secs_f64() * 1e3);
        }
    }

    /// The figures, for the run's result.
    pub(super) fn finish(self, shared: &Shared) {
        shared
            .dropped
            .store(self.dropped, std::sync::atomic::Ordering::SeqCst);
        if let Ok(mut l) = shared.latency.lock() {
            *l = self.latency.summary();
        }
    }
}
