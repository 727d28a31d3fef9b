//! Per-stage busy time, so throughput can be reported per stage and not just overall.

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::report::StageStat;

/// Shared collector; each stage adds its totals once, when it ends.
#[derive(Debug, Default)]
pub(super) struct Stats {
    stages: Mutex<BTreeMap<&'static str, (Duration, u64)>>,
}

impl Stats {
    pub(super) fn add(&self, stage: &'static str, busy: Duration, frames: u64) {
        if let Ok(mut m) = self.stages.lock() {
            let e = m.entry(stage).or_default();
            e.0 += busy;
            e.1 += frames;
        }
    }

    pub(super) fn snapshot(&self) -> BTreeMap<String, StageStat> {
        let m = match self.stages.lock() {
            Ok(m) => m.clone(),
            Err(p) => p.into_inner().clone(),
        };
        m.into_iter()
            .map(|(k, (busy, frames))| {
                let busy_s = busy.as_secs_f64();
                let ms_per_frame = if frames > 0 {
                    busy_s * 1e3 / frames as f64
                } else {
                    0.0
                };
                (
                    k.to_string(),
                    StageStat {
                        ms_per_frame,
                        frames,
                        busy_s,
                    },
                )
            })
            .collect()
    }
}

/// A stage's local stopwatch: accumulates busy time without touching shared state per frame.
#[derive(Debug)]
pub(super) struct Busy {
    total: Duration,
    pub frames: u64,
}

impl Busy {
    pub(super) fn new() -> Self {
        Busy {
            total: Duration::ZERO,
            frames: 0,
        }
    }

    /// Time `f` as one frame's work.
    pub(super) fn time<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let r = f();
        self.total += t.elapsed();
        self.frames += 1;
        r
    }

    /// Time `f` as work that belongs to no single frame (start-up, flushing).
    pub(super) fn time_extra<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let r = f();
        self.total += t.elapsed();
        r
    }

    pub(super) fn report(self, stats: &Stats, stage: &'static str) {
        stats.add(stage, self.total, self.frames);
    }
}

impl Default for Busy {
    fn default() -> Self {
        Self::new()
    }
}
