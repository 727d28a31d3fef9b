//! What a run on a live input measures for the summary's `live` section.

use std::time::Instant;

use crate::report::{BufferedSummary, FrameRecord, FrameSink};
use crate::video::Buffered;

/// A sink that notes when the first record came, seconds after `started`.
pub(super) struct FirstRecord {
    started: Instant,
    at_s: Option<f64>,
}

impl FirstRecord {
    pub(super) fn new(started: Instant) -> Self {
        FirstRecord {
            started,
            at_s: None,
        }
    }

    pub(super) fn at_s(&self) -> Option<f64> {
        self.at_s
    }
}

impl FrameSink for FirstRecord {
    fn frame(&mut self, _: &FrameRecord) -> std::io::Result<()> {
        self.at_s
            .get_or_insert_with(|| self.started.elapsed().as_secs_f64());
        Ok(())
    }
}

/// The summary's figures of what a stream's lookahead held.
pub(super) fn buffered_summary(b: Buffered) -> BufferedSummary {
    BufferedSummary {
        frames: b.frames,
        seconds: b.seconds,
        bytes: b.bytes,
        full: b.full,
    }
}
