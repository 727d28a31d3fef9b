//! Drawing a straight line (the straight-lane detector's) onto a frame: a thin quadrilateral
//! blended on all three planes.

use super::polygon::fill_yuv;
use crate::color::Yuv;
use crate::frame::Yuv420;
use crate::hough::Line;

/// Blend `line` between rows `y_top` and `y_bottom`, `half_width` pixels each side, in `c` at
/// opacity `alpha` (1/256ths).
pub fn draw_line(
    frame: &mut Yuv420,
    line: &Line,
    y_top: f64,
    y_bottom: f64,
    half_width: f64,
    c: Yuv,
    alpha: u32,
) {
    let quad = [
        (line.x_at(y_top) - half_width, y_top),
        (line.x_at(y_top) + half_width, y_top),
        (line.x_at(y_bottom) + half_width, y_bottom),
        (line.x_at(y_bottom) - half_width, y_bottom),
    ];
    if quad.iter().any(|p| !(p.0.is_finite() && p.1.is_finite())) {
        return;
    }
    fill_yuv(frame, &quad, c, alpha);
}

/// Like [`draw_line`], for a line that is straight in another picture than `frame`: its edges
/// are sampled along the rows and carried into `frame` by `map` (the lens model, from the
/// undistorted picture to the decoded one), so the drawn band bends as the line does there.
// Over 7 parameters: `draw_line`'s band (the line, its rows, width, colour, opacity) and the
// map, as a drawing primitive takes them, in imageproc's manner.
#[allow(clippy::too_many_arguments)]
pub fn draw_line_mapped(
    frame: &mut Yuv420,
    line: &Line,
    y_top: f64,
    y_bottom: f64,
    half_width: f64,
    c: Yuv,
    alpha: u32,
    map: impl Fn(f64, f64) -> (f64, f64),
) {
    // Segments short enough that a lens's bending stays under a pixel between samples.
    const SAMPLES: usize = 24;
    let row = |i: usize| y_top + (y_bottom - y_top) * i as f64 / (SAMPLES - 1) as f64;
    let mut pts = Vec::with_capacity(2 * SAMPLES);
    for i in 0..SAMPLES {
        let y = row(i);
        pts.push(map(line.x_at(y) - half_width, y));
    }
    for i in (0..SAMPLES).rev() {
        let y = row(i);
        pts.push(map(line.x_at(y) + half_width, y));
    }
    if pts.iter().any(|p| !(p.0.is_finite() && p.1.is_finite())) {
        return;
    }
    fill_yuv(frame, &pts, c, alpha);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::ColorInfo;

    #[test]
    fn a_line_is_drawn_where_it_runs_and_nowhere_else() {
        let mut f = Yuv420::new(64, 48, ColorInfo::default());
        let l = Line {
            x0: 10.0,
            dxdy: 0.5,
        };
        let white = Yuv {
            y: 235,
            u: 128,
            v: 128,
        };
        draw_line(&mut f, &l, 8.0, 40.0, 2.0, white, 256);
        assert_eq!(f.y[20 * 64 + 20], 235); // x = 10 + 0.5·20 = 20
        assert_eq!(f.y[20 * 64 + 30], 16);
        assert_eq!(f.y[4 * 64 + 12], 16); // above y_top
    }
}
