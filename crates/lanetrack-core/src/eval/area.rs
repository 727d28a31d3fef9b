//! Pixel overlap of the ego-lane area: the polygon between the left and right lines through
//! their points at the sample rows, rasterised row by row and compared with the true area.
//!
//! The area is convex per row (one span between the two lines), so it is kept as one span per
//! pixel row rather than as a mask: intersections are exact and cost nothing per pixel.

use std::collections::BTreeMap;

use serde::Serialize;

use super::tusimple::LaneSet;

/// Per pixel row, the continuous span `[x_left, x_right]` of the lane area.
pub type Spans = BTreeMap<u32, (f64, f64)>;

/// The area between lines 0 and 1 of `set`, at every pixel row between consecutive sample rows
/// where both lines are present at both ends (linear in between, as the polygon's edges are).
pub fn lane_area(set: &LaneSet) -> Spans {
    let mut spans = Spans::new();
    let rows = &set.h_samples;
    let at = |i: usize, j: usize| {
        set.lanes
            .get(i)
            .and_then(|l| l.get(j))
            .copied()
            .filter(|&x| x >= 0.0)
    };
    for j in 0..rows.len().saturating_sub(1) {
        let (Some(l0), Some(r0), Some(l1), Some(r1)) =
            (at(0, j), at(1, j), at(0, j + 1), at(1, j + 1))
        else {
            continue;
        };
        let (y0, y1) = (rows[j], rows[j + 1]);
        for y in y0..=y1 {
            let t = (y - y0) as f64 / (y1 - y0).max(1) as f64;
            let (a, b) = (l0 + (l1 - l0) * t, r0 + (r1 - r0) * t);
            spans.insert(y, (a.min(b), a.max(b)));
        }
    }
    spans
}

/// `pred` restricted to the rows `truth` spans (first to last labelled row), when the truth has
/// any area. Below the last labelled row the lines are hidden (the bonnet) or out of the picture,
/// not absent: the label says nothing there, as TuSimple scores only the rows it labels. A frame
/// whose truth has no area keeps all of `pred`, so a lane drawn where none is counts against it.
pub fn within_labelled_rows(pred: &Spans, truth: &Spans) -> Spans {
    match (truth.keys().next(), truth.keys().next_back()) {
        (Some(&lo), Some(&hi)) => pred.range(lo..=hi).map(|(&y, &s)| (y, s)).collect(),
        _ => pred.clone(),
    }
}

/// Pixel columns (centres at integers) inside `[a, b]`, clipped to `[0, width)` if known.
fn columns(a: f64, b: f64, width: Option<u32>) -> u64 {
    let lo = a.ceil().max(0.0);
    let hi = match width {
        Some(w) => b.floor().min(w as f64 - 1.0),
        None => b.floor(),
    };
    if hi >= lo {
        (hi - lo) as u64 + 1
    } else {
        0
    }
}

/// Pixel counts of predicted area, true area and their overlap; they add across frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct AreaCounts {
    pub pred: u64,
    pub truth: u64,
    pub both: u64,
}

impl AreaCounts {
    pub fn add(&mut self, o: &AreaCounts) {
        self.pred += o.pred;
        self.truth += o.truth;
        self.both += o.both;
    }
}

/// Compare two areas.
pub fn compare(pred: &Spans, truth: &Spans, width: Option<u32>) -> AreaCounts {
    let count = |s: &Spans| s.values().map(|&(a, b)| columns(a, b, width)).sum();
    let both = pred
        .iter()
        .filter_map(|(y, &(a, b))| {
            truth
                .get(y)
                .map(|&(c, d)| columns(a.max(c), b.min(d), width))
        })
        .sum();
    AreaCounts {
        pred: count(pred),
        truth: count(truth),
        both,
    }
}

/// Pixel scores of the lane area.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PixelScores {
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
    pub iou: f64,
    pub dice: f64,
}

impl AreaCounts {
    /// Scores with the empty cases defined so that finding nothing where there is nothing is
    /// perfect and finding nothing where there is something scores 0.
    pub fn scores(&self) -> PixelScores {
        let (p, t, b) = (self.pred as f64, self.truth as f64, self.both as f64);
        let ratio = |num: f64, den: f64| {
            if den > 0.0 {
                num / den
            } else {
                (num == 0.0) as u8 as f64
            }
        };
        let precision = if p > 0.0 {
            b / p
        } else if t > 0.0 {
            0.0
        } else {
            1.0
        };
        let recall = ratio(b, t);
        let f1 = if precision + recall > 0.0 {
            2.0 * precision * recall / (precision + recall)
        } else {
            0.0
        };
        PixelScores {
            precision,
            recall,
            f1,
            iou: ratio(b, p + t - b),
            dice: ratio(2.0 * b, p + t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(left: Vec<f64>, right: Vec<f64>) -> LaneSet {
        LaneSet {
            h_samples: vec![0, 10],
            lanes: vec![left, right],
        }
    }

    #[test]
    fn rectangle_area_counts_pixel_centres() {
        let a = lane_area(&set(vec![0.0, 0.0], vec![9.0, 9.0]));
        let c = compare(&a, &a, None);
        // 11 rows (0..=10) of 10 columns (0..=9).
        assert_eq!(
            c,
            AreaCounts {
                pred: 110,
                truth: 110,
                both: 110
            }
        );
        let s = c.scores();
        assert_eq!((s.precision, s.recall, s.iou, s.dice), (1.0, 1.0, 1.0, 1.0));
    }

    #[test]
    fn area_below_the_labels_is_not_scored_but_a_lane_where_none_is_labelled_is() {
        let truth = lane_area(&set(vec![0.0, 0.0], vec![9.0, 9.0]));
        let longer = lane_area(&LaneSet {
            h_samples: vec![0, 10, 20],
            lanes: vec![vec![0.0, 0.0, 0.0], vec![9.0, 9.0, 9.0]],
        });
        let clipped = within_labelled_rows(&longer, &truth);
        assert_eq!(compare(&clipped, &truth, None).scores().iou, 1.0);
        let none = Spans::new();
        assert_eq!(within_labelled_rows(&longer, &none), longer);
    }

    #[test]
    fn half_overlap_scores() {
        let t = lane_area(&set(vec![0.0, 0.0], vec![9.0, 9.0]));
        let p = lane_area(&set(vec![5.0, 5.0], vec![14.0, 14.0]));
        let c = compare(&p, &t, None);
        assert_eq!((c.pred, c.truth, c.both), (110, 110, 55));
        let s = c.scores();
        assert!((s.precision - 0.5).abs() < 1e-12 && (s.recall - 0.5).abs() < 1e-12);
        assert!((s.iou - 55.0 / 165.0).abs() < 1e-12);
        assert!((s.dice - 0.5).abs() < 1e-12 && (s.f1 - 0.5).abs() < 1e-12);
        // Clipping at the image edge removes the columns past it.
        assert_eq!(compare(&p, &t, Some(10)).pred, 55);
    }

    #[test]
    fn rows_with_a_missing_line_have_no_area() {
        let a = lane_area(&set(vec![0.0, -2.0], vec![9.0, 9.0]));
        assert!(a.is_empty());
        let empty = AreaCounts::default().scores();
        assert_eq!(empty.iou, 1.0);
        let missed = AreaCounts {
            pred: 0,
            truth: 10,
            both: 0,
        }
        .scores();
        assert_eq!(
            (missed.precision, missed.recall, missed.iou),
            (0.0, 0.0, 0.0)
        );
    }
}
