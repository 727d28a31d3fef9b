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
//! perspective) as source positions on a coarse grid (`grid`), which is exact to a few
//! hundredths of a pixel and far cheaper to apply, and anything else per pixel.
//!
//! Neither representation depends on the source's row stride, so one table reads a packed
//! [`Yuv420`] and a decoder's padded frame ([`Planes`]) alike.

mod grid;
mod sample;
mod simd;

use std::sync::OnceLock;

use crate::frame::{plane_len, Planes, Yuv420};
use grid::GridMap;
use sample::{blend, sample_at};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Entry {
    /// Index of the top-left source sample (at the row stride the entries were made for), or
    /// `OUTSIDE`.
    idx: u32,
    fx: u16,
    fy: u16,
}

const OUTSIDE: u32 = u32::MAX;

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
mod tests;
