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

use crate::color::ColorInfo;
use crate::frame::Yuv420;

use super::config::MaskConfig;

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

/// What a (U, V) pair means in RGB, independent of luma.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct ChromaEntry {
    /// max(R,G,B) - Y and min(R,G,B) - Y, in 0..255 RGB units.
    hi: i16,
    lo: i16,
    /// Yellowness (R+G)/2 - B, in RGB units.
    yb: i16,
    /// Hue inside the configured yellow range.
    yellow_hue: bool,
}

/// Per-colour-space tables: built on the first frame and again only if the colour space changes.
#[derive(Clone, Debug)]
struct ColorLuts {
    color: ColorInfo,
    hue: (f64, f64),
    /// Luma code value → full-scale luma 0..255.
    luma: [i16; 256],
    chroma: Vec<ChromaEntry>,
}

impl ColorLuts {
    fn new(color: ColorInfo, hue: (f64, f64)) -> Self {
        let (kr, kb) = color.matrix.kr_kb();
        let (kr, kb) = (kr as f64, kb as f64);
        let kg = 1.0 - kr - kb;
        let (off, ys, cs) = if color.full_range {
            (0.0, 255.0, 255.0)
        } else {
            (16.0, 219.0, 224.0)
        };
        let mut luma = [0i16; 256];
        for (i, l) in luma.iter_mut().enumerate() {
            *l = ((i as f64 - off) * 255.0 / ys).round() as i16;
        }
        let mut chroma = Vec::with_capacity(65536);
        for u in 0..256 {
            for v in 0..256 {
                let pb = (u as f64 - 128.0) / cs;
                let pr = (v as f64 - 128.0) / cs;
                let dr = 2.0 * (1.0 - kr) * pr * 255.0;
                let db = 2.0 * (1.0 - kb) * pb * 255.0;
                let dg = -(kr * dr + kb * db) / kg;
                let hi = dr.max(dg).max(db);
                let lo = dr.min(dg).min(db);
                let h = hue_degrees(dr, dg, db, hi, lo);
                chroma.push(ChromaEntry {
                    hi: hi.round() as i16,
                    lo: lo.round() as i16,
                    yb: ((dr + dg) / 2.0 - db).round() as i16,
                    yellow_hue: hi - lo > 0.5 && h >= hue.0 && h <= hue.1,
                });
            }
        }
        ColorLuts {
            color,
            hue,
            luma,
            chroma,
        }
    }
}

/// HSV/HLS hue in degrees of an RGB triple whose max and min are given.
fn hue_degrees(r: f64, g: f64, b: f64, max: f64, min: f64) -> f64 {
    let c = max - min;
    if c <= 0.0 {
        return 0.0;
    }
    let h = if max == r {
        ((g - b) / c).rem_euclid(6.0)
    } else if max == g {
        (b - r) / c + 2.0
    } else {
        (r - g) / c + 4.0
    };
    60.0 * h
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
    yb_prefix: Vec<i32>,
    yb_row: Vec<i16>,
    /// Per chroma sample: HLS saturation low enough for white paint.
    low_sat: Vec<bool>,
    /// Per chroma sample: yellow paint.
    yellow_c: Vec<bool>,
    /// 1/n in 1/65536ths for every window length used.
    recip: Vec<u32>,
    /// Sobel-x of the current row, columns 1..w-1.
    gx: Vec<i32>,
}

/// Compute all masks of the bird's-eye `view` into `out`.
pub fn compute_masks(view: &Yuv420, p: &MaskParams, out: &mut Masks, s: &mut MaskScratch) {
    let (w, h) = (view.width, view.height);
    let n = w * h;
    out.width = w;
    out.height = h;
    for m in [
        &mut out.white,
        &mut out.yellow,
        &mut out.gradient,
        &mut out.combined,
    ] {
        m.clear();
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
    chroma_masks(view, p, s);
    luma_masks(view, p, out, s);
    for (((c, &wv), &yv), &gv) in out
        .combined
        .iter_mut()
        .zip(&out.white)
        .zip(&out.yellow)
        .zip(&out.gradient)
    {
        *c = wv | yv | gv;
    }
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

/// Mean of the road-level window `[x-road, x+road]`, clipped to the row.
#[inline]
fn road_level(prefix: &[u32], recip: &[u32], x: usize, w: usize, p: &MaskParams) -> u32 {
    let a = x.saturating_sub(p.road);
    let b = (x + p.road + 1).min(w);
    window_mean(prefix, recip, a, b).unwrap_or(0)
}

/// Saturation and yellow tests at chroma resolution into `s.low_sat` / `s.yellow_c`.
fn chroma_masks(view: &Yuv420, p: &MaskParams, s: &mut MaskScratch) {
    let (w, h) = (view.width, view.height);
    let (cw, ch) = (view.chroma_width(), view.chroma_height());
    let luts = s.luts.as_ref().expect("built above");
    s.low_sat.clear();
    s.low_sat.resize(cw * ch, false);
    s.yellow_c.clear();
    s.yellow_c.resize(cw * ch, false);
    s.yb_row.resize(cw, 0);
    s.yb_prefix.resize(cw + 1, 0);
    // Chroma side windows are half as wide as the luma ones.
    let gap = p.gap.div_ceil(2);
    let window = p.window.div_ceil(2).max(1);
    for cy in 0..ch {
        let y0 = (2 * cy).min(h - 1);
        let y1 = (2 * cy + 1).min(h - 1);
        let row0 = &view.y[y0 * w..(y0 + 1) * w];
        let row1 = &view.y[y1 * w..(y1 + 1) * w];
        let urow = &view.u[cy * cw..(cy + 1) * cw];
        let vrow = &view.v[cy * cw..(cy + 1) * cw];
        let low_sat = &mut s.low_sat[cy * cw..(cy + 1) * cw];
        let yellow = &mut s.yellow_c[cy * cw..(cy + 1) * cw];
        for cx in 0..cw {
            let x0 = (2 * cx).min(w - 1);
            let x1 = (2 * cx + 1).min(w - 1);
            let ym =
                (row0[x0] as u32 + row0[x1] as u32 + row1[x0] as u32 + row1[x1] as u32 + 2) / 4;
            let e = luts.chroma[(urow[cx] as usize) << 8 | vrow[cx] as usize];
            let l = luts.luma[ym as usize] as i32;
            let max = (l + e.hi as i32).clamp(0, 255) as u32;
            let min = (l + e.lo as i32).clamp(0, 255) as u32;
            let c = max - min;
            // HLS: S = C / (1 - |2L - 1|); with L2 = max + min in 0..=510 the denominator is
            // 255 - |L2 - 255|. Compared by cross-multiplying, so no division per sample.
            let denom = 255 - (max + min).abs_diff(255);
            let sat_num = c * 255;
            low_sat[cx] = sat_num <= p.white_max_sat * denom;
            yellow[cx] = e.yellow_hue && denom > 0 && sat_num >= p.yellow_min_sat * denom;
            s.yb_row[cx] = e.yb;
        }
        // Yellow paint must also be yellower than the road on both sides of it.
        prefix_sums(&s.yb_row, &mut s.yb_prefix, |v| v as i32);
        for (cx, yel) in yellow.iter_mut().enumerate() {
            if !*yel {
                continue;
            }
            let ((l0, l1), (r0, r1)) = side_windows(cx, cw, gap, window);
            let mean = |a: usize, b: usize| {
                (b > a).then(|| (s.yb_prefix[b] - s.yb_prefix[a]) / (b - a) as i32)
            };
            let around = mean(l0, l1).zip(mean(r0, r1)).map(|(a, b)| a.max(b));
            *yel = match around {
                Some(m) => s.yb_row[cx] as i32 - m >= p.yellow_min_step,
                None => false,
            };
        }
    }
}

/// White (local lightness contrast) and paired-gradient masks at luma resolution; also expands
/// the chroma-resolution yellow mask.
fn luma_masks(view: &Yuv420, p: &MaskParams, out: &mut Masks, s: &mut MaskScratch) {
    let (w, h) = (view.width, view.height);
    let cw = view.chroma_width();
    s.prefix.resize(w + 1, 0);
    s.level.resize(w, 0);
    s.need.resize(w, 0);
    // Only columns whose two side windows are whole: a one-sided comparison cannot tell a line
    // from the bright side of a step edge. Window lengths are then constant, so the means need
    // no table lookup. (Lines that close to the view's edge are outside any plausible lane.)
    let (x_lo, x_hi) = (p.gap + p.window, w.saturating_sub(p.gap + p.window));
    let rw = s.recip[p.window];
    for y in 0..h {
        let row = &view.y[y * w..(y + 1) * w];
        prefix_sums(row, &mut s.prefix[..w + 1], u32::from);
        let prefix = &s.prefix[..w + 1];
        // Road level and the lightness a paint pixel needs above it, once per column.
        // Interior columns have the full window (a constant length, so no table lookup and the
        // loop vectorises); only the borders need the clipped form.
        let (r_lo, r_hi) = (
            p.road.min(w),
            w.saturating_sub(p.road + 1).max(p.road.min(w)),
        );
        let rr = s.recip[2 * p.road + 1];
        for x in (0..r_lo).chain(r_hi..w) {
            s.level[x] = road_level(prefix, &s.recip, x, w, p);
        }
        for (x, lv) in s.level[r_lo..r_hi].iter_mut().enumerate() {
            let x = x + r_lo;
            *lv = ((prefix[x + p.road + 1] - prefix[x - p.road]) * rr) >> 16;
        }
        for (nd, &l) in s.need.iter_mut().zip(s.level.iter()) {
            *nd = l + p.white_min_step.max((l * p.white_contrast_q8) >> 8);
        }
        let cy = y / 2;
        let low_sat = &s.low_sat[cy * cw..(cy + 1) * cw];
        let yellow_c = &s.yellow_c[cy * cw..(cy + 1) * cw];
        let white = &mut out.white[y * w..(y + 1) * w];
        let yellow = &mut out.yellow[y * w..(y + 1) * w];
        // Each chroma sample covers two columns; branch-free so it vectorises.
        for (pair, &c) in yellow.chunks_mut(2).zip(yellow_c) {
            pair.fill(if c { ON } else { 0 });
        }
        for x in x_lo..x_hi {
            let v = row[x] as u32;
            if v < s.need[x] || !low_sat[x / 2] {
                continue;
            }
            let ml = ((prefix[x - p.gap] - prefix[x - p.gap - p.window]) * rw) >> 16;
            let mr = ((prefix[x + p.gap + 1 + p.window] - prefix[x + p.gap + 1]) * rw) >> 16;
            let m = ml.max(mr);
            if v >= m + p.white_min_step.max((m * p.white_contrast_q8) >> 8) {
                white[x] = ON;
            }
        }
        if y == 0 || y + 1 == h || w < 3 {
            continue;
        }
        // Sobel-x; a painted line is a rising edge followed, within the widest line width, by a
        // falling edge. Seams and shadow borders are single edges; cracks fall then rise.
        let up = &view.y[(y - 1) * w..y * w];
        let down = &view.y[(y + 1) * w..(y + 2) * w];
        let grad = &mut out.gradient[y * w..(y + 1) * w];
        // The whole row's Sobel-x first, over equal-length shifted slices so the compiler
        // vectorises it (no branch, no index checks); the edge pairing below is branchy and
        // mostly skips.
        sobel_x_row(up, row, down, &mut s.gx);
        let mut last_rise: Option<usize> = None;
        for x in 1..w - 1 {
            let gx = s.gx[x - 1];
            if gx.unsigned_abs() < p.gradient_min as u32 {
                continue;
            }
            let level = s.level[x];
            let thr = p
                .gradient_min
                .max(((level * p.gradient_contrast_q8) >> 8) as i32);
            if gx >= thr {
                last_rise = Some(x);
            } else if gx <= -thr {
                if let Some(r) = last_rise {
                    // The bar between the edges must rise above the road level too (clean
                    // concrete between two stains has the same pair of edges).
                    if x - r <= p.gap {
                        let bar = window_mean(prefix, &s.recip, r, x + 1).unwrap_or(0);
                        if bar >= s.need[(r + x) / 2] {
                            grad[r..=x].fill(ON);
                        }
                    }
                    last_rise = None;
                }
            }
        }
    }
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

/// Sobel-x of the middle row for columns `1..w-1` into `out[0..w-2]`.
fn sobel_x_row(up: &[u8], row: &[u8], down: &[u8], out: &mut Vec<i32>) {
    let n = row.len().saturating_sub(2);
    out.resize(n, 0);
    let (ul, ur) = (&up[..n], &up[2..2 + n]);
    let (rl, rr) = (&row[..n], &row[2..2 + n]);
    let (dl, dr) = (&down[..n], &down[2..2 + n]);
    let out = &mut out[..n];
    for i in 0..n {
        out[i] = (ur[i] as i32 - ul[i] as i32)
            + 2 * (rr[i] as i32 - rl[i] as i32)
            + (dr[i] as i32 - dl[i] as i32);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::{Matrix, Rgb};

    const FULL: ColorInfo = ColorInfo {
        matrix: Matrix::Bt601,
        full_range: true,
    };

    fn params() -> MaskParams {
        MaskParams {
            gap: 3,
            window: 3,
            road: 7,
            ..MaskParams::new(&MaskConfig::default(), 0.1)
        }
    }

    /// A `w x 4` frame whose columns have the given RGB colours.
    fn frame_from_columns(cols: &[Rgb]) -> Yuv420 {
        let w = cols.len();
        let mut f = Yuv420::new(w, 4, FULL);
        let cw = f.chroma_width();
        for y in 0..4 {
            for (x, &c) in cols.iter().enumerate() {
                let yuv = FULL.yuv_from_rgb(c);
                f.y[y * w + x] = yuv.y;
                f.u[(y / 2) * cw + x / 2] = yuv.u;
                f.v[(y / 2) * cw + x / 2] = yuv.v;
            }
        }
        f
    }

    fn run(f: &Yuv420) -> Masks {
        let mut m = Masks::default();
        compute_masks(f, &params(), &mut m, &mut MaskScratch::default());
        m
    }

    fn row(m: &[u8], w: usize) -> String {
        m[w..2 * w]
            .iter()
            .map(|&v| if v == ON { '#' } else { '.' })
            .collect()
    }

    const ROAD: Rgb = Rgb(60, 60, 60);
    const WHITE: Rgb = Rgb(200, 200, 200);
    const YELLOW: Rgb = Rgb(220, 180, 40);

    #[test]
    fn white_bar_on_dark_road() {
        let mut cols = vec![ROAD; 16];
        cols[8] = WHITE;
        cols[9] = WHITE;
        let m = run(&frame_from_columns(&cols));
        assert_eq!(row(&m.white, 16), "........##......");
        assert_eq!(row(&m.yellow, 16), "................");
        assert!(m.gradient[16 + 8] == ON && m.gradient[16 + 9] == ON);
        assert_eq!(m.combined[16 + 8], ON);
    }

    #[test]
    fn dim_bar_at_dusk_is_still_found() {
        // Everything four times darker: Weber contrast is unchanged.
        let mut cols = vec![Rgb(15, 15, 15); 16];
        cols[8] = Rgb(50, 50, 50);
        cols[9] = Rgb(50, 50, 50);
        let m = run(&frame_from_columns(&cols));
        assert_eq!(row(&m.white, 16), "........##......");
    }

    #[test]
    fn step_edge_is_not_a_line() {
        // Shadow border / asphalt seam: dark left half, bright right half.
        let cols: Vec<Rgb> = (0..16).map(|x| if x < 8 { ROAD } else { WHITE }).collect();
        let m = run(&frame_from_columns(&cols));
        assert_eq!(row(&m.combined, 16), "................");
    }

    #[test]
    fn concrete_between_two_stains_is_not_a_line() {
        // Stains as wide as gap + side window fool the two-sided test; the road level (here over
        // 61 px, of which the stains cover a fifth) does not.
        let mut cols = vec![Rgb(190, 190, 190); 64];
        for x in (24..30).chain(32..38) {
            cols[x] = Rgb(110, 110, 110);
        }
        let f = frame_from_columns(&cols);
        let mut m = Masks::default();
        let p = MaskParams {
            road: 30,
            ..params()
        };
        compute_masks(&f, &p, &mut m, &mut MaskScratch::default());
        assert_eq!(m.white[64 + 30..64 + 32], [0, 0]);
        assert_eq!(m.gradient[64 + 30..64 + 32], [0, 0]);
    }

    #[test]
    fn dark_crack_is_not_a_line() {
        let mut cols = vec![Rgb(150, 150, 150); 16];
        cols[8] = Rgb(40, 40, 40);
        let m = run(&frame_from_columns(&cols));
        assert_eq!(row(&m.combined, 16), "................");
    }

    #[test]
    fn yellow_bar_on_concrete_is_yellow_not_white() {
        // Bright concrete about as light as the paint: only colour can tell them apart.
        let mut cols = vec![Rgb(185, 180, 170); 16];
        for c in &mut cols[8..10] {
            *c = YELLOW;
        }
        let m = run(&frame_from_columns(&cols));
        assert_eq!(row(&m.yellow, 16), "........##......");
        assert_eq!(row(&m.white, 16), "................");
    }

    #[test]
    fn uniformly_yellowish_ground_is_not_paint() {
        let m = run(&frame_from_columns(&[YELLOW; 16]));
        assert_eq!(row(&m.yellow, 16), "................");
    }

    #[test]
    fn limited_range_gives_the_same_yellow() {
        let lim = ColorInfo {
            matrix: Matrix::Bt709,
            full_range: false,
        };
        let mut f = frame_from_columns(&[ROAD; 16]);
        f.color = lim;
        let cw = f.chroma_width();
        for y in 0..4 {
            for x in 0..16 {
                let c = if (8..10).contains(&x) { YELLOW } else { ROAD };
                let yuv = lim.yuv_from_rgb(c);
                f.y[y * 16 + x] = yuv.y;
                f.u[(y / 2) * cw + x / 2] = yuv.u;
                f.v[(y / 2) * cw + x / 2] = yuv.v;
            }
        }
        let m = run(&f);
        assert_eq!(row(&m.yellow, 16), "........##......");
    }

    #[test]
    fn hue_of_primaries() {
        assert_eq!(hue_degrees(1.0, 0.0, 0.0, 1.0, 0.0), 0.0);
        assert_eq!(hue_degrees(1.0, 1.0, 0.0, 1.0, 0.0), 60.0);
        assert_eq!(hue_degrees(0.0, 0.0, 1.0, 1.0, 0.0), 240.0);
    }
}
