//! Canny edges on an 8-bit plane: 5-tap binomial blur, 3x3 Sobel, non-maximum suppression along
//! the gradient quantised to four directions, and hysteresis by flood fill from strong pixels.
//!
//! Integer arithmetic throughout (the blur in `u16`, gradients in `i32`) over caller-owned
//! buffers, so a frame allocates nothing once the scratch has grown to the frame's size. Written
//! here rather than taken from `imageproc::edges::canny` because that one works in `f32` on a
//! whole `GrayImage` it allocates per call. `benches/hough.rs` compares the two side by side on
//! the same working plane, for speed and for how many edge pixels agree (its thresholds are on a
//! different, L2 magnitude); both outline the same lane paint. Figures: `docs/benchmarks.md`.

/// Marks in the edge plane written by [`canny`]: an edge pixel is `EDGE`, everything else 0.
pub const EDGE: u8 = 255;
const WEAK: u8 = 1;
const STRONG: u8 = 2;

/// Scratch reused from frame to frame.
#[derive(Clone, Debug, Default)]
pub struct CannyScratch {
    rows: Vec<u16>,
    blur: Vec<u8>,
    mag: Vec<u16>,
    dir: Vec<u8>,
    stack: Vec<u32>,
}

/// Edges of the `w x h` plane `src` into `edges` (resized to `w * h`): [`EDGE`] where an edge
/// is, 0 elsewhere. Thresholds are on the L1 gradient magnitude `|gx| + |gy|` of the 3x3 Sobel
/// of the blurred plane (a step of `d` levels reads about `2.5·d`: the Sobel's `4·d` on the
/// blurred step, whose 2-pixel difference is `10/16·d`); pixels within 2 of the border are
/// never edges (their blur and gradient would need pixels outside the plane).
pub fn canny(
    src: &[u8],
    w: usize,
    h: usize,
    low: u16,
    high: u16,
    scratch: &mut CannyScratch,
    edges: &mut Vec<u8>,
) {
    let n = w * h;
    edges.clear();
    edges.resize(n, 0);
    if w < 5 || h < 5 || src.len() < n {
        return;
    }
    blur5(src, w, h, scratch);
    gradients(w, h, scratch);
    suppress(w, h, low, high, scratch, edges);
    hysteresis(w, h, scratch, edges);
}

/// No normal known for a pixel (not an edge) in [`normal_angles`].
pub const NO_ANGLE: u8 = 255;

/// For each edge pixel of the last [`canny`] run (`scratch` as it left it), the direction of
/// the gradient modulo 180°, in whole degrees (0..=179, y down: the angle of the edge's normal,
/// which is also the Hough normal of the line through it); `NO_ANGLE` elsewhere. Only edge
/// pixels pay for the `atan2`.
pub fn normal_angles(edges: &[u8], w: usize, scratch: &CannyScratch, out: &mut Vec<u8>) {
    out.clear();
    out.resize(edges.len(), NO_ANGLE);
    let b = &scratch.blur;
    if b.len() != edges.len() {
        return;
    }
    for (i, _) in edges.iter().enumerate().filter(|(_, &e)| e == EDGE) {
        // Edges are at least 2 pixels inside the border, so the 3x3 neighbourhood exists.
        let p = |d: isize| b[(i as isize + d) as usize] as i32;
        let wi = w as isize;
        let gx = p(1 - wi) + 2 * p(1) + p(1 + wi) - p(-1 - wi) - 2 * p(-1) - p(wi - 1);
        let gy = p(wi - 1) + 2 * p(wi) + p(wi + 1) - p(-wi - 1) - 2 * p(-wi) - p(1 - wi);
        let deg = (gy as f32).atan2(gx as f32).to_degrees().rem_euclid(180.0);
        out[i] = (deg.round() as u32 % 180) as u8;
    }
}

/// Separable binomial blur `[1 4 6 4 1] / 16` in each direction, borders clamped. The kernel is
/// a close integer Gaussian with σ ≈ 1, as the classic Canny uses.
fn blur5(src: &[u8], w: usize, h: usize, s: &mut CannyScratch) {
    s.rows.clear();
    s.rows.resize(w * h, 0);
    for (row, out) in src.chunks_exact(w).zip(s.rows.chunks_exact_mut(w)) {
        let at = |x: isize| row[x.clamp(0, w as isize - 1) as usize] as u16;
        for x in [0, 1, w - 2, w - 1] {
            let x = x as isize;
            out[x as usize] = at(x - 2) + 4 * at(x - 1) + 6 * at(x) + 4 * at(x + 1) + at(x + 2);
        }
        // Interior without clamping: the hot loop.
        for (o, win) in out[2..w - 2].iter_mut().zip(row.windows(5)) {
            *o = win[0] as u16
                + 4 * win[1] as u16
                + 6 * win[2] as u16
                + 4 * win[3] as u16
                + win[4] as u16;
        }
    }
    s.blur.clear();
    s.blur.resize(w * h, 0);
    let rows = &s.rows;
    for y in 0..h {
        let r = |d: isize| {
            let yy = (y as isize + d).clamp(0, h as isize - 1) as usize;
            &rows[yy * w..(yy + 1) * w]
        };
        let (a, b, c, d, e) = (r(-2), r(-1), r(0), r(1), r(2));
        let out = &mut s.blur[y * w..(y + 1) * w];
        for x in 0..w {
            // Horizontal sums are at most 16 · 255; the vertical sum at most 65280 (÷ 256).
            let v = a[x] as u32 + 4 * b[x] as u32 + 6 * c[x] as u32 + 4 * d[x] as u32 + e[x] as u32;
            out[x] = ((v + 128) >> 8) as u8;
        }
    }
}

/// Direction codes: the neighbours compared in suppression lie along the gradient.
const DIR_H: u8 = 0; // gradient roughly along x: compare left and right
const DIR_D: u8 = 1; // along (1, 1)
const DIR_V: u8 = 2; // along y: compare above and below
const DIR_A: u8 = 3; // along (1, -1)

/// Sobel magnitude (L1) and quantised direction for interior pixels; border entries are 0.
fn gradients(w: usize, h: usize, s: &mut CannyScratch) {
    s.mag.clear();
    s.mag.resize(w * h, 0);
    s.dir.clear();
    s.dir.resize(w * h, 0);
    let b = &s.blur;
    for y in 1..h - 1 {
        let (up, mid, dn) = (
            &b[(y - 1) * w..y * w],
            &b[y * w..(y + 1) * w],
            &b[(y + 1) * w..(y + 2) * w],
        );
        let mag = &mut s.mag[y * w..(y + 1) * w];
        let dir = &mut s.dir[y * w..(y + 1) * w];
        for x in 1..w - 1 {
            let p = |r: &[u8], dx: usize| r[x + dx - 1] as i32;
            let gx = p(up, 2) + 2 * p(mid, 2) + p(dn, 2) - p(up, 0) - 2 * p(mid, 0) - p(dn, 0);
            let gy = p(dn, 0) + 2 * p(dn, 1) + p(dn, 2) - p(up, 0) - 2 * p(up, 1) - p(up, 2);
            let (ax, ay) = (gx.abs(), gy.abs());
            mag[x] = (ax + ay) as u16;
            // tan 22.5° ≈ 106/256 and tan 67.5° ≈ 618/256: the sector boundaries.
            dir[x] = if ay * 256 < ax * 106 {
                DIR_H
            } else if ay * 256 > ax * 618 {
                DIR_V
            } else if (gx > 0) == (gy > 0) {
                DIR_D
            } else {
                DIR_A
            };
        }
    }
}

/// Keep local maxima along the gradient: `STRONG` at or above `high` (pushed for the flood),
/// `WEAK` at or above `low`.
fn suppress(w: usize, h: usize, low: u16, high: u16, s: &mut CannyScratch, marks: &mut [u8]) {
    s.stack.clear();
    let (mag, dir) = (&s.mag, &s.dir);
    for y in 2..h - 2 {
        for x in 2..w - 2 {
            let i = y * w + x;
            let m = mag[i];
            if m < low {
                continue;
            }
            let step = match dir[i] {
                DIR_H => 1,
                DIR_V => w,
                DIR_D => w + 1,
                _ => w - 1,
            };
            // Strictly greater on one side, not less on the other: a two-pixel plateau keeps
            // exactly one pixel instead of none or both.
            if m > mag[i - step] && m >= mag[i + step] {
                if m >= high {
                    marks[i] = STRONG;
                    s.stack.push(i as u32);
                } else {
                    marks[i] = WEAK;
                }
            }
        }
    }
}

/// Weak pixels 8-connected to a strong one become edges; the rest are dropped.
fn hysteresis(w: usize, h: usize, s: &mut CannyScratch, marks: &mut [u8]) {
    let offsets = [
        -(w as isize) - 1,
        -(w as isize),
        -(w as isize) + 1,
        -1,
        1,
        w as isize - 1,
        w as isize,
        w as isize + 1,
    ];
    while let Some(i) = s.stack.pop() {
        for o in offsets {
            // Marks are only ever set 2 pixels inside the border, so i + o stays in the plane.
            let j = (i as isize + o) as usize;
            if marks[j] == WEAK {
                marks[j] = STRONG;
                s.stack.push(j as u32);
            }
        }
    }
    debug_assert!(h >= 5);
    for m in marks.iter_mut() {
        *m = if *m == STRONG { EDGE } else { 0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(src: &[u8], w: usize, h: usize, low: u16, high: u16) -> Vec<u8> {
        let mut e = Vec::new();
        canny(src, w, h, low, high, &mut CannyScratch::default(), &mut e);
        e
    }

    #[test]
    fn a_vertical_step_gives_one_thin_edge_column() {
        let (w, h) = (20, 12);
        let src: Vec<u8> = (0..w * h)
            .map(|i| if i % w < 10 { 40 } else { 200 })
            .collect();
        let e = run(&src, w, h, 40, 100);
        for y in 2..h - 2 {
            let cols: Vec<usize> = (0..w).filter(|&x| e[y * w + x] == EDGE).collect();
            assert_eq!(cols.len(), 1, "row {y}: {cols:?}");
            assert!((9..=10).contains(&cols[0]), "row {y}: {cols:?}");
        }
        // Border rows never carry edges.
        assert!(e[..2 * w].iter().all(|&v| v == 0));
    }

    #[test]
    fn flat_and_faint_planes_have_no_edges() {
        let (w, h) = (16, 16);
        assert!(run(&[90; 256], w, h, 10, 20).iter().all(|&v| v == 0));
        // A 5-level step reads about 20 in L1 magnitude: below a low threshold of 40.
        let src: Vec<u8> = (0..w * h)
            .map(|i| if i % w < 8 { 90 } else { 95 })
            .collect();
        assert!(run(&src, w, h, 40, 80).iter().all(|&v| v == 0));
    }

    #[test]
    fn hysteresis_keeps_weak_pixels_joined_to_strong_ones() {
        // A step whose contrast fades from strong (top rows: a step of 150 reads ~375) to weak
        // (bottom rows: ~50 levels, ~130): the weak part is kept because it is connected, and
        // the same weak step alone is dropped.
        let (w, h) = (30, 20);
        let mut src = vec![50u8; w * h];
        for y in 0..h {
            for x in 8..w {
                src[y * w + x] = (200.0 - 6.5 * y as f64) as u8;
            }
        }
        let e = run(&src, w, h, 60, 300);
        let col_has = |y: usize, x0: usize, x1: usize| (x0..x1).any(|x| e[y * w + x] == EDGE);
        assert!(
            col_has(15, 6, 10),
            "weak part joined to the strong part is kept"
        );
        let lone = {
            let mut s = vec![50u8; w * h];
            for y in 0..h {
                for x in 8..w {
                    s[y * w + x] = 85;
                }
            }
            run(&s, w, h, 60, 300)
        };
        assert!(lone.iter().all(|&v| v == 0), "a weak edge alone is dropped");
    }
}
