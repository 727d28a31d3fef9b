//! The bilinear sampling both table kinds share: a source position resolved to its 2x2
//! footprint, and the fixed-point blend of that footprint.
//!
//! A leaf of its own so that the per-pixel table (`mod.rs`), the grid (`grid`) and the AVX2
//! spans (`simd`) all call one formula without importing each other: the grid and the SIMD
//! spans must round exactly as the per-pixel table does.

/// Weights are in 1/256ths: enough precision for 8-bit samples, and `u16` keeps an entry at 8 bytes.
pub(super) const ONE: u32 = 256;

/// A source position resolved to its 2x2 footprint: top-left sample and weights in 1/256ths.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Sample {
    pub(super) x0: u32,
    pub(super) y0: u32,
    pub(super) fx: u16,
    pub(super) fy: u16,
}

/// Bilinear sample of the 2x2 block whose top-left is `src[i]` (the row below at
/// `src[i + stride]`), weights in 1/256ths.
#[inline(always)]
pub(super) fn blend(src: &[u8], stride: usize, i: usize, fx: u32, fy: u32) -> u8 {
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
pub(super) fn sample_at(sx: f64, sy: f64, w: usize, h: usize) -> Option<Sample> {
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
