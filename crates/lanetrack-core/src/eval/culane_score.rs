//! Lane matching as CULane's toolkit scores it: every lane, predicted or labelled, is drawn as
//! a polyline `LINE_WIDTH_PX` wide on a mask the size of the picture; a prediction and a label
//! match when their masks' IoU is at least the threshold, each at most once (a maximum matching
//! of the pairs that clear it); TP, FP and FN are summed over the set and give precision,
//! recall and F1.
//!
//! Unlike the toolkit we draw the points as given (it first passes them through a cubic spline);
//! labels and lanetrack's lines are both sampled every 10 rows, where the two differ by less
//! than a pixel.

use serde::Serialize;

use super::culane_files::Polyline;

/// The width CULane draws lanes at, pixels (its toolkit's default for 1640x590 pictures).
pub const LINE_WIDTH_PX: f64 = 30.0;
/// The IoU a prediction needs with a label to match it.
pub const IOU_THRESHOLD: f64 = 0.5;

/// A lane drawn on a `width x height` picture: one bit per pixel, row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct LaneMask {
    bits: Vec<u64>,
}

impl LaneMask {
    /// `lane` drawn `line_width` pixels wide: every pixel whose centre is within half the width
    /// of one of its segments (round ends and joints, as a thick pen draws).
    pub fn draw(lane: &Polyline, width: usize, height: usize, line_width: f64) -> Self {
        let mut bits = vec![0u64; (width * height).div_ceil(64)];
        let r = line_width / 2.0;
        let mut set = |x: usize, y: usize| {
            let i = y * width + x;
            bits[i / 64] |= 1 << (i % 64);
        };
        let segments: Vec<((f64, f64), (f64, f64))> = match lane.len() {
            0 => Vec::new(),
            1 => vec![(lane[0], lane[0])],
            _ => lane.windows(2).map(|w| (w[0], w[1])).collect(),
        };
        for (a, b) in segments {
            let clamp = |v: f64, hi: usize| v.clamp(0.0, hi as f64 - 1.0);
            if width == 0 || height == 0 {
                break;
            }
            let x0 = clamp(a.0.min(b.0) - r, width).floor() as usize;
            let x1 = clamp(a.0.max(b.0) + r, width).ceil() as usize;
            let y0 = clamp(a.1.min(b.1) - r, height).floor() as usize;
            let y1 = clamp(a.1.max(b.1) + r, height).ceil() as usize;
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let (px, py) = (x as f64 - a.0, y as f64 - a.1);
                    let t = if len2 > 0.0 {
                        ((px * dx + py * dy) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let (ex, ey) = (px - t * dx, py - t * dy);
                    if ex * ex + ey * ey <= r * r {
                        set(x, y);
                    }
                }
            }
        }
        LaneMask { bits }
    }

    /// Pixels drawn.
    pub fn area(&self) -> u64 {
        self.bits.iter().map(|w| u64::from(w.count_ones())).sum()
    }

    /// Intersection over union with `other` (0 when both are empty).
    pub fn iou(&self, other: &LaneMask) -> f64 {
        let (mut inter, mut union) = (0u64, 0u64);
        for (a, b) in self.bits.iter().zip(&other.bits) {
            inter += u64::from((a & b).count_ones());
            union += u64::from((a | b).count_ones());
        }
        if union == 0 {
            0.0
        } else {
            inter as f64 / union as f64
        }
    }
}

/// The most pairs (row, column) with `matches[row][column]` true such that no row and no column
/// is used twice: augmenting paths (Kuhn's algorithm), enough for the handful of lanes a
/// picture has.
pub fn max_matching(matches: &[Vec<bool>]) -> usize {
    let cols = matches.iter().map(Vec::len).max().unwrap_or(0);
    let mut owner: Vec<Option<usize>> = vec![None; cols];
    fn augment(
        row: usize,
        matches: &[Vec<bool>],
        seen: &mut [bool],
        owner: &mut [Option<usize>],
    ) -> bool {
        for (c, &ok) in matches[row].iter().enumerate() {
            if !ok || seen[c] {
                continue;
            }
            seen[c] = true;
            if owner[c].is_none_or(|other| augment(other, matches, seen, owner)) {
                owner[c] = Some(row);
                return true;
            }
        }
        false
    }
    (0..matches.len())
        .filter(|&row| augment(row, matches, &mut vec![false; cols], &mut owner))
        .count()
}

/// True and false positives and false negatives (they add up across pictures).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CulaneCounts {
    pub tp: usize,
    pub fp: usize,
    #[serde(rename = "fn")]
    pub fn_: usize,
}

impl CulaneCounts {
    pub fn add(&mut self, o: &CulaneCounts) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.fn_ += o.fn_;
    }

    /// `(precision, recall, F1)`; a rate with nothing to divide by is 0 (the toolkit's).
    pub fn rates(&self) -> (f64, f64, f64) {
        let div = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        let p = div(self.tp, self.tp + self.fp);
        let r = div(self.tp, self.tp + self.fn_);
        let f1 = if p + r > 0.0 {
            2.0 * p * r / (p + r)
        } else {
            0.0
        };
        (p, r, f1)
    }
}

/// Score one picture's predicted lanes against its labelled ones on a `width x height` mask.
pub fn score_picture(
    pred: &[Polyline],
    truth: &[Polyline],
    width: usize,
    height: usize,
) -> CulaneCounts {
    let draw = |l: &Polyline| LaneMask::draw(l, width, height, LINE_WIDTH_PX);
    let pm: Vec<LaneMask> = pred.iter().map(draw).collect();
    let tm: Vec<LaneMask> = truth.iter().map(draw).collect();
    let matches: Vec<Vec<bool>> = pm
        .iter()
        .map(|p| tm.iter().map(|t| p.iou(t) >= IOU_THRESHOLD).collect())
        .collect();
    let tp = max_matching(&matches);
    CulaneCounts {
        tp,
        fp: pred.len() - tp,
        fn_: truth.len() - tp,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vertical_line_covers_its_width_and_length() {
        // x = 50 from y = 20 to 80, 30 px wide: columns 35..=65 over rows 20..=80, plus the
        // round ends.
        let m = LaneMask::draw(&vec![(50.0, 20.0), (50.0, 80.0)], 100, 100, 30.0);
        let body = 31 * 61;
        let caps = m.area() as i64 - body as i64;
        // Two half discs of radius 15, without their diameters: about pi * 15^2 - 31.
        assert!((caps - 676).abs() < 20, "caps {caps}");
        // Two long lines 10 px apart: the bands share 21 of 41 columns over 661 rows, and the
        // round ends add two discs of radius 15 whose centres are 10 px apart (intersection
        // 2r^2 acos(d/2r) - (d/2) sqrt(4r^2 - d^2) = 412.5, union 2 pi r^2 - 412.5 = 1001.2).
        let a = LaneMask::draw(&vec![(50.0, 20.0), (50.0, 680.0)], 100, 700, 30.0);
        let b = LaneMask::draw(&vec![(60.0, 20.0), (60.0, 680.0)], 100, 700, 30.0);
        let expected = (21.0 * 661.0 + 412.5) / (41.0 * 661.0 + 1001.2);
        let iou = a.iou(&b);
        assert!((iou - expected).abs() < 0.01, "iou {iou} vs {expected}");
        assert!(iou > 0.5, "a 10 px shift of a long line still matches");
    }

    #[test]
    fn matching_is_one_to_one_and_maximal() {
        // Row 0 could take either column; a greedy pick of column 0 would leave row 1 out.
        assert_eq!(max_matching(&[vec![true, true], vec![true, false]]), 2);
        assert_eq!(max_matching(&[vec![true], vec![true]]), 1);
        assert_eq!(max_matching(&[]), 0);
    }

    #[test]
    fn rates_of_nothing_are_zero_not_nan() {
        assert_eq!(CulaneCounts::default().rates(), (0.0, 0.0, 0.0));
        let c = CulaneCounts {
            tp: 3,
            fp: 1,
            fn_: 2,
        };
        let (p, r, f1) = c.rates();
        assert_eq!((p, r), (0.75, 0.6));
        assert!((f1 - 2.0 / 3.0).abs() < 1e-12);
    }
}
