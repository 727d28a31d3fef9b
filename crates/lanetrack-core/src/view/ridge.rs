//! The lane's direction at the car in one frame, from its two painted lines traced row by row.
//!
//! On flat ground a lane line is close to a parabola in distance, `x(z) = x0 + θ·z + κ·z²/2`.
//! Seen by a camera whose horizon is row `vy`, the row `t = y − vy` below the horizon is at
//! distance `∝ 1/t`, so the line's column is `u(t) = A + B·t + C/t`: `B` is the line's offset
//! from the car, `C` the bend (the same for both lines), and `A = cx + f·θ` the column where the
//! lane's tangent at the car meets the horizon. `A` is what the bird's-eye view must be aligned
//! with: a view pointed elsewhere is sheared, every frame shows the lane at a steady angle to
//! the car, and the tracker, which knows that a driver keeps the car pointing along the lane,
//! turns that angle into a wrong curvature (measured: 14.6 px of 1600 px focal length, 0.009 rad,
//! more than doubled the radius on a 1 km bend). A straight line fitted to the whole of a bent
//! line points somewhere between the near and far tangents (the vanishing point a bend moves);
//! straight-line segments (the Hough detector's) of a wide near line also cross from one edge
//! of the paint to the other, which moves it further. Here each row's paint centre is found on
//! its own (a top-hat of the paint's expected width), and the model is fitted to them all.

use super::types::LumaSample;
use crate::markings::{top_hat, PAINT_SHARE_OF_LANE};
use crate::stats::{upper_median_in_place, MAD_TO_SIGMA};

/// One frame's lane at the car.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CarDirection {
    /// The column the lane's tangent at the car meets the horizon at (sample pixels).
    pub column: f64,
    /// The horizon row the two lines' fit puts the lane's vanishing point on.
    pub horizon: f64,
    /// The two lines' offsets `B` (sample pixels of column per row below the horizon).
    pub b: [f64; 2],
    /// The bend term: each line's column is `column + bend·100/t + b·t` at `t` rows below
    /// `horizon` (the `C` of the model, scaled as [`model`] scales it).
    pub bend: f64,
    /// RMS distance of the rows kept from the fitted lines, sample pixels.
    pub rms_px: f64,
}

impl CarDirection {
    /// Where the fitted line `side` (0 left, 1 right) is at sample row `y`: `None` for a side
    /// traced on too few rows to be fitted (its `b` is 0), or at or above the horizon.
    pub(super) fn column_at(&self, side: usize, y: f64) -> Option<f64> {
        let t = y - self.horizon;
        (self.b[side] != 0.0 && t >= 1.0)
            .then(|| self.column + self.bend * 100.0 / t + self.b[side] * t)
    }
}

/// Each row is searched this share of the lane's width either side of the frame's straight line
/// (its chord): the chord of a 150 m bend is within 7 % of the lane of it over the view.
const BAND_SHARE: f64 = 0.15;
/// A paint centre is this many levels brighter than the road on both sides of it.
const MIN_CONTRAST: f64 = 12.0;
/// The rows traced: from the near edge up to this share of the way to the horizon (the view's
/// far edge is at 0.15; a little beyond it the paint is still a pixel wide).
const FAR_SHARE: f64 = 0.12;
/// Rows wanted per line, and a line needs this many to count.
const MIN_ROWS: usize = 12;
/// Rows further from the fit than this many robust deviations (and 1 px) are dropped.
const REJECT_SIGMAS: f64 = 3.0;

/// Trace the two lines of `s` (left and right: straight lines `x = x0 + dxdy·y` through the
/// frame's vanishing point row `vy`, sample pixels) from row `near` up, and fit the bend model.
/// `None` when neither line shows enough rows, or the rows do not reach far enough apart in
/// distance to tell the direction at the car from the bend.
pub(super) fn car_direction(
    s: &LumaSample,
    chords: [(f64, f64); 2],
    vy: f64,
    near: f64,
) -> Option<CarDirection> {
    let (w, h) = (s.width, s.height);
    let lane_at = |y: f64| {
        let x = |(x0, dxdy): (f64, f64)| x0 + dxdy * y;
        x(chords[1]) - x(chords[0])
    };
    let top = vy + FAR_SHARE * (near - vy);
    let (first, last) = (
        top.ceil().max(0.0) as usize,
        (near.floor() as usize).min(h - 1),
    );
    if first >= last || lane_at(near) <= 0.0 {
        return None;
    }
    let mut points: Vec<(usize, f64, f64)> = Vec::new();
    let mut prefix = vec![0u32; w + 1];
    for y in first..=last {
        let row = &s.y[y * w..(y + 1) * w];
        for (i, &v) in row.iter().enumerate() {
            prefix[i + 1] = prefix[i] + u32::from(v);
        }
        let lane = lane_at(y as f64);
        let paint = (PAINT_SHARE_OF_LANE * lane).max(1.0);
        for (side, &(x0, dxdy)) in chords.iter().enumerate() {
            let centre = x0 + dxdy * y as f64;
            if let Some(x) = paint_centre(&prefix, centre, BAND_SHARE * lane, paint) {
                points.push((side, y as f64, x));
            }
        }
    }
    fit(&mut points, vy, near)
}

/// The paint centre nearest the top-hat's peak within `band` of `centre`: the column whose
/// mean over the paint's width `paint` most exceeds the brighter of the means one paint width
/// beyond either edge, sub-pixel by a parabola through the peak. `prefix[i]` is the sum of the
/// row's first `i` values.
fn paint_centre(prefix: &[u32], centre: f64, band: f64, paint: f64) -> Option<f64> {
    let w = prefix.len() - 1;
    let half = (paint / 2.0).round().max(1.0) as usize;
    let gap = 2 * half;
    let reach = half + gap + half;
    let response = |x: usize| top_hat(prefix, x, half, gap);
    // The band, where the top-hat's sides are inside the row. A peak at either end is the
    // slope of something beyond it (or a line cut off by the picture's edge), not a centre.
    let lo = (centre - band).floor().max(reach as f64) as usize;
    let hi = ((centre + band).ceil()).min(w.saturating_sub(reach + 1) as f64);
    if hi < lo as f64 + 2.0 {
        return None;
    }
    let hi = hi as usize;
    let (x, r) = (lo..=hi)
        .map(|x| (x, response(x)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if r < MIN_CONTRAST || x == lo || x == hi {
        return None;
    }
    let (r0, r2) = (response(x - 1), response(x + 1));
    let d = r0 - 2.0 * r + r2;
    let offset = if d < -1e-9 {
        (0.5 * (r0 - r2) / d).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    Some(x as f64 + offset)
}

/// The model fitted to `(side, row, column)`, its horizon row searched near `vy` (the pair of
/// straight lines' crossing: a few rows off, and a horizon `δ` rows off moves each line's `A`
/// by `B·δ`, the two lines' opposite ways); then again without the rows far from that fit (a
/// crack, a car's edge, the next dash's neighbour in a gap).
fn fit(points: &mut Vec<(usize, f64, f64)>, vy: f64, near: f64) -> Option<CarDirection> {
    let reach = HORIZON_SEARCH * (near - vy);
    let mut horizon = vy;
    for pass in 0..2 {
        let counts = [0, 1].map(|side| points.iter().filter(|p| p.0 == side).count());
        if counts.iter().all(|&n| n < MIN_ROWS) {
            return None;
        }
        // Only two lines fix the horizon (where their columns meet); one keeps the pair's.
        if counts.iter().all(|&n| n >= MIN_ROWS) {
            horizon = best_horizon(points, counts, vy - reach, (vy + reach).min(near - 1.0));
        }
        let p = solve(points, counts, horizon)?;
        let residual = |&(side, y, u): &(usize, f64, f64)| u - model(&p, side, y - horizon);
        if pass == 1 {
            let rms = (points.iter().map(|q| residual(q).powi(2)).sum::<f64>()
                / points.len() as f64)
                .sqrt();
            return Some(CarDirection {
                column: p[0],
                horizon,
                b: [p[2] / 100.0, p[3] / 100.0],
                bend: p[1],
                rms_px: rms,
            });
        }
        let mut abs: Vec<f64> = points.iter().map(|q| residual(q).abs()).collect();
        let mad = upper_median_in_place(&mut abs)?;
        let limit = (REJECT_SIGMAS * MAD_TO_SIGMA * mad).max(1.0);
        points.retain(|q| residual(q).abs() <= limit);
    }
    None
}

/// The horizon is searched this share of the near edge's distance below it either way.
const HORIZON_SEARCH: f64 = 0.05;

/// The horizon row in `lo..=hi` whose fit leaves the least squared residual (golden-section
/// search: the residual is smooth and has one minimum this close to the truth).
fn best_horizon(points: &[(usize, f64, f64)], counts: [usize; 2], lo: f64, hi: f64) -> f64 {
    let rss = |vy: f64| {
        solve(points, counts, vy).map_or(f64::INFINITY, |p| {
            points
                .iter()
                .map(|&(side, y, u)| (u - model(&p, side, y - vy)).powi(2))
                .sum()
        })
    };
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (rss(c), rss(d));
    // 0.618^20 of a few dozen rows: a hundredth of a row.
    for _ in 0..20 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - g * (b - a);
            fc = rss(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + g * (b - a);
            fd = rss(d);
        }
    }
    (a + b) / 2.0
}

/// `[A, C, B_left, B_right]`, with `t` and `1/t` scaled near 1 for a well-conditioned solve.
fn model(p: &[f64; 4], side: usize, t: f64) -> f64 {
    p[0] + p[1] * 100.0 / t + p[2 + side] * t / 100.0
}

/// The normal equations' solution; a side with too few rows is left out (its `B` is 0). `None`
/// when the rows cannot tell `A` from `C` (all at about one distance).
fn solve(points: &[(usize, f64, f64)], counts: [usize; 2], vy: f64) -> Option<[f64; 4]> {
    use nalgebra::{Matrix4, Vector4};
    let used = counts.map(|n| n >= MIN_ROWS);
    let mut n = Matrix4::<f64>::zeros();
    let mut r = Vector4::<f64>::zeros();
    for &(side, y, u) in points.iter().filter(|p| used[p.0]) {
        let t = y - vy;
        if t < 1.0 {
            return None;
        }
        let mut a = Vector4::zeros();
        a[0] = 1.0;
        a[1] = 100.0 / t;
        a[2 + side] = t / 100.0;
        n += a * a.transpose();
        r += a * u;
    }
    for (side, &on) in used.iter().enumerate() {
        if !on {
            n[(2 + side, 2 + side)] = 1.0;
        }
    }
    // A tiny pivot: rows at one distance only (the near rows' 1/t and t then move together).
    let inv = n.try_inverse()?;
    let p = inv * r;
    let spread = inv[(0, 0)] * n[(0, 0)];
    (p.iter().all(|v| v.is_finite()) && spread < 1e4).then(|| [p[0], p[1], p[2], p[3]])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dark 640x360 picture with two 1-lane-share-wide bright lines `u(t) = a + b·t + c/t`
    /// below the horizon row 100.
    fn picture(a: f64, b: [f64; 2], c: f64) -> LumaSample {
        let (w, h, vy) = (640usize, 360usize, 100.0);
        let mut y = vec![70u8; w * h];
        for row in 105..h {
            let t = row as f64 - vy;
            let lane = (b[1] - b[0]) * t;
            let half = (PAINT_SHARE_OF_LANE * lane / 2.0).max(0.6);
            for bs in b {
                let u = a + bs * t + c / t;
                for x in 0..w {
                    let d = (x as f64 - u).abs();
                    // Antialiased edges, as a camera's would be.
                    let cover = (half + 0.5 - d).clamp(0.0, 1.0);
                    let px = &mut y[row * w + x];
                    *px = (*px).max((70.0 + 130.0 * cover) as u8);
                }
            }
        }
        LumaSample {
            y,
            width: w,
            height: h,
            scale: 1.0,
            pts_s: 0.0,
        }
    }

    /// Each line's chord through its points at row `near` and 40 % of the way up from it to
    /// the horizon (row 100): what a straight-line fit to it gives, `(x0, dxdy)`.
    fn chords(a: f64, b: [f64; 2], c: f64, near: f64) -> [(f64, f64); 2] {
        let u = |bs: f64, t: f64| a + bs * t + c / t;
        let (tn, tm) = (near - 100.0, 0.4 * (near - 100.0));
        b.map(|bs| {
            let dxdy = (u(bs, tn) - u(bs, tm)) / (tn - tm);
            (u(bs, tn) - dxdy * near, dxdy)
        })
    }

    #[test]
    fn a_bend_leaves_the_direction_at_the_car() {
        // A left bend: the further rows point further left than the car's 320.
        let (a, b, c) = (320.0, [-1.2, 1.3], -600.0);
        let s = picture(a, b, c);
        let ch = chords(a, b, c, 340.0);
        let d = car_direction(&s, ch, 100.0, 340.0).unwrap();
        assert!((d.column - a).abs() < 0.5, "{d:?}");
        assert!(
            (d.b[0] - b[0]).abs() < 0.01 && (d.b[1] - b[1]).abs() < 0.01,
            "{d:?}"
        );
        // The fitted lines follow the bend up the picture (what the dashes are read along).
        for y in [120.0, 200.0, 330.0] {
            for (side, bs) in b.iter().enumerate() {
                let truth = a + bs * (y - 100.0) + c / (y - 100.0);
                let got = d.column_at(side, y).unwrap();
                assert!((got - truth).abs() < 0.5, "row {y}: {got:.2} vs {truth:.2}");
            }
        }
        // The chords meet well left of it: the vanishing point the bend moved.
        let (l, r) = (ch[0], ch[1]);
        let y = (r.0 - l.0) / (l.1 - r.1);
        assert!(
            l.0 + l.1 * y < a - 4.0,
            "chords meet at column {}",
            l.0 + l.1 * y
        );
    }

    #[test]
    fn a_straight_lane_points_at_its_vanishing_point_and_a_blank_one_at_nothing() {
        let (a, b) = (300.0, [-1.0, 1.1]);
        let s = picture(a, b, 0.0);
        let d = car_direction(&s, chords(a, b, 0.0, 340.0), 100.0, 340.0).unwrap();
        assert!((d.column - a).abs() < 0.3, "{d:?}");
        assert!(d.rms_px < 0.5, "{d:?}");
        let blank = LumaSample {
            y: vec![90; 640 * 360],
            ..s
        };
        assert_eq!(
            car_direction(&blank, chords(a, b, 0.0, 340.0), 100.0, 340.0),
            None
        );
    }
}
