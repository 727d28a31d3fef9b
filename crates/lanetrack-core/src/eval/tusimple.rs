//! Lane-point scoring as the TuSimple benchmark defines it, over any set of lines sampled at
//! fixed rows: our ego lines, or (later) a TuSimple label file's lanes.
//!
//! A point is correct when the predicted x at the same row is within the threshold; a truth
//! line is matched when its best predicted line gets at least 85% of its points right.
//! Accuracy = Σ correct points / Σ truth points; FP = unmatched predictions / predictions;
//! FN = unmatched truth lines / truth lines. Unlike the official script we do not widen the
//! threshold by 1/cos of the line's angle, and we count only truth rows where the line exists.

use serde::{Deserialize, Serialize};

/// Lines as x per row (TuSimple layout): `lanes[i][j]` is line i at row `h_samples[j]`,
/// negative where absent.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LaneSet {
    pub h_samples: Vec<u32>,
    pub lanes: Vec<Vec<f64>>,
}

/// TuSimple's thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TusimpleParams {
    /// A point is correct when `|x_pred - x_true| < pixel_threshold`.
    pub pixel_threshold: f64,
    /// Fraction of a line's points that must be correct for it to count as matched.
    pub match_fraction: f64,
}

impl Default for TusimpleParams {
    fn default() -> Self {
        TusimpleParams {
            pixel_threshold: 20.0,
            match_fraction: 0.85,
        }
    }
}

impl LaneSet {
    /// x of line `i` at `row`: exact when `row` is a sample, linearly interpolated between the
    /// two samples around it when both are present, `None` otherwise. Lets a report sampled at
    /// other rows be scored against the truth's rows.
    pub fn x_at(&self, i: usize, row: u32) -> Option<f64> {
        let line = self.lanes.get(i)?;
        let rows = &self.h_samples;
        let j = rows.partition_point(|&r| r < row);
        let x = |k: usize| line.get(k).copied().filter(|&x| x >= 0.0);
        if rows.get(j) == Some(&row) {
            return x(j);
        }
        if j == 0 || j >= rows.len() {
            return None;
        }
        let (x0, x1) = (x(j - 1)?, x(j)?);
        let (r0, r1) = (rows[j - 1] as f64, rows[j] as f64);
        Some(x0 + (x1 - x0) * (row as f64 - r0) / (r1 - r0))
    }

    /// Line `i` resampled to `rows`.
    pub fn resampled(&self, i: usize, rows: &[u32]) -> Vec<Option<f64>> {
        rows.iter().map(|&r| self.x_at(i, r)).collect()
    }
}

/// Counts for one image (they add up across images).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LaneCounts {
    pub correct_points: usize,
    pub truth_points: usize,
    pub truth_lines: usize,
    pub pred_lines: usize,
    pub matched_lines: usize,
}

impl LaneCounts {
    pub fn add(&mut self, o: &LaneCounts) {
        self.correct_points += o.correct_points;
        self.truth_points += o.truth_points;
        self.truth_lines += o.truth_lines;
        self.pred_lines += o.pred_lines;
        self.matched_lines += o.matched_lines;
    }

    /// `(accuracy, fp rate, fn rate)`. With nothing to find, accuracy is 1; with nothing
    /// predicted, the FP rate is 0.
    pub fn rates(&self) -> (f64, f64, f64) {
        let acc = if self.truth_points == 0 {
            1.0
        } else {
            self.correct_points as f64 / self.truth_points as f64
        };
        let fp = if self.pred_lines == 0 {
            0.0
        } else {
            self.pred_lines.saturating_sub(self.matched_lines) as f64 / self.pred_lines as f64
        };
        let fn_ = if self.truth_lines == 0 {
            0.0
        } else {
            (self.truth_lines - self.matched_lines) as f64 / self.truth_lines as f64
        };
        (acc, fp, fn_)
    }
}

/// Score one image's predicted lines against its truth lines (at the truth's rows).
pub fn score_lanes(pred: &LaneSet, truth: &LaneSet, p: &TusimpleParams) -> LaneCounts {
    let rows = &truth.h_samples;
    let preds: Vec<Vec<Option<f64>>> = (0..pred.lanes.len())
        .map(|i| pred.resampled(i, rows))
        .filter(|l| l.iter().any(Option::is_some))
        .collect();
    let mut c = LaneCounts {
        pred_lines: preds.len(),
        ..Default::default()
    };
    for line in &truth.lanes {
        let pts: Vec<(usize, f64)> = line
            .iter()
            .enumerate()
            .take(rows.len())
            .filter(|&(_, &x)| x >= 0.0)
            .map(|(j, &x)| (j, x))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let best = preds
            .iter()
            .map(|pl| {
                pts.iter()
                    .filter(|&&(j, x)| pl[j].is_some_and(|px| (px - x).abs() < p.pixel_threshold))
                    .count()
            })
            .max()
            .unwrap_or(0);
        c.truth_lines += 1;
        c.truth_points += pts.len();
        c.correct_points += best;
        if best as f64 >= p.match_fraction * pts.len() as f64 {
            c.matched_lines += 1;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(lanes: Vec<Vec<f64>>) -> LaneSet {
        LaneSet {
            h_samples: vec![100, 110, 120, 130],
            lanes,
        }
    }

    #[test]
    fn identical_lines_are_all_correct() {
        let t = set(vec![
            vec![10.0, 20.0, 30.0, 40.0],
            vec![-2.0, 80.0, 90.0, 100.0],
        ]);
        let c = score_lanes(&t, &t, &TusimpleParams::default());
        assert_eq!(c.correct_points, 7);
        assert_eq!(c.truth_points, 7);
        assert_eq!(c.rates(), (1.0, 0.0, 0.0));
    }

    #[test]
    fn threshold_is_strict_and_partial_lines_do_not_match() {
        let t = set(vec![vec![10.0, 20.0, 30.0, 40.0]]);
        // Two points at exactly 20 px are wrong, two are right: 50% < 85%, so unmatched.
        let p = set(vec![vec![30.0, 40.0, 30.0, 40.0]]);
        let c = score_lanes(&p, &t, &TusimpleParams::default());
        assert_eq!(
            (c.correct_points, c.truth_points, c.matched_lines),
            (2, 4, 0)
        );
        assert_eq!(c.rates(), (0.5, 1.0, 1.0));
    }

    #[test]
    fn missing_prediction_is_a_false_negative_not_a_false_positive() {
        let t = set(vec![vec![10.0, 20.0, 30.0, 40.0]]);
        let c = score_lanes(&LaneSet::default(), &t, &TusimpleParams::default());
        assert_eq!(c.rates(), (0.0, 0.0, 1.0));
    }

    #[test]
    fn other_rows_are_interpolated() {
        let p = LaneSet {
            h_samples: vec![100, 120],
            lanes: vec![vec![10.0, 30.0]],
        };
        assert_eq!(p.x_at(0, 110), Some(20.0));
        assert_eq!(p.x_at(0, 120), Some(30.0));
        assert_eq!(p.x_at(0, 130), None);
        assert_eq!(p.x_at(1, 110), None);
    }
}
