//! What a bend does to a frame's vanishing point, from its straight-line segments. A lane line
//! `x(z) = x0 + θ·z + κ·z²/2` on the ground, seen as a straight piece around distance `z`,
//! points at the column `cx + f·(θ + κ·z)`: on a bend the pieces further away point further
//! round it, and a line fitted to all of them points somewhere in between. Without a
//! correction a clip's bends move its median vanishing point (a stretch of left bends puts it
//! left), and the view found would depend on which stretch was sampled. The two pieces of a
//! line, above and below the middle of the searched rows, give the column at two distances;
//! extrapolated to distance 0 it is the direction of the lane at the car, which is what the
//! view must be aligned with.

use crate::hough::lines::{Line, Verdict};
use crate::hough::pht::Segment;
use crate::track::Side;

/// How far right of the bend-free vanishing point the line pair's one is, at the pair's
/// horizon row `vy` (segment pixels): per line whose pieces show on both sides of `split_row`,
/// the whole line's column at the horizon minus the two pieces' columns extrapolated to
/// distance 0 (distance taken as `1 / (row - vy)`, at each piece's length-weighted mean row);
/// the mean over the lines that have both pieces. `None` when neither has (a dashed line
/// between dashes, say).
pub(super) fn bend_bias_px(
    segments: &[(Segment, Verdict)],
    split_row: f64,
    vy: f64,
    lines: [&Line; 2],
) -> Option<f64> {
    // The length-weighted line of one side's pieces above or below the split, and their mean
    // row.
    let piece = |side: Side, near: bool| -> Option<(Line, f64)> {
        let (mut w, mut slope, mut x, mut row) = (0.0, 0.0, 0.0, 0.0);
        for (s, v) in segments {
            let mid = (s.y1 + s.y2) / 2.0;
            if *v != Verdict::Kept(side) || (mid >= split_row) != near || s.y2 == s.y1 {
                continue;
            }
            let dxdy = (s.x2 - s.x1) / (s.y2 - s.y1);
            let len = s.length();
            w += len;
            slope += len * dxdy;
            x += len * (s.x1 + dxdy * (split_row - s.y1));
            row += len * mid;
        }
        (w > 0.0).then(|| {
            let dxdy = slope / w;
            let line = Line {
                x0: x / w - dxdy * split_row,
                dxdy,
            };
            (line, row / w)
        })
    };
    let mut sum = 0.0;
    let mut n = 0;
    for (side, line) in [Side::Left, Side::Right].into_iter().zip(lines) {
        let (Some((near, rn)), Some((far, rf))) = (piece(side, true), piece(side, false)) else {
            continue;
        };
        // Distances in units of camera height times focal length: only their ratio matters.
        let (zn, zf) = (1.0 / (rn - vy), 1.0 / (rf - vy));
        if !(zn > 0.0 && zf > zn && zn.is_finite() && zf.is_finite()) {
            continue;
        }
        let (un, uf) = (near.x_at(vy), far.x_at(vy));
        let u0 = un - (uf - un) * zn / (zf - zn);
        let bias = line.x_at(vy) - u0;
        if bias.is_finite() {
            sum += bias;
            n += 1;
        }
    }
    (n > 0).then(|| sum / f64::from(n))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The segments of a left and a right line whose columns at the horizon row `vy` are
    /// `u(row)` (a bend: the column the piece through `row` points at), pieces 20 rows long.
    fn pieces(vy: f64, u: impl Fn(f64) -> f64) -> (Vec<(Segment, Verdict)>, [Line; 2]) {
        let mut segs = Vec::new();
        for (side, sign) in [(Side::Left, -1.0), (Side::Right, 1.0)] {
            for a in [140.0, 170.0, 200.0, 230.0, 260.0, 290.0, 320.0] {
                let b = a + 20.0;
                let mid = a + 10.0;
                // Through (u(mid), vy) and a lane edge 0.8 px per row off it at `mid`.
                let x_mid = u(mid) + sign * 0.8 * (mid - vy);
                let dxdy = (x_mid - u(mid)) / (mid - vy);
                let x = |y: f64| x_mid + dxdy * (y - mid);
                segs.push((
                    Segment {
                        x1: x(a),
                        y1: a,
                        x2: x(b),
                        y2: b,
                    },
                    Verdict::Kept(side),
                ));
            }
        }
        // The whole lines as the line finder would average them (here: through the pieces'
        // mean column at the horizon).
        let line = |sign: f64| {
            let u_mean = [150.0, 180.0, 210.0, 240.0, 270.0, 300.0, 330.0]
                .iter()
                .map(|&r| u(r))
                .sum::<f64>()
                / 7.0;
            Line {
                x0: u_mean - sign * 0.8 * vy,
                dxdy: sign * 0.8,
            }
        };
        (segs, [line(-1.0), line(1.0)])
    }

    #[test]
    fn straight_lines_have_no_bias_and_a_bend_is_taken_back_to_the_car() {
        let vy = 100.0;
        let (segs, [l, r]) = pieces(vy, |_| 320.0);
        let b = bend_bias_px(&segs, 245.0, vy, [&l, &r]).unwrap();
        assert!(b.abs() < 1e-6, "{b}");
        // A bend to the right: a piece at distance z (∝ 1 / (row - vy)) points at
        // 320 + 3000 / (row - vy); at the car (z = 0) at 320.
        let u = |row: f64| 320.0 + 3000.0 / (row - vy);
        let (segs, [l, r]) = pieces(vy, u);
        let b = bend_bias_px(&segs, 245.0, vy, [&l, &r]).unwrap();
        let truth = l.x_at(vy) - 320.0;
        assert!(truth > 15.0, "{truth}");
        assert!((b - truth).abs() < 0.15 * truth, "bias {b} vs {truth}");
        // A line with no far piece: unknown.
        let near_only: Vec<_> = segs
            .iter()
            .filter(|(s, _)| s.y1 >= 245.0)
            .copied()
            .collect();
        assert_eq!(bend_bias_px(&near_only, 245.0, vy, [&l, &r]), None);
    }
}
