//! Finding the bird's-eye warp of a new camera from one picture of a straight road
//! (`lanetrack calibrate-warp`): edges, a Hough transform for the two lane lines, their vanishing
//! point, and the trapezoid between them.
//!
//! Written by hand (not `imageproc::hough`) because we need a weighted, angle-restricted vote over
//! part of a luma plane, and the whole transform is a few dozen lines.

use super::config::WarpConfig;
use crate::frame::Yuv420;

/// Lane lines on a straight road lean between these angles from the horizontal.
const MIN_ANGLE_DEG: f64 = 20.0;
const MAX_ANGLE_DEG: f64 = 75.0;
/// Only the road: rows from this fraction of the height down to the bottom edge of the view.
const SEARCH_TOP: f64 = 0.62;
const SEARCH_BOTTOM: f64 = 0.95;
/// Gradient magnitude (Sobel on 8-bit luma) below which a pixel casts no vote.
const MIN_GRADIENT: i32 = 60;
/// How far the trapezoid's far edge is from the vanishing point, as a fraction of the distance
/// from the vanishing point down to the near edge. 0.15 puts it about 30 m ahead for a car-mounted
/// camera, like the Udacity default.
const FAR_EDGE_FRACTION: f64 = 0.15;

/// One straight line `x = x0 + dxdy * y` in frame pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameLine {
    pub x0: f64,
    pub dxdy: f64,
    /// Hough votes it collected (gradient-weighted).
    pub votes: f64,
}

impl FrameLine {
    pub fn x_at(&self, y: f64) -> f64 {
        self.x0 + self.dxdy * y
    }
}

/// What `calibrate-warp` found.
#[derive(Clone, Debug, PartialEq)]
pub struct WarpEstimate {
    pub left: FrameLine,
    pub right: FrameLine,
    /// Where the two lines meet (frame pixels).
    pub vanishing_point: (f64, f64),
    /// The warp with the new source trapezoid (other fields from `base`).
    pub warp: WarpConfig,
}

/// Why no warp could be found.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AutoWarpError {
    #[error("no {0} lane line found (is this a straight road with both lines visible?)")]
    NoLine(&'static str),
    #[error("the two lines do not meet above the road (vanishing point at row {0:.0})")]
    BadVanishingPoint(f64),
}

/// Find the two ego lane lines of an undistorted straight-road `frame` and the warp that makes
/// them parallel: its source points lie on the lines at the far and near edges.
///
/// # Errors
/// [`AutoWarpError`] when a line is missing or the geometry is implausible.
pub fn estimate_warp(frame: &Yuv420, base: &WarpConfig) -> Result<WarpEstimate, AutoWarpError> {
    let (w, h) = (frame.width, frame.height);
    let lines = hough_lines(&frame.y, w, h);
    let centre = w as f64 / 2.0;
    let bottom = SEARCH_BOTTOM * h as f64;
    // The ego lines: the strongest line of each lean whose bottom end is on its side of centre.
    let pick = |left: bool| {
        lines
            .iter()
            .filter(|l| {
                if left {
                    l.dxdy < 0.0 && l.x_at(bottom) < centre
                } else {
                    l.dxdy > 0.0 && l.x_at(bottom) > centre
                }
            })
            .max_by(|a, b| a.votes.total_cmp(&b.votes))
            .copied()
    };
    let left = pick(true).ok_or(AutoWarpError::NoLine("left"))?;
    let right = pick(false).ok_or(AutoWarpError::NoLine("right"))?;
    // x0l + al*y = x0r + ar*y
    let vy = (right.x0 - left.x0) / (left.dxdy - right.dxdy);
    let vx = left.x_at(vy);
    // The lines must meet well above the near edge: a vanishing point low in the picture means
    // the "lines" found were something else (or the road is not straight).
    if !(vy.is_finite() && vy > 0.0 && vy < bottom - 0.15 * h as f64) {
        return Err(AutoWarpError::BadVanishingPoint(vy));
    }
    let top = vy + FAR_EDGE_FRACTION * (bottom - vy);
    let (fw, fh) = (w as f64, h as f64);
    let pt = |l: &FrameLine, y: f64| [l.x_at(y) / fw, y / fh];
    let mut warp = base.clone();
    warp.src = [
        pt(&left, top),
        pt(&right, top),
        pt(&right, bottom),
        pt(&left, bottom),
    ];
    Ok(WarpEstimate {
        left,
        right,
        vanishing_point: (vx, vy),
        warp,
    })
}

/// Gradient-weighted Hough transform over the road rows; returns the local maxima as lines.
fn hough_lines(y: &[u8], w: usize, h: usize) -> Vec<FrameLine> {
    const THETA_STEPS: usize = 180; // 0.5 degree
    const RHO_STEP: f64 = 2.0;
    let diag = ((w * w + h * h) as f64).sqrt();
    let n_rho = (2.0 * diag / RHO_STEP) as usize + 1;
    // theta is the angle of the line's normal; lines leaning MIN..MAX from horizontal have
    // normals at 90 ± (90 - angle) degrees... keep the two bands.
    let thetas: Vec<(f64, f64, f64)> = (0..THETA_STEPS)
        .map(|i| (i as f64 + 0.5) * std::f64::consts::PI / THETA_STEPS as f64)
        .filter(|t| {
            let lean = (90.0 - (t.to_degrees() - 90.0).abs()).abs();
            // lean = angle of the line from the horizontal
            let lean = 90.0 - lean;
            (MIN_ANGLE_DEG..=MAX_ANGLE_DEG).contains(&lean)
        })
        .map(|t| (t, t.cos(), t.sin()))
        .collect();
    let mut acc = vec![0f32; thetas.len() * n_rho];
    let (y0, y1) = (
        (SEARCH_TOP * h as f64) as usize,
        ((SEARCH_BOTTOM * h as f64) as usize).min(h.saturating_sub(1)),
    );
    for row in y0.max(1)..y1 {
        for col in 1..w.saturating_sub(1) {
            let p = |dx: isize, dy: isize| {
                y[(row as isize + dy) as usize * w + (col as isize + dx) as usize] as i32
            };
            let gx = p(1, -1) + 2 * p(1, 0) + p(1, 1) - p(-1, -1) - 2 * p(-1, 0) - p(-1, 1);
            let gy = p(-1, 1) + 2 * p(0, 1) + p(1, 1) - p(-1, -1) - 2 * p(0, -1) - p(1, -1);
            let mag = gx.abs() + gy.abs();
            if mag < MIN_GRADIENT {
                continue;
            }
            // The edge's normal is the gradient; vote only near it (±3 steps), which both speeds
            // the transform and keeps textures from smearing votes over all angles.
            let normal = (gy as f64)
                .atan2(gx as f64)
                .rem_euclid(std::f64::consts::PI);
            for (ti, &(t, c, s)) in thetas.iter().enumerate() {
                if (t - normal).abs() > 3.0 * std::f64::consts::PI / THETA_STEPS as f64 {
                    continue;
                }
                let rho = col as f64 * c + row as f64 * s;
                let ri = ((rho + diag) / RHO_STEP) as usize;
                if ri < n_rho {
                    acc[ti * n_rho + ri] += mag as f32;
                }
            }
        }
    }
    // Local maxima (3x3 in theta x rho) above a fraction of the best.
    let best = acc.iter().copied().fold(0.0f32, f32::max);
    let mut out = Vec::new();
    if best <= 0.0 {
        return out;
    }
    for ti in 0..thetas.len() {
        for ri in 1..n_rho - 1 {
            let v = acc[ti * n_rho + ri];
            if v < 0.2 * best {
                continue;
            }
            let is_max = (ti.saturating_sub(1)..=(ti + 1).min(thetas.len() - 1))
                .all(|tj| (ri - 1..=ri + 1).all(|rj| acc[tj * n_rho + rj] <= v));
            if !is_max {
                continue;
            }
            let (_, c, s) = thetas[ti];
            if c.abs() < 1e-9 {
                continue;
            }
            let rho = ri as f64 * RHO_STEP - diag + RHO_STEP / 2.0;
            // x*c + y*s = rho  =>  x = rho/c - y*s/c
            out.push(FrameLine {
                x0: rho / c,
                dxdy: -s / c,
                votes: v as f64,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::ColorInfo;

    /// A dark frame with two bright lines meeting at (320, 200) of a 640x360 frame, in
    /// perspective: their width shrinks towards the vanishing point, so both edges of each
    /// painted line point at it, as on a real road.
    fn road() -> Yuv420 {
        let mut f = Yuv420::new(640, 360, ColorInfo::default());
        for row in 205..360 {
            let t = (row as f64 - 200.0) / 160.0;
            let half_width = 8.0 * t;
            for sign in [-1.0, 1.0] {
                let x = 320.0 + sign * t * 250.0;
                for c in 0..640 {
                    if (c as f64 - x).abs() <= half_width {
                        f.y[row * 640 + c] = 220;
                    }
                }
            }
        }
        f
    }

    #[test]
    fn finds_both_lines_and_their_vanishing_point() {
        let e = estimate_warp(&road(), &WarpConfig::default()).unwrap();
        let (vx, vy) = e.vanishing_point;
        assert!(
            (vx - 320.0).abs() < 6.0 && (vy - 200.0).abs() < 8.0,
            "vp ({vx}, {vy})"
        );
        assert!(e.left.dxdy < 0.0 && e.right.dxdy > 0.0);
        // Source points lie on the painted lines (on an edge of the paint, at worst: the
        // strongest Hough line is one of the two edges).
        let b = e.warp.src[3];
        let t = (b[1] * 360.0 - 200.0) / 160.0;
        let expect = 320.0 - t * 250.0;
        let half_width = 8.0 * t;
        assert!(
            (b[0] * 640.0 - expect).abs() <= half_width + 4.0,
            "{} vs {expect}",
            b[0] * 640.0
        );
    }

    #[test]
    fn a_blank_frame_has_no_lines() {
        let f = Yuv420::new(640, 360, ColorInfo::default());
        assert_eq!(
            estimate_warp(&f, &WarpConfig::default()).unwrap_err(),
            AutoWarpError::NoLine("left")
        );
    }
}
