//! Precomputed bilinear remap tables: "for each output pixel, where to sample in the source".
//!
//! Undistortion and the bird's-eye warp are both geometric maps that do not change during a video,
//! so they are evaluated once per video into a [`RemapTable`] and applied per frame as a table
//! lookup with fixed-point bilinear weights. Maps compose before tabulation (bird's-eye pixel →
//! undistorted pixel → distorted source pixel), so any chain costs one lookup per output pixel.
//!
//! Written by hand rather than taken from `imageproc`: its warps evaluate the projection per pixel
//! and work on packed RGB, while we need a cached table over planar YUV with caller-owned output.

use crate::frame::Yuv420;

/// Weights are in 1/256ths: enough precision for 8-bit samples, and `u16` keeps an entry at 8 bytes.
const ONE: u32 = 256;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Entry {
    /// Index of the top-left source sample, or `OUTSIDE`.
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
    entries: Vec<Entry>,
}

impl RemapTable {
    /// Tabulate `map(x, y) -> (sx, sy)` (pixel-centre coordinates: sample `(0, 0)` is the centre of
    /// the first pixel) for every output pixel. Positions more than half a pixel outside the source
    /// are marked outside and filled with the fill value when applied; non-finite ones likewise.
    pub fn from_fn(
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        mut map: impl FnMut(f64, f64) -> (f64, f64),
    ) -> Self {
        let mut entries = Vec::with_capacity(out_w * out_h);
        for y in 0..out_h {
            for x in 0..out_w {
                let (sx, sy) = map(x as f64, y as f64);
                entries.push(entry_for(sx, sy, src_w, src_h));
            }
        }
        RemapTable {
            out_w,
            out_h,
            src_w,
            src_h,
            entries,
        }
    }

    /// The table a half-resolution (4:2:0 chroma) plane needs for the same geometric map:
    /// chroma sample `(x, y)` sits at luma position `(2x + 0.5, 2y + 0.5)` (MPEG-1/JPEG siting,
    /// centred; the quarter-pixel difference to MPEG-2 siting is below what lane drawing shows).
    pub fn for_chroma(
        out_w: usize,
        out_h: usize,
        src_w: usize,
        src_h: usize,
        mut luma_map: impl FnMut(f64, f64) -> (f64, f64),
    ) -> Self {
        let (ow, oh) = (out_w.div_ceil(2), out_h.div_ceil(2));
        let (sw, sh) = (src_w.div_ceil(2), src_h.div_ceil(2));
        Self::from_fn(ow, oh, sw, sh, |x, y| {
            let (sx, sy) = luma_map(2.0 * x + 0.5, 2.0 * y + 0.5);
            ((sx - 0.5) / 2.0, (sy - 0.5) / 2.0)
        })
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
        assert_eq!(dst.len(), self.out_w * self.out_h, "remap destination size");
        let w = self.src_w;
        for (d, e) in dst.iter_mut().zip(&self.entries) {
            if e.idx == OUTSIDE {
                *d = fill;
                continue;
            }
            let i = e.idx as usize;
            // `entry_for` guarantees i + w + 1 is in bounds, so these index checks never fire;
            // slicing once lets the compiler drop three of the four.
            let top = &src[i..i + 2];
            let bot = &src[i + w..i + w + 2];
            let (fx, fy) = (e.fx as u32, e.fy as u32);
            let t = top[0] as u32 * (ONE - fx) + top[1] as u32 * fx;
            let b = bot[0] as u32 * (ONE - fx) + bot[1] as u32 * fx;
            *d = ((t * (ONE - fy) + b * fy + ONE * ONE / 2) >> 16) as u8;
        }
    }
}

fn entry_for(sx: f64, sy: f64, w: usize, h: usize) -> Entry {
    let outside = Entry {
        idx: OUTSIDE,
        fx: 0,
        fy: 0,
    };
    if !(sx.is_finite() && sy.is_finite()) || w < 2 || h < 2 {
        return outside;
    }
    if sx < -0.5 || sy < -0.5 || sx > w as f64 - 0.5 || sy > h as f64 - 0.5 {
        return outside;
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
    Entry {
        idx: (y0 * w + x0) as u32,
        fx: fx as u16,
        fy: fy as u16,
    }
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

    /// Remap `src` into `dst`, reshaping `dst` to the table's output size. Outside pixels are black.
    pub fn apply(&self, src: &Yuv420, dst: &mut Yuv420) {
        let (w, h) = self.luma.out_size();
        dst.reshape(w, h);
        dst.color = src.color;
        let black = if src.color.full_range { 0 } else { 16 };
        self.luma.apply(&src.y, &mut dst.y, black);
        self.chroma.apply(&src.u, &mut dst.u, 128);
        self.chroma.apply(&src.v, &mut dst.v, 128);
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
}
