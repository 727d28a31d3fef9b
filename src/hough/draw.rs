//! Drawing the two straight lines onto a frame: each a thin quadrilateral blended on all three
//! planes with [`crate::lane::draw::fill_polygon`].

use super::lines::Line;
use crate::color::Yuv;
use crate::frame::Yuv420;
use crate::lane::draw::fill_polygon;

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
    let (w, h) = (frame.width, frame.height);
    let (cw, ch) = (frame.chroma_width(), frame.chroma_height());
    fill_polygon(&mut frame.y, w, h, &quad, c.y, alpha);
    // Chroma sample (x, y) sits at luma (2x + 0.5, 2y + 0.5).
    let half = quad.map(|(x, y)| ((x - 0.5) / 2.0, (y - 0.5) / 2.0));
    fill_polygon(&mut frame.u, cw, ch, &half, c.u, alpha);
    fill_polygon(&mut frame.v, cw, ch, &half, c.v, alpha);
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
