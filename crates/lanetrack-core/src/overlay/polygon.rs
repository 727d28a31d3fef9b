//! Scan-filling polygons with alpha blending, on one plane or on all three planes of a 4:2:0
//! frame (chroma with halved coordinates).

use crate::color::Yuv;
use crate::frame::Yuv420;

/// Largest polygon [`fill_yuv`] fills: enough for the lane band's two sides of 24 vertices each
/// (`lane` checks at compile time that its band fits, so that this primitive need not import
/// its caller).
pub const MAX_VERTICES: usize = 48;
/// Intersections one scanline can have with a polygon of `MAX_VERTICES` edges.
const MAX_CROSSINGS: usize = MAX_VERTICES;

/// Blend `value` into `plane` (`w x h`) inside the polygon `pts` (even-odd rule; a pixel is in
/// when its centre is), with opacity `alpha` in 1/256ths.
pub fn fill_polygon(
    plane: &mut [u8],
    w: usize,
    h: usize,
    pts: &[(f64, f64)],
    value: u8,
    alpha: u32,
) {
    if pts.len() < 3 || w == 0 || h == 0 {
        return;
    }
    let alpha = alpha.min(256) as i32;
    let (mut ymin, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        ymin = ymin.min(p.1);
        ymax = ymax.max(p.1);
    }
    let r0 = ymin.ceil().max(0.0) as usize;
    let r1 = (ymax.floor().min(h as f64 - 1.0)).max(-1.0);
    if r1 < 0.0 {
        return;
    }
    let r1 = r1 as usize;
    let mut xs = [0f64; MAX_CROSSINGS];
    for r in r0..=r1 {
        let yc = r as f64;
        let mut n = 0;
        for i in 0..pts.len() {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            if (a.1 <= yc) != (b.1 <= yc) && n < MAX_CROSSINGS {
                xs[n] = a.0 + (yc - a.1) * (b.0 - a.0) / (b.1 - a.1);
                n += 1;
            }
        }
        let xs = &mut xs[..n];
        xs.sort_unstable_by(|a, b| a.total_cmp(b));
        let row = &mut plane[r * w..(r + 1) * w];
        for pair in xs.chunks_exact(2) {
            let c0 = pair[0].ceil().max(0.0);
            let c1 = pair[1].floor().min(w as f64 - 1.0);
            if c1 < c0 {
                continue;
            }
            for px in &mut row[c0 as usize..=c1 as usize] {
                let p = *px as i32;
                *px = (p + (((value as i32 - p) * alpha) >> 8)) as u8;
            }
        }
    }
}

/// Fill a frame-space polygon of at most [`MAX_VERTICES`] finite vertices (the rest are
/// ignored) on all three planes of `frame`.
pub fn fill_yuv(frame: &mut Yuv420, pts: &[(f64, f64)], c: Yuv, alpha: u32) {
    let pts = &pts[..pts.len().min(MAX_VERTICES)];
    let (w, h) = (frame.width, frame.height);
    let (cw, ch) = (frame.chroma_width(), frame.chroma_height());
    fill_polygon(&mut frame.y, w, h, pts, c.y, alpha);
    // Chroma sample (x, y) sits at luma (2x + 0.5, 2y + 0.5).
    let mut half = [(0.0, 0.0); MAX_VERTICES];
    for (h, &(x, y)) in half.iter_mut().zip(pts) {
        *h = ((x - 0.5) / 2.0, (y - 0.5) / 2.0);
    }
    let half = &half[..pts.len()];
    fill_polygon(&mut frame.u, cw, ch, half, c.u, alpha);
    fill_polygon(&mut frame.v, cw, ch, half, c.v, alpha);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_a_square_by_pixel_centres() {
        let mut p = vec![0u8; 36];
        fill_polygon(
            &mut p,
            6,
            6,
            &[(0.5, 0.5), (3.5, 0.5), (3.5, 3.5), (0.5, 3.5)],
            200,
            256,
        );
        let rows: Vec<String> = p
            .chunks(6)
            .map(|r| {
                r.iter()
                    .map(|&v| if v == 200 { '#' } else { '.' })
                    .collect()
            })
            .collect();
        assert_eq!(
            rows,
            ["......", ".###..", ".###..", ".###..", "......", "......"]
        );
    }

    #[test]
    fn half_alpha_blends_halfway() {
        let mut p = vec![100u8; 16];
        fill_polygon(
            &mut p,
            4,
            4,
            &[(-1.0, -1.0), (5.0, -1.0), (5.0, 5.0), (-1.0, 5.0)],
            200,
            128,
        );
        assert!(p.iter().all(|&v| v == 150));
    }

    #[test]
    fn triangle_and_offscreen_polygon_do_not_panic() {
        let mut p = vec![0u8; 25];
        fill_polygon(&mut p, 5, 5, &[(2.0, 0.0), (4.0, 4.0), (0.0, 4.0)], 9, 256);
        assert_eq!(p[2], 9);
        assert_eq!(p[3 * 5 + 2], 9);
        assert_eq!(p[0], 0);
        let mut q = vec![0u8; 25];
        fill_polygon(
            &mut q,
            5,
            5,
            &[(-50.0, -50.0), (-40.0, 90.0), (-30.0, -9.0)],
            9,
            256,
        );
        fill_polygon(&mut q, 5, 5, &[(1e9, 1.0), (2e9, 3.0), (1e9, 4.0)], 9, 256);
        assert!(q.iter().all(|&v| v == 0));
    }
}
