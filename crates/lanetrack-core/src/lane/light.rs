//! Light adaptation of the bird's-eye luma before the masks: gamma for dark frames, de-hazing
//! for low-contrast ones, CLAHE (contrast-limited adaptive histogram equalisation) for frames
//! lit unevenly (deep shade beside sun, glare), and mask thresholds scaled to the view's own
//! contrast (percentiles) instead of fixed grey levels.
//!
//! The masks already compare each pixel with the road beside it (Weber contrast), which holds in
//! shade and at dusk; what they cannot do without help is find paint whose step above the road
//! is below their absolute floors (`white_min_step`, `gradient_min`): at night, in fog, in the
//! shade of trees or on concrete bleached by glare. Each step here is chosen per frame from the
//! view's histogram, so a sunny highway frame passes through unchanged and costs one sampled
//! histogram.
//!
//! - **gamma**: the median luma below [`DARK_MEDIAN`] → a power curve that takes it to
//!   [`GAMMA_TARGET`];
//! - **de-hazing**: the 1st–99th percentile spread below [`HAZY_SPREAD`] → the dark-channel
//!   prior with one transmission for the view (the bird's-eye view spans a few tens of metres of
//!   road, over which haze hardly changes): airlight `A` = the 99.5th percentile, transmission
//!   `t = 1 − ω·dark/A` from the 1st percentile, and `J = A − (A − I)/t`;
//! - **CLAHE**: tile means across the view that differ by more than [`UNEVEN_RATIO`] (10th to
//!   90th percentile) → 8x8 tiles, clip limit [`CLAHE_CLIP`], on the tiles darker than the
//!   median tile only (the shade); more than [`GLARE_SHARE`] of the view near white → on every
//!   tile;
//! - **percentile thresholds**: a spread (1st–99th percentile, after the steps above) below
//!   [`REFERENCE_SPREAD`] scales the masks' absolute floors down with it (to half at most).
//!
//! Gamma and de-hazing are one lookup table, applied in one pass. Whatever changed the luma, the
//! caller then scales the chroma by the same gain ([`keep_chromaticity`]): the colour tests
//! judge saturation from luma and chroma together, and luma lifted alone reads as paler colour.

use serde::{Deserialize, Serialize};

use crate::stats::upper_median_in_place;

/// When a light-adaptation step runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Adaptive {
    /// Only on frames that need it (see the module documentation for each step's trigger).
    #[default]
    Auto,
    /// On every frame.
    On,
    /// Never.
    Off,
}

impl Adaptive {
    fn runs(self, needed: bool) -> bool {
        match self {
            Adaptive::Auto => needed,
            Adaptive::On => true,
            Adaptive::Off => false,
        }
    }
}

/// Median luma below which a frame is dark (night, tunnel).
pub const DARK_MEDIAN: f64 = 50.0;
/// Where gamma takes the median of a dark frame.
pub const GAMMA_TARGET: f64 = 100.0;
/// 1st–99th percentile spread below which the view is hazy (fog, glare on the windscreen).
pub const HAZY_SPREAD: f64 = 60.0;
/// The dark-channel prior's ω: leave a trace of haze so distant road does not look flat black.
const DEHAZE_OMEGA: f64 = 0.9;
/// Smallest transmission, so a dark floor close to the airlight cannot blow noise up.
const DEHAZE_MIN_T: f64 = 0.25;
/// Tile means (10th to 90th percentile) further apart than this ratio: the view is lit unevenly.
/// Not lower: CLAHE also raises the texture of sunlit concrete, and on the shade of a bridge
/// (about 3x) that texture cost more lines than the shade did.
pub const UNEVEN_RATIO: f64 = 4.0;
/// More than this share of the view at 250 or above: glare has bleached the road.
pub const GLARE_SHARE: f64 = 0.15;
/// CLAHE tiles across and down.
const CLAHE_TILES: usize = 8;
/// CLAHE clip limit, as a multiple of a flat histogram's bin height.
pub const CLAHE_CLIP: f64 = 2.5;
/// The 1st–99th percentile spread below which the masks' absolute floors shrink with the
/// spread: a view dimmer than dusk. The floors guard against noise and texture, which do not
/// dim with the light; at 120 (a well-lit view's spread) a still darkened to 30 %, whose paint
/// still stood 30 levels above the road, had its floors halved and took concrete texture for
/// its right line.
pub const REFERENCE_SPREAD: f64 = 80.0;
/// Sampling stride of the histogram (columns and rows): 1/16 of the pixels is plenty for
/// percentiles and keeps the decision cheap on frames that need nothing.
const SAMPLE_STRIDE: usize = 4;

/// The `[masks]` keys of the light-adaptation steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LightConfig {
    pub gamma: Adaptive,
    pub dehaze: Adaptive,
    pub clahe: Adaptive,
    pub percentile_thresholds: Adaptive,
}

/// What the light adaptation did to one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightReport {
    /// The gamma applied (1 = none).
    pub gamma: f64,
    /// The de-hazing transmission (1 = none).
    pub transmission: f64,
    pub clahe: bool,
    /// The factor applied to the masks' absolute floors (1 = unchanged).
    pub threshold_scale: f64,
}

impl LightReport {
    /// Steps that ran, for `frame --stages` and logs.
    pub fn steps(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.gamma != 1.0 {
            v.push("gamma");
        }
        if self.transmission != 1.0 {
            v.push("dehaze");
        }
        if self.clahe {
            v.push("clahe");
        }
        if self.threshold_scale != 1.0 {
            v.push("percentile thresholds");
        }
        v
    }
}

/// Reused memory of [`adapt`] (tile tables and interpolation weights).
#[derive(Clone, Debug, Default)]
pub struct LightScratch {
    tiles: Vec<u8>,
    cols: Vec<(u16, u16, u16)>,
    /// The luma as it was before the first step that changed it (for [`keep_chromaticity`]).
    pub before: Vec<u8>,
    /// CLAHE's tile means, in tile order.
    means: Vec<f64>,
}

/// A sampled histogram of `y` (`w` wide).
fn sampled_histogram(y: &[u8], w: usize) -> ([u32; 256], u32) {
    let mut hist = [0u32; 256];
    let mut n = 0;
    for row in y.chunks_exact(w).step_by(SAMPLE_STRIDE) {
        for &v in row.iter().step_by(SAMPLE_STRIDE) {
            hist[v as usize] += 1;
            n += 1;
        }
    }
    (hist, n)
}

/// The level below which `q` (0..1) of the histogram lies.
fn percentile(hist: &[u32; 256], n: u32, q: f64) -> f64 {
    let want = (q * n as f64).ceil().max(1.0) as u64;
    let mut acc = 0u64;
    for (v, &c) in hist.iter().enumerate() {
        acc += c as u64;
        if acc >= want {
            return v as f64;
        }
    }
    255.0
}

/// Ratio of the 90th to the 10th percentile of the mean luma of 8x8 tiles (sampled).
fn tile_ratio(y: &[u8], w: usize, h: usize) -> f64 {
    let (tw, th) = (w.div_ceil(CLAHE_TILES), h.div_ceil(CLAHE_TILES));
    let mut sums = [(0u64, 0u64); CLAHE_TILES * CLAHE_TILES];
    for (r, row) in y.chunks_exact(w).enumerate().step_by(SAMPLE_STRIDE) {
        let ty = r / th;
        for (x, &v) in row.iter().enumerate().step_by(SAMPLE_STRIDE) {
            let s = &mut sums[ty * CLAHE_TILES + x / tw];
            s.0 += v as u64;
            s.1 += 1;
        }
    }
    let mut means: Vec<f64> = sums
        .iter()
        .filter(|s| s.1 > 0)
        .map(|s| s.0 as f64 / s.1 as f64)
        .collect();
    if means.len() < 2 {
        return 1.0;
    }
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((means.len() - 1) as f64 * q).round() as usize];
    at(0.9) / at(0.1).max(1.0)
}

/// Adapt the luma plane `y` (`w x h`, the bird's-eye view) to its light, in place; returns what
/// was done (the caller scales the masks' floors by `threshold_scale`). With `trace`, the plane
/// after each step that ran is pushed with the step's name (`frame --stages`).
pub fn adapt(
    y: &mut [u8],
    (w, h): (usize, usize),
    cfg: &LightConfig,
    s: &mut LightScratch,
    mut trace: Option<&mut Vec<(&'static str, Vec<u8>)>>,
) -> LightReport {
    let mut report = LightReport {
        gamma: 1.0,
        transmission: 1.0,
        clahe: false,
        threshold_scale: 1.0,
    };
    if w == 0 || h == 0 || y.len() < w * h {
        return report;
    }
    let (hist, n) = sampled_histogram(&y[..w * h], w);
    let median = percentile(&hist, n, 0.5);
    let (p1, p99, p995) = (
        percentile(&hist, n, 0.01),
        percentile(&hist, n, 0.99),
        percentile(&hist, n, 0.995),
    );
    // Gamma first (it decides the levels the haze test sees), then the haze, as one table.
    let mut lut: [f64; 256] = std::array::from_fn(|v| v as f64);
    if cfg.gamma.runs(median < DARK_MEDIAN) {
        let m = median.clamp(1.0, 254.0) / 255.0;
        let g = ((GAMMA_TARGET / 255.0).ln() / m.ln()).clamp(0.25, 1.0);
        if g < 1.0 {
            report.gamma = g;
            for (v, o) in lut.iter_mut().enumerate() {
                *o = 255.0 * (v as f64 / 255.0).powf(g);
            }
        }
    }
    let gamma_lut = lut;
    let map = |lut: &[f64; 256], v: f64| lut[v as usize];
    let (q1, q99, airlight) = (map(&lut, p1), map(&lut, p99), map(&lut, p995));
    if cfg.dehaze.runs(q99 - q1 < HAZY_SPREAD) && airlight > 0.0 {
        let t = (1.0 - DEHAZE_OMEGA * q1 / airlight).clamp(DEHAZE_MIN_T, 1.0);
        if t < 1.0 {
            report.transmission = t;
            for o in lut.iter_mut() {
                *o = airlight - (airlight - *o) / t;
            }
        }
    }
    let table = |lut: &[f64; 256]| -> [u8; 256] {
        std::array::from_fn(|v| lut[v].round().clamp(0.0, 255.0) as u8)
    };
    let remapped = |t: &[u8; 256], y: &[u8]| y.iter().map(|&v| t[v as usize]).collect();
    if let Some(t) = trace.as_deref_mut() {
        // Each step's own picture: gamma alone, then gamma and haze (what the masks get).
        if report.gamma != 1.0 {
            t.push(("gamma", remapped(&table(&gamma_lut), &y[..w * h])));
        }
        if report.transmission != 1.0 {
            t.push(("dehaze", remapped(&table(&lut), &y[..w * h])));
        }
    }
    if report.gamma != 1.0 || report.transmission != 1.0 {
        s.before.clear();
        s.before.extend_from_slice(&y[..w * h]);
        let table = table(&lut);
        for v in y[..w * h].iter_mut() {
            *v = table[*v as usize];
        }
    }
    let spread = map(&lut, p99).clamp(0.0, 255.0) - map(&lut, p1).clamp(0.0, 255.0);
    let glare = hist[250..].iter().sum::<u32>() as f64 > GLARE_SHARE * n as f64;
    let uneven = || tile_ratio(&y[..w * h], w, h) > UNEVEN_RATIO;
    let needed = cfg.clahe == Adaptive::Auto && (glare || uneven());
    if cfg.clahe.runs(needed) {
        // Shade beside sun: only the shaded tiles need lifting. Equalising the sunlit ones too
        // raised the texture of bright concrete into line-like blobs (Udacity's test4 with a
        // band of shade near the car: the right line drawn 33 px off). Glare bleaches the lit
        // road itself, so then every tile is equalised.
        let shade_only = !glare;
        if report.gamma == 1.0 && report.transmission == 1.0 {
            s.before.clear();
            s.before.extend_from_slice(&y[..w * h]);
        }
        clahe(&mut y[..w * h], w, h, shade_only, s);
        report.clahe = true;
        if let Some(t) = trace {
            t.push(("clahe", y[..w * h].to_vec()));
        }
    }
    // CLAHE spreads every tile over the whole range: the floors then need no scaling.
    if !report.clahe && cfg.percentile_thresholds.runs(spread < REFERENCE_SPREAD) {
        report.threshold_scale = (spread / REFERENCE_SPREAD).clamp(0.5, 1.0);
    }
    report
}

impl LightReport {
    /// Whether any step changed the luma (then [`LightScratch::before`] holds it as it was).
    pub fn changed_luma(&self) -> bool {
        self.gamma != 1.0 || self.transmission != 1.0 || self.clahe
    }
}

/// Scale each chroma sample's distance from grey by the gain the light adaptation gave the
/// luma of its 2x2 pixels (`before` → `view.y`), so the colour tests see the saturation the
/// camera recorded. Brightening luma alone would make every colour look paler: yellow paint
/// at dusk fell below the yellow test's saturation, and grey asphalt passed the white test's
/// "low saturation" more easily (on Udacity's stills darkened to 30 %, lines drawn up to 49 px
/// off the paint).
pub fn keep_chromaticity(before: &[u8], view: &mut crate::frame::Yuv420) {
    let (w, h) = (view.width, view.height);
    let (cw, ch) = (view.chroma_width(), view.chroma_height());
    if before.len() < w * h || w == 0 || h == 0 {
        return;
    }
    for cy in 0..ch {
        let rows = [(2 * cy).min(h - 1), (2 * cy + 1).min(h - 1)];
        for cx in 0..cw {
            let cols = [(2 * cx).min(w - 1), (2 * cx + 1).min(w - 1)];
            let (mut b, mut a) = (0u32, 0u32);
            for r in rows {
                for c in cols {
                    b += u32::from(before[r * w + c]);
                    a += u32::from(view.y[r * w + c]);
                }
            }
            // +8 (two levels a pixel): black stays black instead of dividing by nothing.
            let gain = ((a + 8) as f32 / (b + 8) as f32).min(8.0);
            if gain == 1.0 {
                continue;
            }
            let i = cy * cw + cx;
            for plane in [&mut view.u, &mut view.v] {
                let d = f32::from(plane[i]) - 128.0;
                plane[i] = (128.0 + d * gain).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}

/// Contrast-limited adaptive histogram equalisation of `y` in place: each of 8x8 tiles gets an
/// equalising table from its clipped histogram, and each pixel blends the tables of the four
/// tiles whose centres surround it (bilinear), so no tile border shows. With `shade_only`,
/// tiles whose mean is at or above the median tile mean keep their levels (an identity table,
/// blended like the others), so only the darker half of the view is equalised.
pub fn clahe(y: &mut [u8], w: usize, h: usize, shade_only: bool, s: &mut LightScratch) {
    let (nx, ny) = (CLAHE_TILES.min(w), CLAHE_TILES.min(h));
    let (tw, th) = (w.div_ceil(nx), h.div_ceil(ny));
    s.tiles.resize(nx * ny * 256, 0);
    s.means.clear();
    for ty in 0..ny {
        for tx in 0..nx {
            let (x0, x1) = (tx * tw, ((tx + 1) * tw).min(w));
            let (y0, y1) = (ty * th, ((ty + 1) * th).min(h));
            let mut hist = [0u32; 256];
            let mut sum = 0u64;
            for row in y[y0 * w..y1 * w].chunks_exact(w) {
                for &v in &row[x0..x1] {
                    hist[v as usize] += 1;
                    sum += u64::from(v);
                }
            }
            let npx = ((x1 - x0) * (y1 - y0)).max(1) as u32;
            s.means.push(sum as f64 / f64::from(npx));
            let limit = ((CLAHE_CLIP * npx as f64 / 256.0).ceil() as u32).max(1);
            let mut excess = 0u32;
            for c in hist.iter_mut() {
                excess += c.saturating_sub(limit);
                *c = (*c).min(limit);
            }
            // The clipped counts go back evenly over every bin (the remainder at a stride), so
            // a flat tile maps to about itself.
            let (add, rest) = (excess / 256, (excess % 256) as usize);
            for i in 0..rest {
                hist[i * 256 / rest] += 1;
            }
            let table = &mut s.tiles[(ty * nx + tx) * 256..][..256];
            let mut acc = 0u32;
            for (v, c) in hist.iter().enumerate() {
                acc += c + add;
                table[v] = ((acc as u64 * 255) / npx as u64).min(255) as u8;
            }
        }
    }
    if shade_only {
        let mut sorted = s.means.clone();
        let median = upper_median_in_place(&mut sorted).unwrap_or(0.0);
        for (t, &m) in s.means.iter().enumerate() {
            if m >= median {
                for (v, o) in s.tiles[t * 256..][..256].iter_mut().enumerate() {
                    *o = v as u8;
                }
            }
        }
    }
    // Per column: the two tiles whose centres bracket it and the weight of the second (1/256).
    let bracket = |i: usize, size: usize, n: usize| -> (u16, u16, u16) {
        let f = ((i as f64 + 0.5) / size as f64 - 0.5).clamp(0.0, (n - 1) as f64);
        let a = f.floor() as usize;
        let b = (a + 1).min(n - 1);
        (a as u16, b as u16, ((f - a as f64) * 256.0).round() as u16)
    };
    s.cols.clear();
    s.cols.extend((0..w).map(|x| bracket(x, tw, nx)));
    for (r, row) in y.chunks_exact_mut(w).enumerate().take(h) {
        let (a, b, wy) = bracket(r, th, ny);
        let (ta, tb) = (a as usize * nx * 256, b as usize * nx * 256);
        let wy = wy as u32;
        for (v, &(ca, cb, wx)) in row.iter_mut().zip(&s.cols) {
            let (ca, cb, wx) = (ca as usize * 256, cb as usize * 256, wx as u32);
            let i = *v as usize;
            let t = &s.tiles;
            let top = t[ta + ca + i] as u32 * (256 - wx) + t[ta + cb + i] as u32 * wx;
            let bot = t[tb + ca + i] as u32 * (256 - wx) + t[tb + cb + i] as u32 * wx;
            *v = ((top * (256 - wy) + bot * wy + (1 << 15)) >> 16) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 256;
    const H: usize = 256;

    /// Road at `road` with stripes of `paint` at columns 80..92 and 176..188, and a small
    /// fixed texture (±3) so the histograms are not single spikes.
    fn road(road: u8, paint: u8) -> Vec<u8> {
        let mut y = vec![0u8; W * H];
        for (r, row) in y.chunks_exact_mut(W).enumerate() {
            for (x, v) in row.iter_mut().enumerate() {
                let base = if (80..92).contains(&x) || (176..188).contains(&x) {
                    paint
                } else {
                    road
                };
                *v = base
                    .saturating_add(((x * 7 + r * 13) % 7) as u8)
                    .saturating_sub(3);
            }
        }
        y
    }

    fn auto() -> LightConfig {
        LightConfig::default()
    }

    fn mean(y: &[u8], cols: std::ops::Range<usize>) -> f64 {
        let (mut s, mut n) = (0.0, 0.0);
        for row in y.chunks_exact(W) {
            for &v in &row[cols.clone()] {
                s += v as f64;
                n += 1.0;
            }
        }
        s / n
    }

    #[test]
    fn a_well_lit_road_passes_unchanged() {
        let mut y = road(100, 230);
        let before = y.clone();
        let r = adapt(&mut y, (W, H), &auto(), &mut LightScratch::default(), None);
        assert_eq!(r.steps(), Vec::<&str>::new());
        assert_eq!(y, before);
    }

    #[test]
    fn a_dark_road_is_brightened_and_its_paint_step_grows() {
        let gamma_only = LightConfig {
            dehaze: Adaptive::Off,
            ..auto()
        };
        let mut y = road(20, 45);
        let r = adapt(
            &mut y,
            (W, H),
            &gamma_only,
            &mut LightScratch::default(),
            None,
        );
        assert!(r.gamma < 1.0, "{r:?}");
        let (road_level, paint) = (mean(&y, 0..60), mean(&y, 82..90));
        assert!(
            (85.0..=115.0).contains(&road_level),
            "median to ~100: {road_level}"
        );
        assert!(
            paint - road_level > 30.0,
            "step 25 before: {road_level} -> {paint}"
        );
        // With the haze step too (auto), the step only grows.
        let mut y = road(20, 45);
        let mut trace = Vec::new();
        adapt(
            &mut y,
            (W, H),
            &auto(),
            &mut LightScratch::default(),
            Some(&mut trace),
        );
        assert!(mean(&y, 82..90) - mean(&y, 0..60) > 30.0);
        let names: Vec<_> = trace.iter().map(|t| t.0).collect();
        assert_eq!(names, ["gamma", "dehaze"], "one picture per step");
        assert_eq!(trace[1].1, y, "the last picture is what the masks get");
        // Forced off: nothing happens.
        let mut y = road(20, 45);
        let before = y.clone();
        let off = LightConfig {
            gamma: Adaptive::Off,
            dehaze: Adaptive::Off,
            clahe: Adaptive::Off,
            percentile_thresholds: Adaptive::Off,
        };
        let r = adapt(&mut y, (W, H), &off, &mut LightScratch::default(), None);
        assert_eq!(r.steps(), Vec::<&str>::new());
        assert_eq!(y, before);
    }

    #[test]
    fn a_hazy_road_is_stretched_from_its_airlight() {
        // Fog: everything pulled towards a bright airlight, paint 15 levels above the road.
        let mut y = road(170, 185);
        let r = adapt(&mut y, (W, H), &auto(), &mut LightScratch::default(), None);
        assert!(r.transmission < 1.0, "{r:?}");
        let step = mean(&y, 82..90) - mean(&y, 0..60);
        assert!(step > 40.0, "step {step}");
    }

    #[test]
    fn deep_shade_beside_sun_gets_clahe_and_shaded_paint_stands_out() {
        // Left half in deep shade (road 30, paint 45), right half in sun (road 150, paint 230).
        let mut y = road(150, 230);
        let shade = road(30, 45);
        for (row, s) in y.chunks_exact_mut(W).zip(shade.chunks_exact(W)) {
            row[..128].copy_from_slice(&s[..128]);
        }
        let before = mean(&y, 82..90) - mean(&y, 30..60);
        let cfg = LightConfig {
            gamma: Adaptive::Off,
            ..auto()
        };
        let r = adapt(&mut y, (W, H), &cfg, &mut LightScratch::default(), None);
        assert!(r.clahe, "{r:?}");
        let after = mean(&y, 82..90) - mean(&y, 30..60);
        assert!(after > 1.3 * before, "shaded step {before} -> {after}");
        assert!(
            mean(&y, 178..186) > mean(&y, 200..240) + 20.0,
            "sunlit paint above its road"
        );
    }

    #[test]
    fn a_low_contrast_view_scales_the_floors_down() {
        let mut y = road(100, 160);
        let cfg = LightConfig {
            dehaze: Adaptive::Off,
            ..auto()
        };
        let r = adapt(&mut y, (W, H), &cfg, &mut LightScratch::default(), None);
        assert!(r.threshold_scale < 1.0 && r.threshold_scale >= 0.5, "{r:?}");
    }

    #[test]
    fn clahe_keeps_a_flat_picture_flat_and_a_ramp_rising() {
        let mut y: Vec<u8> = (0..W * H).map(|i| ((i % W) / 4) as u8 + 60).collect();
        let mut s = LightScratch::default();
        clahe(&mut y, W, H, false, &mut s);
        // Neighbours blend the tables of their tiles with slightly different weights, so equal
        // inputs may come out a level or two apart; the ramp still rises across the row.
        for row in y.chunks_exact(W) {
            assert!(row.windows(2).all(|p| p[0] <= p[1] + 2), "rising: {row:?}");
            assert!(row[W - 1] as i32 - row[0] as i32 > 40, "{row:?}");
        }
        let mut flat = vec![90u8; W * H];
        clahe(&mut flat, W, H, false, &mut s);
        assert!(flat.iter().all(|&v| v == flat[0]));
    }
}
