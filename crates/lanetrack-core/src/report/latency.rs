//! Latency from a frame's arrival to its report line, summarised as median and p99 without
//! keeping one number per frame: a run on a camera may last days, so the figures are counted
//! into a fixed histogram whose bins grow geometrically (each 2 % wider than the last), which
//! keeps every percentile within 1 % of the exact one for any latency from 10 µs to ten minutes.

use serde::Serialize;

/// The lowest latency told apart from zero, milliseconds.
const FLOOR_MS: f64 = 0.01;
/// Each bin's upper edge is this many times its lower edge.
const GROWTH: f64 = 1.02;
/// Bins from `FLOOR_MS` up: 1.02^920 × 0.01 ms is about 13 minutes; anything longer lands in
/// the last bin (and `max_ms` still says how long it was).
const BINS: usize = 920;

/// Counts of latencies by bin (see the module doc).
#[derive(Clone, Debug)]
pub struct LatencyHistogram {
    counts: Vec<u64>,
    total: u64,
    max_ms: f64,
}

/// The summary's `latency`: milliseconds from a frame's arrival (leaving the decoder; for
/// `--realtime`, the moment its time came) to its report line being written.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LatencySummary {
    /// Frames measured (those processed; dropped frames have no lane work to measure).
    pub frames: u64,
    pub median_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    pub fn new() -> Self {
        LatencyHistogram {
            counts: vec![0; BINS],
            total: 0,
            max_ms: 0.0,
        }
    }

    /// Count one latency.
    pub fn add(&mut self, ms: f64) {
        let ms = if ms.is_finite() { ms.max(0.0) } else { 0.0 };
        let bin = if ms <= FLOOR_MS {
            0
        } else {
            ((ms / FLOOR_MS).ln() / GROWTH.ln()).floor() as usize + 1
        };
        self.counts[bin.min(BINS - 1)] += 1;
        self.total += 1;
        self.max_ms = self.max_ms.max(ms);
    }

    /// The latency below which a share `q` (0 to 1) of those counted lie: the middle of its
    /// bin, in geometric terms (`None` before the first).
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.total == 0 {
            return None;
        }
        // The rank of the wanted value, from 1: the median of 4 values is the 2nd.
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        let bin = self
            .counts
            .iter()
            .position(|&c| {
                seen += c;
                seen >= rank
            })
            .unwrap_or(BINS - 1);
        let value = match bin {
            // At most 10 µs: as good as none.
            0 => 0.0,
            b => FLOOR_MS * GROWTH.powf(b as f64 - 0.5),
        };
        // A bin's middle can lie past the largest value in it.
        Some(value.min(self.max_ms))
    }

    /// The summary's figures (`None` before the first latency).
    pub fn summary(&self) -> Option<LatencySummary> {
        Some(LatencySummary {
            frames: self.total,
            median_ms: self.quantile(0.5)?,
            p99_ms: self.quantile(0.99)?,
            max_ms: self.max_ms,
        })
    }
}

impl LatencySummary {
    /// One line for the screen.
    pub fn one_line(&self) -> String {
        format!(
            "latency from a frame's arrival to its report line: median {:.1} ms, p99 {:.1} ms, \
             max {:.1} ms ({} frames)",
            self.median_ms, self.p99_ms, self.max_ms, self.frames
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact quantile of `v` by the same rank rule.
    fn exact(v: &mut [f64], q: f64) -> f64 {
        v.sort_by(f64::total_cmp);
        let rank = ((q * v.len() as f64).ceil() as usize).max(1);
        v[rank - 1]
    }

    #[test]
    fn percentiles_are_within_one_percent_of_the_exact_ones() {
        // A spread like a run's: mostly 5–40 ms, a tail to 900 ms.
        let mut v: Vec<f64> = (0..10_000)
            .map(|i| {
                let x = (i as f64 * 0.618_034).fract();
                if i % 97 == 0 {
                    100.0 + 800.0 * x
                } else {
                    5.0 + 35.0 * x * x
                }
            })
            .collect();
        let mut h = LatencyHistogram::new();
        v.iter().for_each(|&ms| h.add(ms));
        for q in [0.01, 0.5, 0.9, 0.99, 1.0] {
            let (got, want) = (h.quantile(q).unwrap(), exact(&mut v, q));
            assert!((got / want - 1.0).abs() <= 0.01, "q {q}: {got} vs {want}");
        }
        let s = h.summary().unwrap();
        assert_eq!(s.frames, 10_000);
        assert_eq!(s.max_ms, exact(&mut v, 1.0));
    }

    #[test]
    fn empty_zero_huge_and_nonsense_values_are_handled() {
        let mut h = LatencyHistogram::new();
        assert_eq!(h.summary(), None);
        h.add(0.0);
        assert_eq!(h.quantile(0.5), Some(0.0));
        h.add(f64::NAN);
        h.add(-3.0);
        h.add(1e9);
        let s = h.summary().unwrap();
        assert_eq!((s.frames, s.max_ms), (4, 1e9));
        assert_eq!(s.median_ms, 0.0);
        // Past the last bin: the last bin's middle, which is still far over ten minutes.
        assert!(s.p99_ms > 600_000.0, "{s:?}");
    }
}
