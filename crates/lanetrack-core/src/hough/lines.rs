//! From segments to the two lane lines: sort by lean and side, reject outliers per side with the
//! interquartile-range rule, and average what is left.
//!
//! A lane line is written `x = x0 + dxdy · y` in frame pixels (y down): the form stays finite for
//! the near-vertical lines a dashcam sees, where `y = m·x + b` would not.

use super::pht::Segment;
use crate::stats::quantile_sorted;
use crate::track::Side;
use serde::Serialize;

/// One straight line `x = x0 + dxdy · y` in frame pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Line {
    pub x0: f64,
    pub dxdy: f64,
}

impl Line {
    pub fn x_at(&self, y: f64) -> f64 {
        self.x0 + self.dxdy * y
    }

    /// Where two lines cross, if they are not parallel.
    pub fn intersection(&self, other: &Line) -> Option<(f64, f64)> {
        let d = self.dxdy - other.dxdy;
        if d.abs() < 1e-9 {
            return None;
        }
        let y = (other.x0 - self.x0) / d;
        Some((self.x_at(y), y))
    }

    /// As the report's fit `[a, b, c]` of `x = a·y² + b·y + c` (here `a = 0`).
    pub fn as_fit(&self) -> [f64; 3] {
        [0.0, self.dxdy, self.x0]
    }
}

/// What became of one segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Averaged into its side's line.
    Kept(Side),
    /// Too flat or too steep for a lane line (shadows across the road, poles, car sides).
    Lean,
    /// Leans the wrong way for the side of the picture it is on (a left line on the right half).
    WrongSide,
    /// Not the edge of a bright painted band (a crack, a seam, a barrier's foot, a shadow's
    /// edge): see the detector's paint test.
    NotPaint,
    /// Outside its side's interquartile fences in slope or in where it crosses the bottom row.
    Outlier(Side),
}

/// The result of [`fit_sides`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SideLines {
    pub left: Option<Line>,
    pub right: Option<Line>,
    /// Every segment, in frame pixels, with what became of it.
    pub segments: Vec<(Segment, Verdict)>,
}

/// Sort `segments` (frame pixels) into the two lane lines of a picture whose car sits at column
/// `centre_x`: left lines lean `/` (x falls as y grows) and lie left of the centre, right lines
/// `\` on the right. Per side, segments outside the interquartile fences (`iqr_k` IQRs beyond
/// the quartiles) of slope `dxdy` or of the crossing `x_at(y_ref)` are outliers; the line is the
/// length-weighted mean slope and crossing of the rest (longer segments are better measured).
pub fn fit_sides(
    segments: &[Segment],
    centre_x: f64,
    y_ref: f64,
    min_lean_deg: f64,
    max_lean_deg: f64,
    iqr_k: f64,
) -> SideLines {
    let mut out = SideLines {
        segments: Vec::with_capacity(segments.len()),
        ..SideLines::default()
    };
    for s in segments {
        let (dx, dy) = (s.x2 - s.x1, s.y2 - s.y1);
        let lean = dy.abs().atan2(dx.abs()).to_degrees();
        let verdict = if !(min_lean_deg..=max_lean_deg).contains(&lean) || dy == 0.0 {
            Verdict::Lean
        } else {
            let dxdy = dx / dy;
            let mid = (s.x1 + s.x2) / 2.0;
            match (dxdy < 0.0, mid < centre_x) {
                (true, true) => Verdict::Kept(Side::Left),
                (false, false) => Verdict::Kept(Side::Right),
                _ => Verdict::WrongSide,
            }
        };
        out.segments.push((*s, verdict));
    }
    for side in [Side::Left, Side::Right] {
        let line = side_line(&mut out.segments, side, y_ref, iqr_k);
        match side {
            Side::Left => out.left = line,
            Side::Right => out.right = line,
        }
    }
    out
}

/// Apply the IQR rule to the segments kept for `side` (marking outliers) and average the rest.
fn side_line(segs: &mut [(Segment, Verdict)], side: Side, y_ref: f64, iqr_k: f64) -> Option<Line> {
    let params = |s: &Segment| {
        let dxdy = (s.x2 - s.x1) / (s.y2 - s.y1);
        let x_ref = s.x1 + dxdy * (y_ref - s.y1);
        (dxdy, x_ref)
    };
    let mine: Vec<usize> = (0..segs.len())
        .filter(|&i| segs[i].1 == Verdict::Kept(side))
        .collect();
    if mine.is_empty() {
        return None;
    }
    let slopes: Vec<f64> = mine.iter().map(|&i| params(&segs[i].0).0).collect();
    let crossings: Vec<f64> = mine.iter().map(|&i| params(&segs[i].0).1).collect();
    let (slope_lo, slope_hi) = fences(&slopes, iqr_k, MIN_SLOPE_IQR);
    let (x_lo, x_hi) = fences(&crossings, iqr_k, MIN_CROSSING_IQR * y_ref.max(1.0));
    let (mut sw, mut s_slope, mut s_x) = (0.0, 0.0, 0.0);
    for &i in &mine {
        let (dxdy, x_ref) = params(&segs[i].0);
        if !(slope_lo..=slope_hi).contains(&dxdy) || !(x_lo..=x_hi).contains(&x_ref) {
            segs[i].1 = Verdict::Outlier(side);
            continue;
        }
        let wgt = segs[i].0.length();
        sw += wgt;
        s_slope += wgt * dxdy;
        s_x += wgt * x_ref;
    }
    (sw > 0.0).then(|| {
        let dxdy = s_slope / sw;
        Line {
            x0: s_x / sw - dxdy * y_ref,
            dxdy,
        }
    })
}

/// Floors under the interquartile ranges. When most segments are the two edges of one painted
/// line they agree almost exactly, the IQR collapses towards 0, and the rule would fence out a
/// piece of the same line measured a hair differently. 0.05 in `dxdy` is about 2° at a typical
/// lean; the crossing floor is a fraction of the reference row (≈ 7 px at 720p).
const MIN_SLOPE_IQR: f64 = 0.05;
const MIN_CROSSING_IQR: f64 = 0.01;

/// The interquartile fences `[Q1 − k·IQR, Q3 + k·IQR]` (quartiles by linear interpolation, the
/// IQR at least `min_iqr`). With fewer than 4 values the quartiles say little, so nothing is
/// fenced out.
pub fn fences(values: &[f64], k: f64, min_iqr: f64) -> (f64, f64) {
    if values.len() < 4 {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let (q1, q3) = (quantile_sorted(&v, 0.25), quantile_sorted(&v, 0.75));
    let iqr = (q3 - q1).max(min_iqr);
    (q1 - k * iqr, q3 + k * iqr)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(x1: f64, y1: f64, x2: f64, y2: f64) -> Segment {
        Segment { x1, y1, x2, y2 }
    }

    #[test]
    fn fences_follow_the_quartiles() {
        let (lo, hi) = fences(&[1.0, 2.0, 3.0, 4.0, 5.0], 1.5, 0.0);
        // Q1 = 2, Q3 = 4, IQR = 2.
        assert_eq!((lo, hi), (-1.0, 7.0));
        assert_eq!(fences(&[1.0, 100.0], 1.5, 0.0).0, f64::NEG_INFINITY);
        // Identical values: the floor keeps a near-identical one in.
        let (lo, hi) = fences(&[3.0; 6], 1.5, 0.1);
        assert!(lo < 2.9 && hi > 3.1);
    }

    #[test]
    fn sides_by_lean_and_position_and_an_outlier_is_fenced_out() {
        // Four pieces of a left line x = 600 - 0.8·(y - 400), a stray left-leaning one at
        // another angle (a crack), one right line, one flat shadow edge.
        let left = |y1: f64, y2: f64| {
            seg(
                600.0 - 0.8 * (y1 - 400.0),
                y1,
                600.0 - 0.8 * (y2 - 400.0),
                y2,
            )
        };
        let segs = [
            left(450.0, 500.0),
            left(520.0, 560.0),
            left(580.0, 640.0),
            left(650.0, 700.0),
            seg(560.0, 500.0, 500.0, 700.0), // dxdy -0.3: a crack leaning less
            seg(700.0, 450.0, 900.0, 700.0),
            seg(100.0, 600.0, 500.0, 610.0),
        ];
        let s = fit_sides(&segs, 640.0, 700.0, 20.0, 80.0, 1.5);
        let l = s.left.unwrap();
        assert!(
            (l.dxdy + 0.8).abs() < 1e-9 && (l.x_at(400.0) - 600.0).abs() < 1e-6,
            "{l:?}"
        );
        assert_eq!(s.segments[4].1, Verdict::Outlier(Side::Left));
        assert_eq!(s.segments[5].1, Verdict::Kept(Side::Right));
        assert_eq!(s.segments[6].1, Verdict::Lean);
        let r = s.right.unwrap();
        let (vx, vy) = l.intersection(&r).unwrap();
        assert!((l.x_at(vy) - vx).abs() < 1e-9 && (r.x_at(vy) - vx).abs() < 1e-9);
    }
}
