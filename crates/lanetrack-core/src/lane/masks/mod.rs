//! Binary lane-paint masks on the bird's-eye view: white, yellow, paired Sobel-x edges, combined.
//!
//! In the bird's-eye view lane lines are near-vertical bars of known width, so every test here is
//! a horizontal *local* comparison: "is this pixel brighter (or yellower) than the road on BOTH
//! sides of it, a line-width away?". Comparing against the brighter of the two sides rejects step
//! edges (shadow borders, asphalt seams, the edge of a concrete patch), and a contrast relative to
//! the local level (Weber contrast) needs no retuning for shade, bright concrete or dusk.
//!
//! Colour is computed at chroma resolution straight from YUV: the hue and the RGB chroma
//! (`max - min`) of a sample depend only on its (U, V), so one 64 K-entry table per colour space
//! gives them, and HLS lightness/saturation follow from luma plus two offsets from the same table.
//! Masks are 0 / 255 bytes so they can be written out as pictures unchanged.
//!
//! Speed: every per-pixel step is a branch-free loop over equal-length row slices, so the
//! compiler vectorises it. Each such loop is its own function taking slices, so the compiler
//! knows the output aliases no input (inlined into one big function it loses that and keeps the
//! loops scalar), and is compiled a second time for AVX2 (`multiversion`, chosen at run time).
//! Only the pairing of gradient edges is sequential, and it skips eight edge-free columns at a
//! time.

mod chroma;
mod luma;
mod luts;
#[cfg(test)]
mod tests;

use crate::frame::Yuv420;

use super::config::MaskConfig;
use luts::ColorLuts;

/// Value of a set mask pixel.
pub const ON: u8 = 255;

/// Thresholds in the integer units the kernels use, derived once per video from [`MaskConfig`]
/// and the bird's-eye scale.
#[derive(Clone, Debug, PartialEq)]
pub struct MaskParams {
    /// Distance in luma pixels from a pixel to the inner edge of each side window.
    pub gap: usize,
    /// Width of each side window in luma pixels.
    pub window: usize,
    /// Half-width of the road-level window in luma pixels.
    pub road: usize,
    /// Weber contrast in 1/256ths.
    pub white_contrast_q8: u32,
    pub white_min_step: u32,
    /// Saturation thresholds in 1/255ths.
    pub white_max_sat: u32,
    pub yellow_min_sat: u32,
    pub yellow_min_step: i32,
    pub yellow_hue: (f64, f64),
    /// Sobel-x threshold relative to local lightness, in 1/256ths, and its floor.
    pub gradient_contrast_q8: u32,
    pub gradient_min: i32,
}

impl MaskParams {
    /// These thresholds with the absolute floors (`white_min_step`, `yellow_min_step`,
    /// `gradient_min`) multiplied by `f` (the light adaptation's percentile scale); the
    /// contrast ratios are relative already and stay.
    pub fn with_floors_scaled(&self, f: f64) -> MaskParams {
        MaskParams {
            white_min_step: (self.white_min_step as f64 * f).round() as u32,
            yellow_min_step: (self.yellow_min_step as f64 * f).round() as i32,
            gradient_min: (self.gradient_min as f64 * f).round() as i32,
            ..self.clone()
        }
    }

    /// Integer thresholds for a bird's-eye view of `xm_per_px` metres per pixel across.
    pub fn new(cfg: &MaskConfig, xm_per_px: f64) -> Self {
        let px = |m: f64| ((m / xm_per_px).round() as usize).max(1);
        MaskParams {
            gap: px(cfg.line_width_max_m),
            window: px(cfg.side_window_m),
            road: px(cfg.road_window_m),
            white_contrast_q8: (cfg.white_contrast * 256.0).round() as u32,
            white_min_step: cfg.white_min_step.round() as u32,
            white_max_sat: (cfg.white_max_saturation * 255.0).round() as u32,
            yellow_min_sat: (cfg.yellow_min_saturation * 255.0).round() as u32,
            yellow_min_step: cfg.yellow_min_step.round() as i32,
            yellow_hue: (cfg.yellow_hue_min, cfg.yellow_hue_max),
            gradient_contrast_q8: (cfg.gradient_contrast * 256.0).round() as u32,
            gradient_min: cfg.gradient_min.round() as i32,
        }
    }
}

/// The four masks of one bird's-eye frame, `width x height`, 0 or [`ON`].
#[derive(Clone, Debug, Default)]
pub struct Masks {
    pub width: usize,
    pub height: usize,
    pub white: Vec<u8>,
    pub yellow: Vec<u8>,
    pub gradient: Vec<u8>,
    pub combined: Vec<u8>,
}

/// Reused working memory of [`compute_masks`]; allocations happen on the first frame only.
#[derive(Clone, Debug, Default)]
pub struct MaskScratch {
    luts: Option<ColorLuts>,
    prefix: Vec<u32>,
    /// Per column of the current row: road level, and the lightness paint needs above it.
    level: Vec<u32>,
    need: Vec<u32>,
    yb_row: Vec<i32>,
    /// Per chroma sample, 0 or [`ON`]: HLS saturation low enough for white paint.
    low_sat: Vec<u8>,
    /// Per chroma sample, 0 or [`ON`]: yellow paint.
    yellow_c: Vec<u8>,
    /// `low_sat` of the current chroma row widened to luma columns.
    sat_row: Vec<u8>,
    /// 1/n in 1/65536ths for every window length used.
    recip: Vec<u32>,
    /// Per column: `recip` of the length of its road-level window, clipped to the row.
    road_recip: Vec<u32>,
    /// Sobel-x of the current row, columns 1..w-1.
    gx: Vec<i16>,
    /// Per column of the current row: 1 = rising paint edge, 2 = falling, 0 = neither.
    edges: Vec<u8>,
}

/// Compute all masks of the bird's-eye `view` into `out`.
pub fn compute_masks(view: &Yuv420, p: &MaskParams, out: &mut Masks, s: &mut MaskScratch) {
    let (w, h) = (view.width, view.height);
    let n = w * h;
    out.width = w;
    out.height = h;
    // No clearing: the kernels write every byte of every mask.
    for m in [
        &mut out.white,
        &mut out.yellow,
        &mut out.gradient,
        &mut out.combined,
    ] {
        m.resize(n, 0);
    }
    if w == 0 || h == 0 {
        return;
    }
    let rebuild = match &s.luts {
        Some(l) => l.color != view.color || l.hue != p.yellow_hue,
        None => true,
    };
    if rebuild {
        s.luts = Some(ColorLuts::new(view.color, p.yellow_hue));
    }
    let longest = p.window.max(2 * p.road + 1).max(p.gap + 1);
    if s.recip.len() != longest + 1 {
        s.recip = (0..=longest)
            .map(|n| if n == 0 { 0 } else { 65536 / n as u32 })
            .collect();
    }
    chroma::chroma_masks(view, p, s);
    luma::luma_masks(view, p, out, s);
}

/// Mean of `prefix[a..b]` (a window of the row) using the reciprocal table; `None` when empty.
#[inline]
fn window_mean(prefix: &[u32], recip: &[u32], a: usize, b: usize) -> Option<u32> {
    if b <= a {
        return None;
    }
    // sum <= 255·n and recip[n] <= 65536/n, so the product fits in u32.
    Some(((prefix[b] - prefix[a]) * recip[b - a]) >> 16)
}

/// Side windows `[x-gap-window, x-gap)` and `(x+gap, x+gap+window]`, clipped to `0..w`.
#[inline]
fn side_windows(x: usize, w: usize, gap: usize, window: usize) -> ((usize, usize), (usize, usize)) {
    let l1 = x.saturating_sub(gap);
    let l0 = x.saturating_sub(gap + window);
    let r0 = (x + gap + 1).min(w);
    let r1 = (x + gap + 1 + window).min(w);
    ((l0, l1), (r0, r1))
}

/// `out[i] = sum(values[..i])` for `i` in `0..=values.len()`; `out` is one longer than `values`.
fn prefix_sums<T: Copy, S: Copy + Default + std::ops::Add<Output = S>>(
    values: &[T],
    out: &mut [S],
    to: impl Fn(T) -> S,
) {
    let mut acc = S::default();
    out[0] = acc;
    for (o, &v) in out[1..].iter_mut().zip(values) {
        acc = acc + to(v);
        *o = acc;
    }
}
