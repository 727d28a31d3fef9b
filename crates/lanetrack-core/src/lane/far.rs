//! Following each line past the far edge of the bird's-eye view, in the picture itself.
//!
//! The view ends a few tens of metres ahead, where its pixels grow too coarse to fit, but the
//! paint goes on towards the horizon, and on a winding road the parabola fitted near the car is a
//! poor guide there: on a 100 m bend it is a metre or more off 20 m past a 30 m view. The
//! picture still shows the line a few pixels wide. So each line is followed up the picture, row
//! by row, from where its fit meets the far edge: at each row the clearest ridge (a stripe
//! brighter than both its sides, the paint test of `lane::stripe` in picture form) near where
//! the rows below say it goes, accepted only if it is about as clear as the line was inside the
//! view. A gap longer than a dash gap, a line turning too flat to follow by rows, or the edge of
//! the picture ends it.
//!
//! Only the report's points beyond the far edge come from here; the fits, the track and every
//! figure in metres are the view's.

use super::warp::{BirdsEyeWarp, Target, FAR_EXTENSION};
use crate::frame::Planes;
use crate::markings::{self, PAINT_WIDTH_M};

/// How far past the far edge, as ground distance, the band reaches into the view: the rows whose
/// ridges say how clear the line is (a dash period and some, so a dashed line shows at least once).
const REFERENCE_M: f64 = 13.0;
/// A ridge is accepted when at least this share of the line's contrast inside the view...
const KEEP_SHARE: f64 = 0.3;
/// ...or, as the line fades with distance, this share of the last rows' ridges...
const FADE_SHARE: f64 = 0.6;
/// ...and at least this many luma levels above both sides (the picture's noise floor).
const MIN_RIDGE: f64 = 6.0;
/// Ground distance without an accepted row after which the line is given up: a 9 m dash gap
/// and some.
const MAX_GAP_M: f64 = 10.0;
/// Horizontal pixels per picture row past which a line is too flat to follow by rows.
const MAX_SLOPE: f64 = 12.0;
/// Where the paint is narrower than this (picture pixels per metre across), the line is a
/// pixel wide or less and its ridge is lost in the road's texture.
const MIN_PX_PER_M: f64 = 8.0;
/// A painted line's typical width.
/// How far from its prediction, across the road, a row's ridge may be.
const WINDOW_M: f64 = 0.4;

/// The ground's scale on the picture rows past (and just inside) the view's far edge, fixed per
/// video.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FarGeometry {
    /// First picture row of the band.
    top: usize,
    /// Per band row (from `top` down): picture pixels per metre across the road.
    px_per_m: Vec<f64>,
    /// Per band row: metres of road along it.
    m_per_row: Vec<f64>,
}

/// The decoded luma of the band's rows, copied per frame (the decoded picture is released
/// before the in-order stage, which follows the lines).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FarBand {
    pub y: Vec<u8>,
    pub width: usize,
    /// First picture row held.
    pub top: usize,
}

impl FarGeometry {
    /// Measure the band on the road straight ahead of the view's middle column, from
    /// [`FAR_EXTENSION`] view lengths past the far edge (where the report stops) to
    /// `REFERENCE_M` inside it. Empty (nothing is followed) when the view is too short to
    /// hold that reference, or the map folds over.
    /// `xm`, `ym`: the view's metres per pixel across and along.
    pub fn new(warp: &BirdsEyeWarp, xm: f64, ym: f64) -> Self {
        const STEPS_PER_PX: f64 = 2.0;
        let h = (warp.height - 1) as f64;
        let cx = warp.width as f64 / 2.0;
        let reference = (REFERENCE_M / ym).min(h);
        let far = -FAR_EXTENSION * h;
        let steps = ((reference - far) * STEPS_PER_PX).ceil() as usize;
        // (picture row, bird's-eye row, picture pixels per bird's-eye pixel across), far to near.
        let mut samples: Vec<(f64, f64, f64)> = Vec::with_capacity(steps + 1);
        for i in 0..=steps {
            let by = far + (reference - far) * i as f64 / steps as f64;
            let (Some(p), Some(q)) = (
                warp.ground_point(Target::Decoded, cx, by),
                warp.ground_point(Target::Decoded, cx + 1.0, by),
            ) else {
                continue;
            };
            if samples.last().is_some_and(|s| p.1 <= s.0) {
                // Rows must increase towards the car; a fold (past the horizon) starts over.
                samples.clear();
            }
            samples.push((p.1, by, (q.0 - p.0).hypot(q.1 - p.1)));
        }
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
            return FarGeometry::default();
        };
        let top = first.0.ceil().max(0.0) as usize;
        let bottom = (last.0.floor().min((warp.frame_height - 1) as f64)).max(0.0) as usize;
        let mut geo = FarGeometry {
            top,
            ..Default::default()
        };
        let mut j = 0;
        for row in top..=bottom {
            let r = row as f64;
            while j + 2 < samples.len() && samples[j + 1].0 < r {
                j += 1;
            }
            let (a, b) = (samples[j], samples[(j + 1).min(samples.len() - 1)]);
            let dr = b.0 - a.0;
            if dr <= 0.0 {
                break;
            }
            let t = ((r - a.0) / dr).clamp(0.0, 1.0);
            let across = a.2 + t * (b.2 - a.2);
            geo.px_per_m.push(across / xm);
            geo.m_per_row.push((b.1 - a.1) / dr * ym);
        }
        geo
    }

    /// Picture rows `top..top + len` the band holds.
    pub fn rows(&self) -> std::ops::Range<usize> {
        self.top..self.top + self.px_per_m.len()
    }

    /// Copy the band's rows of `frame`'s luma into `band`.
    pub fn copy_band(&self, frame: &Planes<'_>, band: &mut FarBand) {
        let (y, stride) = frame.y();
        let width = frame.width();
        let rows = self.rows();
        let rows = rows.start.min(frame.height())..rows.end.min(frame.height());
        band.width = width;
        band.top = rows.start;
        band.y.clear();
        for r in rows {
            band.y.extend_from_slice(&y[r * stride..][..width]);
        }
    }

    /// Follow one line up the picture from the view's far edge.
    ///
    /// `inside` is the line's fit in the picture on the band's rows inside the view, from the
    /// far edge towards the car: `(row, x)`, row increasing by one. Returns the accepted points
    /// past the edge, `(row, x)`, from the edge upwards; empty when the line is not clear enough
    /// inside the view to know it again, or nothing past the edge is.
    pub fn follow(&self, band: &FarBand, inside: &[(usize, f64)]) -> Followed {
        let mut out = Followed::default();
        let Some(&(edge, x_edge)) = inside.first() else {
            return out;
        };
        let row_of = |r: usize| -> Option<&[u8]> {
            let i = r.checked_sub(band.top)?;
            band.y.get(i * band.width..(i + 1) * band.width)
        };
        let scale = |r: usize| r.checked_sub(self.top).and_then(|i| self.px_per_m.get(i));
        // How clear the line is inside the view: the upper quartile of its rows' ridges (a
        // dashed line shows on a share of them only).
        let mut seen: Vec<f64> = inside
            .windows(2)
            .filter_map(|w| {
                let ((r, x), (_, x1)) = (w[0], w[1]);
                let (line, &s) = (row_of(r)?, scale(r)?);
                let half = ((PAINT_WIDTH_M * s + (x1 - x).abs()) / 2.0).floor() as i64;
                best_ridge(line, x, 3.0, half).map(|(_, v)| v)
            })
            .collect();
        if seen.len() < 4 {
            return out;
        }
        seen.sort_by(f64::total_cmp);
        let clear = seen[seen.len() * 9 / 10];
        let floor = (KEEP_SHARE * clear).max(MIN_RIDGE);
        if clear < floor {
            return out;
        }
        // Pixels per row upwards, from the fit's last rows inside the view.
        let mut slope = match inside.get(4) {
            Some(&(r4, x4)) => (x_edge - x4) / (r4 - edge) as f64,
            None => 0.0,
        };
        let (mut last_row, mut last_x) = (edge, x_edge);
        let mut gap_m = 0.0;
        let mut recent = clear;
        let mut row = edge;
        while row > self.top.max(band.top) {
            row -= 1;
            let (Some(line), Some(&s), Some(&m)) =
                (row_of(row), scale(row), self.m_per_row.get(row - self.top))
            else {
                break;
            };
            if s < MIN_PX_PER_M || slope.abs() > MAX_SLOPE {
                break;
            }
            let since = (last_row - row) as f64;
            let predicted = last_x + slope * since;
            let window = 2.0 + WINDOW_M * s + since;
            // A slanting stripe crosses a row over its width plus its slope.
            let half = ((PAINT_WIDTH_M * s + slope.abs()) / 2.0).floor() as i64;
            match best_ridge(line, predicted, window, half) {
                Some((x, v)) if v >= floor.min(FADE_SHARE * recent).max(MIN_RIDGE) => {
                    recent += 0.3 * (v - recent);
                    let step = (x - last_x) / since;
                    slope += 0.6 * (step - slope);
                    (last_row, last_x, gap_m) = (row, x, 0.0);
                    out.coast_rows = 0;
                    out.points.push((row, x));
                }
                _ => {
                    gap_m += m;
                    if gap_m > MAX_GAP_M {
                        break;
                    }
                    out.coast_rows = last_row - row;
                }
            }
        }
        out.slope = slope;
        out
    }
}

/// Where a line was followed to past the far edge.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Followed {
    /// Accepted points, `(row, x)`, from the edge upwards.
    pub points: Vec<(usize, f64)>,
    /// Rows past the last point that were searched within a dash gap's length without a ridge
    /// ending the line: it is carried on over them at `slope` pixels per row.
    pub coast_rows: usize,
    pub slope: f64,
}

/// The column within `window` of `x` whose ridge is strongest, and its strength: the mean of the
/// `2·half + 1` pixels around it less the brighter of the two pixels one step beyond them on
/// either side. A stripe narrower than that core scores the same over a run of columns; the run's
/// middle is taken. `None` when the window is off the row.
fn best_ridge(line: &[u8], x: f64, window: f64, half: i64) -> Option<(f64, f64)> {
    /// Levels below the best that still count as the same ridge.
    const TIE: f64 = 1.0;
    let n = line.len() as i64;
    // One pixel of blur between the stripe and the road beside it.
    let side = half + 2;
    let lo = ((x - window).round() as i64).max(side);
    let hi = ((x + window).round() as i64).min(n - 1 - side);
    if lo > hi {
        return None;
    }
    let ridge = |c: i64| markings::ridge(line, c, half, side);
    let (mut best_c, mut best) = (lo, f64::NEG_INFINITY);
    for c in lo..=hi {
        let v = ridge(c);
        if v > best {
            (best_c, best) = (c, v);
        }
    }
    let (mut a, mut b) = (best_c, best_c);
    while a > lo && ridge(a - 1) >= best - TIE {
        a -= 1;
    }
    while b < hi && ridge(b + 1) >= best - TIE {
        b += 1;
    }
    Some(((a + b) as f64 / 2.0, best))
}

/// The line `fit` at the picture rows `rows` of the decoded frame (TuSimple layout, `-2` where
/// absent): the fit's own points inside the view and towards the car; past the far edge the
/// points the line was followed to ([`FarGeometry::follow`]), and beyond the last of them the
/// fit's extrapolation moved sideways to meet it (the shape of the bend as the view saw it, from
/// where the line was last seen). Where the line could not be followed at all, the fit's
/// extrapolation as it is.
pub fn line_points(
    warp: &BirdsEyeWarp,
    geo: &FarGeometry,
    band: &FarBand,
    fit: &[f64; 3],
    rows: &[u32],
) -> Vec<f64> {
    // One polyline of the fit, read at the report's rows, the band's and the followed end's.
    let curve = warp.curve(Target::Decoded, fit);
    let mut xs = curve.at_rows(rows);
    let Some((_, edge)) = warp.ground_point(Target::Decoded, fit[2], 0.0) else {
        return xs;
    };
    let first = edge.ceil().max(0.0) as usize;
    let inside: Vec<(usize, f64)> = (first..geo.rows().end)
        .map(|r| (r, curve.x_at(r as u32)))
        .take_while(|&(_, x)| x >= 0.0)
        .collect();
    let followed = geo.follow(band, &inside);
    let (Some(&(edge_row, edge_x)), Some(&(last_row, last_x))) =
        (inside.first(), followed.points.last())
    else {
        return xs;
    };
    // Where the followed line ends: its last point, carried on over a dash gap.
    let reach = last_row - followed.coast_rows;
    let reach_x = last_x + followed.slope * followed.coast_rows as f64;
    let shift = match curve.x_at(reach as u32) {
        x if x >= 0.0 => Some(reach_x - x),
        _ => None,
    };
    // From the edge upwards (rows decreasing): the edge point, each accepted row, the end.
    let path: Vec<(f64, f64)> = std::iter::once((edge_row, edge_x))
        .chain(followed.points.iter().copied())
        .map(|(r, x)| (r as f64, x))
        .chain((followed.coast_rows > 0).then_some((reach as f64, reach_x)))
        .collect();
    let in_frame = |x: f64| x >= 0.0 && x <= (warp.frame_width - 1) as f64;
    for (x, &row) in xs.iter_mut().zip(rows) {
        let r = row as f64;
        if row as usize >= first {
            continue;
        }
        let moved = if (row as usize) < reach {
            shift.filter(|_| *x >= 0.0).map(|d| *x + d)
        } else {
            path.windows(2)
                .find(|w| w[1].0 <= r && r <= w[0].0)
                .map(|w| w[0].1 + (w[0].0 - r) / (w[0].0 - w[1].0) * (w[1].1 - w[0].1))
        };
        *x = match moved {
            Some(v) if in_frame(v) => (v * 100.0).round() / 100.0,
            _ => -2.0,
        };
    }
    xs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A band of `rows` rows from picture row 100, 640 wide, road grey with a little texture,
    /// and the ground's scale of a camera 1.35 m up with a 1000 px focal length, horizon at row
    /// 90 (so 10 rows up is 135 m away).
    fn scene(rows: usize, paint: impl Fn(usize, usize) -> Option<u8>) -> (FarGeometry, FarBand) {
        let (top, width, horizon, hf) = (100usize, 640usize, 90.0, 1.35 * 1000.0);
        let mut geo = FarGeometry {
            top,
            ..Default::default()
        };
        let mut band = FarBand {
            y: Vec::with_capacity(rows * width),
            width,
            top,
        };
        for r in top..top + rows {
            let d = hf / (r as f64 - horizon);
            geo.px_per_m.push(1000.0 / d);
            geo.m_per_row.push(d * d / hf);
            for c in 0..width {
                // Deterministic texture of ±3 levels.
                let tex = ((c * 7 + r * 13) % 7) as u8;
                band.y.push(paint(r, c).unwrap_or(90 + tex));
            }
        }
        (geo, band)
    }

    /// A line through column `x(row)`, `w` pixels wide.
    fn stripe(x: impl Fn(f64) -> f64, w: f64) -> impl Fn(usize, usize) -> Option<u8> {
        move |r, c| ((c as f64 - x(r as f64)).abs() <= w / 2.0).then_some(200)
    }

    /// The fit's points from `edge` down to the band's bottom, along `x`.
    fn inside(geo: &FarGeometry, edge: usize, x: impl Fn(f64) -> f64) -> Vec<(usize, f64)> {
        (edge..geo.rows().end).map(|r| (r, x(r as f64))).collect()
    }

    #[test]
    fn a_line_bending_away_is_followed_up_the_picture() {
        // A bend ahead: the line runs off to the left ever faster up the picture, 0.5 px a row
        // at the edge (row 160) and 4 px a row 25 rows further up.
        let x = |r: f64| 400.0 - 0.5 * (160.0 - r) - 0.07 * (160.0 - r).max(0.0).powi(2);
        let (geo, band) = scene(120, stripe(x, 3.0));
        // The fit inside the view knows only the straight part.
        let fit_inside = |r: f64| 400.0 - 0.5 * (160.0 - r);
        let got = geo.follow(&band, &inside(&geo, 160, fit_inside));
        let reach = got.points.last().expect("followed").0;
        assert!(reach <= 135, "followed to row {reach} only");
        for &(r, gx) in &got.points {
            let err = gx - x(r as f64);
            assert!(err.abs() <= 2.0, "row {r}: {gx} against {:.1}", x(r as f64));
        }
        // Where the fit's straight extrapolation is more than 20 px off, the followed line is
        // not.
        assert!((fit_inside(135.0) - x(135.0)).abs() > 20.0);
    }

    #[test]
    fn a_dashed_line_is_followed_across_its_gaps() {
        let x = |r: f64| 300.0 + 1.5 * (160.0 - r);
        // Dashes: 3 m of paint in every 12 m of road, by the row's distance.
        let dash = |r: usize| ((1350.0 / (r as f64 - 90.0)) % 12.0) < 3.0;
        let (geo, band) = scene(120, |r, c| stripe(x, 3.0)(r, c).filter(|_| dash(r)));
        let got = geo.follow(&band, &inside(&geo, 160, x));
        let reach = got.points.last().expect("followed").0;
        assert!(reach < 125, "followed to row {reach} only");
        assert!(got
            .points
            .iter()
            .all(|&(r, gx)| (gx - x(r as f64)).abs() <= 2.0));
    }

    #[test]
    fn road_with_no_line_or_a_one_sided_edge_gives_nothing() {
        let x = |r: f64| 320.0 + 0.8 * (160.0 - r);
        let (geo, band) = scene(120, |_, _| None);
        assert!(geo.follow(&band, &inside(&geo, 160, x)).points.is_empty());
        // The edge of a bright verge: brighter on one side only.
        let (geo, band) = scene(120, |r, c| (c as f64 > x(r as f64)).then_some(170));
        assert!(geo.follow(&band, &inside(&geo, 160, x)).points.is_empty());
    }
}

#[cfg(test)]
mod band_tests {
    use super::*;
    use crate::lane::{birdseye_view, LaneConfig};

    #[test]
    fn the_band_is_the_rows_around_the_far_edge_only() {
        let cfg = LaneConfig::default();
        let camera = crate::synth::udacity_camera();
        let (warp, scale) = birdseye_view(&cfg, 1280, 720, Some(&camera)).unwrap();
        let geo = FarGeometry::new(&warp, scale.xm, scale.ym);
        let rows = geo.rows();
        // It holds the far edge, with rows on both sides of it, and under a tenth of the picture
        // (it is copied for every frame in flight).
        let (_, edge) = warp
            .ground_point(Target::Decoded, cfg.warp.width as f64 / 2.0, 0.0)
            .unwrap();
        let edge = edge.round() as usize;
        assert!(
            rows.start + 10 < edge && edge + 10 < rows.end,
            "{rows:?}, edge {edge}"
        );
        assert!(rows.len() < 72, "{rows:?}");
    }
}
