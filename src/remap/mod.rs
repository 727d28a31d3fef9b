//! Precomputed bilinear remap tables: "for each output pixel, where to sample in the source".
//!
//! Undistortion and the bird's-eye warp are both geometric maps that do not change during a video,
//! so they are evaluated once per video into a [`RemapTable`] and applied per frame as a table
//! lookup with fixed-point bilinear weights. Maps compose before tabulation (bird's-eye pixel →
//! undistorted pixel → distorted source pixel), so any chain costs one lookup per output pixel.
//!
//! Written by hand rather than taken from `imageproc`: its warps evaluate the projection per pixel
//! and work on packed RGB, while we need a cached table over planar YUV with caller-owned output.
//!
//! A table is stored one of two ways, chosen when it is built: smooth maps (lens correction,
//! perspective) as source positions on a coarse grid ([`grid`]), which is exact to a few
//! hundredths of a pixel and far cheaper to apply, and anything else per pixel.
//!
//! Neither representation depends on the source's row stride, so one table reads a packed
//! [`Yuv420`] and a decoder's padded frame ([`Planes`]) alike.

mod grid;
mod simd;

use std::sync::OnceLock;

use crate::frame::{plane_len, Planes, Yuv420};
use grid::GridMap;

/// Weights are in 1/256ths: enough precision for 8-bit samples, and `u16` keeps an entry at 8 bytes.
const ONE: u32 = 256;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Entry {
    /// Index of the top-left source sample (at the row stride the entries were made for), or
    /// `OUTSIDE`.
    idx: u32,
    fx: u16,
    fy: u16,
}

const OUTSIDE: u32 = u32::MAX;

/// A source position resolved to its 2x2 footprint: top-left sample and weights in 1/256ths.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Sample {
    x0: u32,
    y0: u32,
    fx: u16,
    fy: u16,
}

/// A tabulated map from an `out_w x out_h` grid into a `src_w x src_h` plane.
#[derive(Clone, Debug)]
pub struct RemapTable {
    out_w: usize,
    out_h: usize,
    src_w: usize,
    src_h: usize,
    repr: Repr,
}

#[derive(Clone, Copy)]
enum Storage {
    GridIfSmooth,
    PerPixel,
}

#[derive(Clone, Debug)]
enum Repr {
    /// One entry per output pixel.
    Exact(PerPixel),
    /// Positions on a coarse grid, verified against the exact ones when built.
    Grid(GridMap),
}

/// One entry per output pixel, as flat source indices: for a packed source, and re-indexed for
/// the first other row stride met (a decoder's padded rows; a video's stride does not change).
///
/// Why flat indices per stride rather than a row and a column combined when applied: the loop is
/// bound by its instructions, and combining them per pixel, with a multiply or with a row
/// lookup, measured slower at 720p (`benches/undistort.rs`; docs/benchmarks.md, "Tried and
/// rejected"), which the bird's-eye view's chroma would pay on every frame.
#[derive(Clone, Debug)]
struct PerPixel {
    packed: Vec<Entry>,
    /// `(stride, entries)`, made on first use; `None` entries when the indices would not fit.
    strided: OnceLock<(usize, Option<Vec<Entry>>)>,
}

impl PerPixel {
    /// The entries for sources `src_w` wide at row pitch `stride`, when cached (or cacheable).
    fn for_stride(&self, stride: usize, src_w: usize, src_h: usize) -> Option<&[Entry]> {
        if stride == src_w {
            return Some(&self.packed);
        }
        let (cached, entries) = self
            .strided
            .get_or_init(|| (stride, reindex(&self.packed, src_w, src_h, stride)));
        (*cached == stride).then_some(entries.as_deref()).flatten()
    }
}

/// `entries` (for a packed source) re-indexed for rows `stride` apart; `None` when the last row
/// would not fit a `u32` index.
fn reindex(entries: &[Entry], src_w: usize, src_h: usize, stride: usize) -> Option<Vec<Entry>> {
    if plane_len(stride, src_w, src_h) >= OUTSIDE as usize {
        return None;
    }
    let moved = |e: &Entry| match e.idx {
        OUTSIDE => *e,
        i => Entry {
            idx: ((i as usize / src_w) * stride + i as usize % src_w) as u32,
            ..*e
        },
    };
    Some(entries.iter().map(moved).collect())
}

impl RemapTable {
    /// Tabulate `map(x, y) -> (sx, sy)` (pixel-centre coordinates: sample `(0, 0)` is the centre of
    /// the first pixel) for every output pixel. Positions more than half a pixel outside the source
    /// are marked outside and filled with the fill value when applied; non-finite ones likewise.
    ///
    /// # Panics
    /// For a source of 2^32 pixels or more (FFmpeg refuses frames far smaller).
    pub fn from_fn(
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        map: impl FnMut(f64, f64) -> (f64, f64),
    ) -> Self {
        Self::build(out_w, out_h, src_w, src_h, map, Storage::GridIfSmooth)
    }

    /// Like [`Self::from_fn`], always one entry per pixel (the reference the grid is held to).
    pub fn exact_from_fn(
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        map: impl FnMut(f64, f64) -> (f64, f64),
    ) -> Self {
        Self::build(out_w, out_h, src_w, src_h, map, Storage::PerPixel)
    }

    fn build(
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        mut map: impl FnMut(f64, f64) -> (f64, f64),
        storage: Storage,
    ) -> Self {
        let exact = exact_positions(out_w, out_h, &mut map);
        let grid = match storage {
            Storage::GridIfSmooth => GridMap::fit((out_w, out_h), (src_w, src_h), &exact, &mut map),
            Storage::PerPixel => None,
        };
        let repr = match grid {
            Some(grid) => Repr::Grid(grid),
            None => Repr::Exact(PerPixel {
                packed: exact_entries(&exact, src_w, src_h),
                strided: OnceLock::new(),
            }),
        };
        RemapTable {
            out_w,
            out_h,
            src_w,
            src_h,
            repr,
        }
    }

    /// Whether the map was smooth enough to be stored on a coarse grid.
    pub fn is_grid(&self) -> bool {
        matches!(self.repr, Repr::Grid(_))
    }

    /// The table a half-resolution (4:2:0 chroma) plane needs for the same geometric map:
    /// chroma sample `(x, y)` sits at luma position `(2x + 0.5, 2y + 0.5)` (MPEG-1/JPEG siting,
    /// centred; the quarter-pixel difference to MPEG-2 siting is below what lane drawing shows).
    pub fn for_chroma(
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        luma_map: impl FnMut(f64, f64) -> (f64, f64),
    ) -> Self {
        Self::chroma(out_w, out_h, src_w, src_h, luma_map, Storage::GridIfSmooth)
    }

    fn chroma(
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        mut luma_map: impl FnMut(f64, f64) -> (f64, f64),
        storage: Storage,
    ) -> Self {
        let (ow, oh) = (out_w.div_ceil(2), out_h.div_ceil(2));
        let (sw, sh) = (src_w.div_ceil(2), src_h.div_ceil(2));
        let map = |x, y| {
            let (sx, sy) = luma_map(2.0 * x + 0.5, 2.0 * y + 0.5);
            ((sx - 0.5) / 2.0, (sy - 0.5) / 2.0)
        };
        Self::build(ow, oh, sw, sh, map, storage)
    }

    pub fn out_size(&self) -> (usize, usize) {
        (self.out_w, self.out_h)
    }

    pub fn src_size(&self) -> (usize, usize) {
        (self.src_w, self.src_h)
    }

    /// Sample `src` (tightly packed, `src_w x src_h`) into `dst` (`out_w x out_h`).
    ///
    /// # Panics
    /// If the buffer lengths do not match the table's sizes (a programming error, not input).
    pub fn apply(&self, src: &[u8], dst: &mut [u8], fill: u8) {
        assert_eq!(src.len(), self.src_w * self.src_h, "remap source size");
        self.apply_strided(src, self.src_w, dst, fill);
    }

    /// Like [`Self::apply`] for a source whose row `r` starts at `src[r * stride]` (a decoded
    /// frame's padded plane); the last row need not be padded.
    ///
    /// # Panics
    /// If `stride < src_w`, `src` is shorter than `src_h` rows at that stride, or `dst` does not
    /// hold `out_w x out_h` samples.
    pub fn apply_strided(&self, src: &[u8], stride: usize, dst: &mut [u8], fill: u8) {
        assert!(stride >= self.src_w, "remap source stride");
        assert!(
            src.len() >= plane_len(stride, self.src_w, self.src_h),
            "remap source size"
        );
        assert_eq!(dst.len(), self.out_w * self.out_h, "remap destination size");
        match &self.repr {
            Repr::Grid(g) => g.apply(src, stride, (self.src_w, self.src_h), dst, self.out_w, fill),
            Repr::Exact(t) => match t.for_stride(stride, self.src_w, self.src_h) {
                Some(entries) => apply_entries(entries, src, stride, dst, fill),
                // A second stride in one video (or one too wide for u32 indices): correct, slower.
                None => {
                    for (d, e) in dst.iter_mut().zip(&t.packed) {
                        *d = match e.idx {
                            OUTSIDE => fill,
                            i => {
                                let (row, col) = (i as usize / self.src_w, i as usize % self.src_w);
                                blend(src, stride, row * stride + col, e.fx as u32, e.fy as u32)
                            }
                        };
                    }
                }
            },
        }
    }
}

/// The per-pixel loop, for entries indexed at `stride`.
fn apply_entries(entries: &[Entry], src: &[u8], stride: usize, dst: &mut [u8], fill: u8) {
    for (d, e) in dst.iter_mut().zip(entries) {
        *d = if e.idx == OUTSIDE {
            fill
        } else {
            blend(src, stride, e.idx as usize, e.fx as u32, e.fy as u32)
        };
    }
}

/// The map at every output pixel, row-major (`f32`: a ten-thousandth of a pixel at 8K).
fn exact_positions(
    out_w: usize,
    out_h: usize,
    map: &mut impl FnMut(f64, f64) -> (f64, f64),
) -> Vec<[f32; 2]> {
    let mut positions = Vec::with_capacity(out_w * out_h);
    for y in 0..out_h {
        for x in 0..out_w {
            let (sx, sy) = map(x as f64, y as f64);
            positions.push([sx as f32, sy as f32]);
        }
    }
    positions
}

fn exact_entries(positions: &[[f32; 2]], src_w: usize, src_h: usize) -> Vec<Entry> {
    // Every index is below `OUTSIDE` (FFmpeg's own limit on a frame is far below this).
    assert!(
        src_w * src_h < OUTSIDE as usize,
        "remap source {src_w}x{src_h} too large for a per-pixel table"
    );
    positions
        .iter()
        .map(
            |&[sx, sy]| match sample_at(sx as f64, sy as f64, src_w, src_h) {
                Some(s) => Entry {
                    idx: (s.y0 as usize * src_w + s.x0 as usize) as u32,
                    fx: s.fx,
                    fy: s.fy,
                },
                None => Entry {
                    idx: OUTSIDE,
                    fx: 0,
                    fy: 0,
                },
            },
        )
        .collect()
}

/// Bilinear sample of the 2x2 block whose top-left is `src[i]` (the row below at
/// `src[i + stride]`), weights in 1/256ths.
#[inline(always)]
fn blend(src: &[u8], stride: usize, i: usize, fx: u32, fy: u32) -> u8 {
    // Callers guarantee i + stride + 1 is in bounds (`sample_at`, or the grid's inside test), so
    // the index check never fires; slicing the whole footprint once lets the compiler drop the
    // four per-sample checks.
    let s = &src[i..i + stride + 2];
    let (t0, t1, b0, b1) = (s[0], s[1], s[stride], s[stride + 1]);
    let t = t0 as u32 * (ONE - fx) + t1 as u32 * fx;
    let b = b0 as u32 * (ONE - fx) + b1 as u32 * fx;
    ((t * (ONE - fy) + b * fy + ONE * ONE / 2) >> 16) as u8
}

/// Where `(sx, sy)` samples a `w x h` plane, or `None` outside it.
fn sample_at(sx: f64, sy: f64, w: usize, h: usize) -> Option<Sample> {
    if !(sx.is_finite() && sy.is_finite()) || w < 2 || h < 2 {
        return None;
    }
    if sx < -0.5 || sy < -0.5 || sx > w as f64 - 0.5 || sy > h as f64 - 0.5 {
        return None;
    }
    // Clamp into [0, n-1] and keep the 2x2 footprint inside: the last column/row is reached
    // with weight ONE on the right/bottom neighbour.
    let cx = sx.clamp(0.0, (w - 1) as f64);
    let cy = sy.clamp(0.0, (h - 1) as f64);
    let (mut x0, mut y0) = (cx.floor() as usize, cy.floor() as usize);
    let mut fx = ((cx - x0 as f64) * ONE as f64).round() as u32;
    let mut fy = ((cy - y0 as f64) * ONE as f64).round() as u32;
    if x0 >= w - 1 {
        x0 = w - 2;
        fx = ONE;
    }
    if y0 >= h - 1 {
        y0 = h - 2;
        fy = ONE;
    }
    Some(Sample {
        x0: x0 as u32,
        y0: y0 as u32,
        fx: fx as u16,
        fy: fy as u16,
    })
}

/// Luma and chroma tables for one geometric map over [`Yuv420`] frames.
#[derive(Clone, Debug)]
pub struct Yuv420Remap {
    pub luma: RemapTable,
    pub chroma: RemapTable,
}

impl Yuv420Remap {
    /// Tabulate `map` (output luma pixel → source luma pixel) for both plane resolutions.
    pub fn from_fn(
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        mut map: impl FnMut(f64, f64) -> (f64, f64),
    ) -> Self {
        let luma = RemapTable::from_fn(out_w, out_h, src_w, src_h, &mut map);
        let chroma = RemapTable::for_chroma(out_w, out_h, src_w, src_h, &mut map);
        Yuv420Remap { luma, chroma }
    }

    /// Like [`Self::from_fn`] with per-pixel tables (the reference, for tests and benchmarks).
    pub fn exact_from_fn(
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        mut map: impl FnMut(f64, f64) -> (f64, f64),
    ) -> Self {
        let luma = RemapTable::exact_from_fn(out_w, out_h, src_w, src_h, &mut map);
        let chroma = RemapTable::chroma(out_w, out_h, src_w, src_h, &mut map, Storage::PerPixel);
        Yuv420Remap { luma, chroma }
    }

    /// Remap `src` (a [`Yuv420`], or [`Planes`] with padded rows) into `dst`, reshaping `dst` to
    /// the table's output size. Outside pixels are black.
    ///
    /// # Panics
    /// If `src` is not the size the tables were built for.
    pub fn apply<'a>(&self, src: impl Into<Planes<'a>>, dst: &mut Yuv420) {
        let src = src.into();
        assert_eq!(
            (src.width(), src.height()),
            self.luma.src_size(),
            "remap source size"
        );
        let (w, h) = self.luma.out_size();
        dst.reshape(w, h);
        dst.color = src.color();
        let black = if src.color().full_range { 0 } else { 16 };
        let ((y, ys), (u, us), (v, vs)) = (src.y(), src.u(), src.v());
        self.luma.apply_strided(y, ys, &mut dst.y, black);
        self.chroma.apply_strided(u, us, &mut dst.u, 128);
        self.chroma.apply_strided(v, vs, &mut dst.v, 128);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_map_copies_the_plane() {
        let src: Vec<u8> = (0..35).map(|i| (i * 7) as u8).collect();
        let t = RemapTable::from_fn(7, 5, 7, 5, |x, y| (x, y));
        let mut dst = vec![0; 35];
        t.apply(&src, &mut dst, 0);
        assert_eq!(dst, src);
    }

    #[test]
    fn half_pixel_shift_averages_neighbours() {
        let src = vec![0, 100, 200, 0, 100, 200];
        let t = RemapTable::from_fn(2, 2, 3, 2, |x, y| (x + 0.5, y));
        let mut dst = vec![0; 4];
        t.apply(&src, &mut dst, 0);
        assert_eq!(dst, vec![50, 150, 50, 150]);
    }

    #[test]
    fn outside_and_nan_get_the_fill_value() {
        let src = vec![9; 16];
        let t = RemapTable::from_fn(3, 1, 4, 4, |x, _| match x as i32 {
            0 => (-3.0, 0.0),
            1 => (f64::NAN, 1.0),
            _ => (3.4, 3.4),
        });
        let mut dst = vec![0; 3];
        t.apply(&src, &mut dst, 7);
        assert_eq!(dst, vec![7, 7, 9]);
    }

    /// A texture with detail at every scale up to a few pixels, like a road scene.
    fn texture(w: usize, h: usize) -> Vec<u8> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                let v = 128.0
                    + 60.0 * (x / 3.1).sin() * (y / 4.3).cos()
                    + 50.0 * (x / 37.0 + y / 23.0).sin();
                v as u8
            })
            .collect()
    }

    #[test]
    fn lens_map_uses_the_grid_and_matches_the_exact_table() {
        let cam = crate::camera::udacity_reference();
        let (w, h) = (1280, 720);
        let map = |x, y| cam.distort_pixel(x, y);
        let grid = RemapTable::from_fn(w, h, w, h, map);
        let exact = RemapTable::exact_from_fn(w, h, w, h, map);
        assert_eq!(grid.is_grid(), crate::cpu::have_avx2());
        assert!(!exact.is_grid());
        let src = texture(w, h);
        let (mut a, mut b) = (vec![0; w * h], vec![0; w * h]);
        grid.apply(&src, &mut a, 16);
        exact.apply(&src, &mut b, 16);
        let diffs: Vec<i32> = a
            .iter()
            .zip(&b)
            .map(|(&p, &q)| (p as i32 - q as i32).abs())
            .collect();
        let max = *diffs.iter().max().unwrap();
        let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
        // Steepest texture slope is ~35 codes/px; 0.05 px of position error is under 2 codes.
        assert!(max <= 2, "max difference {max}");
        // Most pixels agree exactly; the rest by one code.
        assert!(mean < 0.25, "mean difference {mean}");
        // The black corners of the barrel lens are the same pixels.
        let fill_a = a.iter().filter(|&&p| p == 16).count();
        let fill_b = b.iter().filter(|&&p| p == 16).count();
        assert!(fill_a.abs_diff(fill_b) <= w / 10, "{fill_a} vs {fill_b}");
    }

    #[test]
    fn maps_that_are_not_smooth_keep_the_exact_table() {
        // A mirror seam down the middle: no grid can interpolate across it.
        let t = RemapTable::from_fn(64, 32, 64, 32, |x, y| {
            if x < 30.0 {
                (x, y)
            } else {
                (93.0 - x, y)
            }
        });
        assert!(!t.is_grid());
        let src = texture(64, 32);
        let mut dst = vec![0; 64 * 32];
        t.apply(&src, &mut dst, 0);
        assert_eq!(dst[5 * 64 + 40], src[5 * 64 + 53]);
        // A map that is not finite somewhere, likewise.
        let t = RemapTable::from_fn(
            8,
            8,
            8,
            8,
            |x, y| if x > 6.0 { (f64::NAN, y) } else { (x, y) },
        );
        assert!(!t.is_grid());
    }

    #[test]
    fn far_outside_maps_fill_without_overflow() {
        // Node positions tens of thousands of pixels apart (clamped to the grid's limit): the
        // interpolation must not overflow, and everything is outside.
        let t = RemapTable::from_fn(64, 64, 16, 16, |x, y| {
            (x * 2000.0 - 40_001.5, y * 2000.0 - 40_001.5)
        });
        let src = texture(16, 16);
        let mut dst = vec![0; 64 * 64];
        t.apply(&src, &mut dst, 7);
        assert!(dst.iter().all(|&p| p == 7));
    }

    /// `f` laid out with padded rows, as FFmpeg does: each luma row `pad_y` bytes longer, each
    /// chroma row `pad_c` longer, padding (and nothing after the last row) filled with 0xee.
    fn padded(f: &Yuv420, pad_y: usize, pad_c: usize) -> [(Vec<u8>, usize); 3] {
        let (cw, ch) = (f.chroma_width(), f.chroma_height());
        let lay = |p: &[u8], w: usize, h: usize, pad: usize| {
            let stride = w + pad;
            let mut out = vec![0xee; crate::frame::plane_len(stride, w, h)];
            for (r, row) in p.chunks_exact(w).enumerate() {
                out[r * stride..r * stride + w].copy_from_slice(row);
            }
            (out, stride)
        };
        [
            lay(&f.y, f.width, f.height, pad_y),
            lay(&f.u, cw, ch, pad_c),
            lay(&f.v, cw, ch, pad_c),
        ]
    }

    #[test]
    fn strided_sources_give_the_packed_result() {
        // Odd sizes (odd chroma too), a smooth map that stays inside (the grid's AVX2 spans),
        // one that reaches past the borders (fill and clamping), both table kinds; one stride
        // past the AVX2 kernel's 16-bit limit.
        let barrel = |w: usize, h: usize| {
            let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
            move |x: f64, y: f64| {
                let (dx, dy) = ((x - cx) / cx, (y - cy) / cy);
                let k = 1.0 - 0.02 * (dx * dx + dy * dy);
                (cx + (x - cx) * k, cy + (y - cy) * k)
            }
        };
        let beyond = |x: f64, y: f64| (1.1 * x - 0.05 * y - 6.3, 1.05 * y + 0.02 * x - 3.7);
        let cases: [(usize, usize, usize, usize); 3] =
            [(131, 77, 13, 7), (96, 57, 32, 16), (37, 21, 40_000 - 37, 1)];
        for (w, h, pad_y, pad_c) in cases {
            let color = crate::color::ColorInfo::default();
            let mut src = Yuv420::new(w, h, color);
            src.y = texture(w, h);
            src.u = texture(src.chroma_width(), src.chroma_height());
            src.v = src.u.iter().map(|&p| 255 - p).collect();
            // Two layouts: a per-pixel table re-indexes itself for the first stride it meets
            // and takes a slower path for any other; both must give the packed result.
            let layouts = [
                padded(&src, pad_y, pad_c),
                padded(&src, pad_y + 5, pad_c + 3),
            ];
            let views: Vec<Planes> = layouts
                .iter()
                .map(|[y, u, v]| Planes::new(w, h, color, (&y.0, y.1), (&u.0, u.1), (&v.0, v.1)))
                .collect();
            let (ow, oh) = (w - 6, h + 3);
            let tables = [
                Yuv420Remap::from_fn(ow, oh, w, h, barrel(w, h)),
                Yuv420Remap::exact_from_fn(ow, oh, w, h, barrel(w, h)),
                Yuv420Remap::from_fn(ow, oh, w, h, beyond),
                Yuv420Remap::exact_from_fn(ow, oh, w, h, beyond),
            ];
            assert_eq!(tables[0].luma.is_grid(), crate::cpu::have_avx2(), "{w}x{h}");
            assert!(!tables[1].luma.is_grid() && !tables[1].chroma.is_grid());
            for (k, t) in tables.iter().enumerate() {
                let mut want = Yuv420::new(0, 0, color);
                let mut got = Yuv420::new(0, 0, color);
                t.apply(&src, &mut want);
                for (view, again) in views.iter().chain(&views).zip([0, 0, 1, 1]) {
                    t.apply(*view, &mut got);
                    let strides = (view.y().1, view.u().1);
                    assert_eq!(
                        got, want,
                        "{w}x{h} strides {strides:?} ({again}), table {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn affine_maps_on_the_grid_are_exact() {
        let src = texture(100, 60);
        let map = |x: f64, y: f64| (0.9 * x + 0.1 * y + 2.37, 0.95 * y - 0.05 * x + 1.73);
        let grid = RemapTable::from_fn(90, 50, 100, 60, map);
        let exact = RemapTable::exact_from_fn(90, 50, 100, 60, map);
        assert_eq!(grid.is_grid(), crate::cpu::have_avx2());
        let (mut a, mut b) = (vec![0; 90 * 50], vec![0; 90 * 50]);
        grid.apply(&src, &mut a, 0);
        exact.apply(&src, &mut b, 0);
        let max = a
            .iter()
            .zip(&b)
            .map(|(&p, &q)| p.abs_diff(q))
            .max()
            .unwrap();
        assert!(max <= 1, "max difference {max}");
    }
}
