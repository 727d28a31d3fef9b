//! Smooth maps stored as source positions on a coarse grid, interpolated per pixel.
//!
//! Lens and perspective maps are smooth: their source positions at every 32nd (or 16th, 8th)
//! pixel of a row, on every 32nd (down to every) row, interpolated linearly in between, are
//! within a few hundredths of a pixel of the exact ones. The grid is a few kilobytes instead of an 8-byte entry per pixel, and positions that
//! advance by a constant step along a span let eight samples be computed at once with AVX2
//! gathers (`simd`), clearly faster than the per-pixel table (`benches/undistort.rs` measures
//! both; figures in `docs/benchmarks.md`).
//! Without AVX2 the scalar loop over a grid is slower than the per-pixel table (whose stream the
//! hardware prefetcher hides), so the grid is only used with AVX2.
//!
//! Each map is checked against its exact positions when tabulated and keeps the per-pixel table
//! where the grid would be off by more than [`MAX_ERROR_PX`] (a fisheye's rim, a warp that
//! reaches the horizon).

use super::sample::{blend, sample_at};

/// Largest interpolation error accepted, in output pixels (source pixels where the map does not
/// shrink the picture): a twentieth of a pixel moves an edge by less than one code value in all
/// but the sharpest edges, and nothing downstream (masks, fits, drawing) resolves it.
const MAX_ERROR_PX: f64 = 0.05;

/// Cell widths and heights tried (powers of two, so the interpolation divides by shifting),
/// coarsest first. Heights go down to one row: a perspective warp's source positions are
/// nearly linear along a row but not down the columns (the bird's-eye view's near rows spread
/// over several source rows each), so short, wide cells keep the AVX2 spans long.
const CELL_SHIFTS_X: [u32; 3] = [5, 4, 3];
const CELL_SHIFTS_Y: [u32; 6] = [5, 4, 3, 2, 1, 0];

/// Positions are 16.16 fixed point; nodes are clamped to this many pixels from the origin so
/// that sums stay far from `i32` overflow (a clamped node fails the accuracy check if it
/// matters).
const NODE_LIMIT_PX: f64 = 30_000.0;
const FRAC_BITS: u32 = 16;
const FIXED_ONE: f64 = (1u32 << FRAC_BITS) as f64;
/// Half a weight step (1/512 px) in fixed point: added once so that truncating to the 8-bit
/// weight rounds, as the exact table does.
const ROUND: i64 = 1 << (FRAC_BITS - 9);

#[derive(Clone, Debug)]
pub(super) struct GridMap {
    shift_x: u32,
    shift_y: u32,
    /// Nodes per grid row: one per cell boundary, including the right edge.
    cols: usize,
    /// Source position (x, y) in 16.16 fixed point at output pixel
    /// `(col << shift_x, row << shift_y)`.
    nodes: Vec<[i32; 2]>,
}

impl GridMap {
    /// The coarsest grid whose interpolation stays within [`MAX_ERROR_PX`] of `exact` (the map
    /// at every output pixel, row-major) wherever either lands in or near the source; `None`
    /// when no grid does, or the map is not finite everywhere.
    pub(super) fn fit(
        (out_w, out_h): (usize, usize),
        (src_w, src_h): (usize, usize),
        exact: &[[f32; 2]],
        map: &mut impl FnMut(f64, f64) -> (f64, f64),
    ) -> Option<Self> {
        // Interpolating positions only pays with the AVX2 kernel: the scalar loop over a grid
        // measured slower than over a per-pixel table, whose stream the hardware prefetcher
        // hides well.
        if !crate::cpu::have_avx2() {
            return None;
        }
        if out_w == 0 || out_h == 0 || exact.iter().flatten().any(|v| !v.is_finite()) {
            return None;
        }
        let shapes = CELL_SHIFTS_Y
            .iter()
            .flat_map(|&sy| CELL_SHIFTS_X.iter().map(move |&sx| (sx, sy)));
        shapes.into_iter().find_map(|shift| {
            let grid = Self::sample(out_w, out_h, shift, map)?;
            grid.within_tolerance(out_w, out_h, src_w, src_h, exact)
                .then_some(grid)
        })
    }

    fn sample(
        out_w: usize,
        out_h: usize,
        (shift_x, shift_y): (u32, u32),
        map: &mut impl FnMut(f64, f64) -> (f64, f64),
    ) -> Option<Self> {
        let cols = out_w.div_ceil(1 << shift_x) + 1;
        let rows = out_h.div_ceil(1 << shift_y) + 1;
        let mut nodes = Vec::with_capacity(cols * rows);
        for gy in 0..rows {
            for gx in 0..cols {
                let (sx, sy) = map((gx << shift_x) as f64, (gy << shift_y) as f64);
                if !(sx.is_finite() && sy.is_finite()) {
                    return None;
                }
                let fixed =
                    |v: f64| (v.clamp(-NODE_LIMIT_PX, NODE_LIMIT_PX) * FIXED_ONE).round() as i32;
                nodes.push([fixed(sx), fixed(sy)]);
            }
        }
        Some(GridMap {
            shift_x,
            shift_y,
            cols,
            nodes,
        })
    }

    /// Left end of output row `y`'s cell `gx` and the per-pixel step, in 16.16 fixed point
    /// (exactly what [`Self::apply`] walks along).
    #[inline(always)]
    fn span(&self, gx: usize, y: usize) -> ([i64; 2], [i64; 2]) {
        let gy = y >> self.shift_y;
        let ty = (y & ((1 << self.shift_y) - 1)) as i64;
        let node = |gx: usize, gy: usize| self.nodes[gy * self.cols + gx];
        let lerp = |a: [i32; 2], b: [i32; 2]| {
            [0, 1].map(|k| a[k] as i64 + (((b[k] as i64 - a[k] as i64) * ty) >> self.shift_y))
        };
        let l = lerp(node(gx, gy), node(gx, gy + 1));
        let r = lerp(node(gx + 1, gy), node(gx + 1, gy + 1));
        let step = [0, 1].map(|k| (r[k] - l[k]) >> self.shift_x);
        (l, step)
    }

    fn within_tolerance(
        &self,
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        exact: &[[f32; 2]],
    ) -> bool {
        let cell = 1usize << self.shift_x;
        // Only positions that can be sampled matter: far outside both fill the same.
        let near = |x: f64, y: f64| {
            x > -2.0 && y > -2.0 && x < src_w as f64 + 1.0 && y < src_h as f64 + 1.0
        };
        for y in 0..out_h {
            for gx in 0..out_w.div_ceil(cell) {
                let (l, step) = self.span(gx, y);
                for i in 0..cell.min(out_w - gx * cell) {
                    let x = gx * cell + i;
                    let gxp = (l[0] + step[0] * i as i64) as f64 / FIXED_ONE;
                    let gyp = (l[1] + step[1] * i as i64) as f64 / FIXED_ONE;
                    let [ex, ey] = exact[y * out_w + x].map(f64::from);
                    if !(near(ex, ey) || near(gxp, gyp)) {
                        continue;
                    }
                    let err = (gxp - ex).abs().max((gyp - ey).abs());
                    // In output pixels: where one output pixel spans several source pixels (a
                    // bird's-eye view's near rows), a shift of a fraction of a source pixel
                    // moves the picture by less than that fraction of its own pixels. The
                    // local scale is at least 1, so it is only worked out for the few
                    // positions off by more than the bare limit (per pixel it was most of
                    // the cost of building a table).
                    if err > MAX_ERROR_PX
                        && err > MAX_ERROR_PX * source_pixels_per_output(exact, out_w, out_h, x, y)
                    {
                        return false;
                    }
                }
            }
        }
        true
    }

    /// Sample `src` (`src_w x src_h` at row pitch `stride`) into `dst` (`out_w` wide), like the
    /// exact table would. The caller checked `stride >= src_w` and that `src` holds `src_h` rows.
    pub(super) fn apply(
        &self,
        src: &[u8],
        stride: usize,
        src_size: (usize, usize),
        dst: &mut [u8],
        out_w: usize,
        fill: u8,
    ) {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::have_avx2() {
            // SAFETY: the CPU supports AVX2.
            unsafe { self.apply_avx2(src, stride, src_size, dst, out_w, fill) };
            return;
        }
        self.walk(src, stride, src_size, dst, out_w, fill, false);
    }

    /// [`Self::walk`] compiled with AVX2, so the span kernel and the loop around it inline
    /// into one function (a call per span through memory cost a fifth of the time).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn apply_avx2(
        &self,
        src: &[u8],
        stride: usize,
        src_size: (usize, usize),
        dst: &mut [u8],
        out_w: usize,
        fill: u8,
    ) {
        self.walk(src, stride, src_size, dst, out_w, fill, true);
    }

    /// The row and span loop; `simd` only when the caller checked for AVX2.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn walk(
        &self,
        src: &[u8],
        stride: usize,
        (src_w, src_h): (usize, usize),
        dst: &mut [u8],
        out_w: usize,
        fill: u8,
        simd: bool,
    ) {
        let cell = 1usize << self.shift_x;
        // The fast path needs the whole 2x2 footprint inside: x0 <= w-2, y0 <= h-2.
        let x_end = ((src_w as i64 - 1) << FRAC_BITS) - 1;
        let y_end = ((src_h as i64 - 1) << FRAC_BITS) - 1;
        // The AVX2 gathers read two bytes past a footprint: keep them off the last row. Then
        // the furthest byte read, (y0 + 1)·stride + x0 + 3 with y0 <= h-3 and x0 <= w-2, is
        // before (h-1)·stride + w whenever stride >= w (checked by the caller), so inside `src`.
        let y_simd = (src_h as i64 - 2) << FRAC_BITS;
        // The kernel's offsets are 16-bit word products of the row and the stride.
        let narrow = stride < 1 << 15 && src_h < 1 << 15;
        let inside = |p: [i64; 2]| (0..=x_end).contains(&p[0]) && (0..=y_end).contains(&p[1]);
        for (y, row) in dst.chunks_exact_mut(out_w).enumerate() {
            for (gx, span) in row.chunks_mut(cell).enumerate() {
                let (l, step) = self.span(gx, y);
                let start = [l[0] + ROUND, l[1] + ROUND];
                let last = (span.len() - 1) as i64;
                let end = [start[0] + step[0] * last, start[1] + step[1] * last];
                // Linear along the span: both ends inside means every pixel is.
                #[cfg(target_arch = "x86_64")]
                if simd && narrow && inside(start) && inside(end) && start[1].max(end[1]) < y_simd {
                    // SAFETY: `simd` means AVX2 is present; every position's footprint plus
                    // the two bytes the gathers read beyond it lie inside `src` (y0 <= h-3,
                    // stride >= w, see `y_simd`), and `narrow` bounds the stride.
                    unsafe { super::simd::span_avx2(src, stride, start, step, span) };
                    continue;
                }
                if inside(start) && inside(end) {
                    let (mut sx, mut sy) = (start[0], start[1]);
                    for d in span.iter_mut() {
                        let (x0, y0) = ((sx >> FRAC_BITS) as usize, (sy >> FRAC_BITS) as usize);
                        let fx = ((sx >> (FRAC_BITS - 8)) & 0xff) as u32;
                        let fy = ((sy >> (FRAC_BITS - 8)) & 0xff) as u32;
                        *d = blend(src, stride, y0 * stride + x0, fx, fy);
                        sx += step[0];
                        sy += step[1];
                    }
                } else {
                    let (size, line) = ((src_w, src_h), (l, step));
                    #[cfg(target_arch = "x86_64")]
                    if simd {
                        // SAFETY: `simd` means AVX2 is present.
                        unsafe { border_span_avx2(src, stride, size, line, span, fill) };
                        continue;
                    }
                    border_span(src, stride, size, line, span, fill);
                }
            }
        }
    }
}

/// [`border_span`] compiled with AVX2, out of line. Out of line so that its float maths do not
/// crowd the registers of the interior loop in `walk` (inlined, the 720p lens correction
/// measured slower); with AVX2 (so SSE4.1) so that `floor` and `round` are instructions, not
/// libm calls (which slowed the 1080p bird's-eye view, whose corners lie outside the frame).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn border_span_avx2(
    src: &[u8],
    stride: usize,
    size: (usize, usize),
    line: ([i64; 2], [i64; 2]),
    span: &mut [u8],
    fill: u8,
) {
    border_span(src, stride, size, line, span, fill);
}

/// A span near or beyond the source's border: the exact table's clamping rules, per pixel.
#[inline(always)]
fn border_span(
    src: &[u8],
    stride: usize,
    (src_w, src_h): (usize, usize),
    (l, step): ([i64; 2], [i64; 2]),
    span: &mut [u8],
    fill: u8,
) {
    for (i, d) in span.iter_mut().enumerate() {
        let sx = (l[0] + step[0] * i as i64) as f64 / FIXED_ONE;
        let sy = (l[1] + step[1] * i as i64) as f64 / FIXED_ONE;
        *d = match sample_at(sx, sy, src_w, src_h) {
            Some(s) => {
                let i = s.y0 as usize * stride + s.x0 as usize;
                blend(src, stride, i, s.fx.into(), s.fy.into())
            }
            None => fill,
        };
    }
}

/// How far the source position moves per output pixel at `(x, y)` (at least 1): the local
/// scale of the map, from the exact positions of the next pixel across and down.
fn source_pixels_per_output(exact: &[[f32; 2]], w: usize, h: usize, x: usize, y: usize) -> f64 {
    let at = |x: usize, y: usize| exact[y * w + x].map(f64::from);
    let p = at(x, y);
    let dist = |q: [f64; 2]| (q[0] - p[0]).hypot(q[1] - p[1]);
    let across = if x + 1 < w { dist(at(x + 1, y)) } else { 0.0 };
    let down = if y + 1 < h { dist(at(x, y + 1)) } else { 0.0 };
    across.max(down).max(1.0)
}
