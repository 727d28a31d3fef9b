//! Saturation and yellow tests at chroma resolution, straight from (U, V) and the mean luma of
//! each sample's four pixels.

use multiversion::multiversion;

use crate::frame::Yuv420;

use super::luts::{ChromaEntry, ColorLuts};
use super::{side_windows, MaskParams, MaskScratch, ON};

/// Saturation and yellow tests at chroma resolution into `s.low_sat` / `s.yellow_c`.
pub(super) fn chroma_masks(view: &Yuv420, p: &MaskParams, s: &mut MaskScratch) {
    let (w, h) = (view.width, view.height);
    let (cw, ch) = (view.chroma_width(), view.chroma_height());
    let luts = s.luts.as_ref().expect("built above");
    // Every sample is written below, so no clearing.
    s.low_sat.resize(cw * ch, 0);
    s.yellow_c.resize(cw * ch, 0);
    s.yb_row.resize(cw, 0);
    // Chroma side windows are half as wide as the luma ones.
    let gap = p.gap.div_ceil(2);
    let window = p.window.div_ceil(2).max(1);
    for cy in 0..ch {
        let y0 = (2 * cy).min(h - 1);
        let y1 = (2 * cy + 1).min(h - 1);
        let rows = [&view.y[y0 * w..(y0 + 1) * w], &view.y[y1 * w..(y1 + 1) * w]];
        let chroma = [
            &view.u[cy * cw..(cy + 1) * cw],
            &view.v[cy * cw..(cy + 1) * cw],
        ];
        let span = cy * cw..(cy + 1) * cw;
        let yellow = &mut s.yellow_c[span.clone()];
        colour_row(
            rows,
            chroma,
            luts,
            p,
            &mut s.low_sat[span],
            yellow,
            &mut s.yb_row,
        );
        // Yellow paint must also be yellower than the road on both sides of it. Candidates are
        // few, so their side windows are summed directly (a prefix sum over the whole row
        // cost more than all of them).
        let yb = &s.yb_row;
        let mean =
            |(a, b): (usize, usize)| (b > a).then(|| yb[a..b].iter().sum::<i32>() / (b - a) as i32);
        for (cx, yel) in yellow.iter_mut().enumerate() {
            if *yel == 0 {
                continue;
            }
            let (left, right) = side_windows(cx, cw, gap, window);
            let around = mean(left).zip(mean(right)).map(|(a, b)| a.max(b));
            if around.is_none_or(|m| yb[cx] - m < p.yellow_min_step) {
                *yel = 0;
            }
        }
    }
}

/// One chroma row: low saturation, yellow hue and saturation, and yellowness per sample. The
/// luma rows are the two the samples cover; the loop over whole 2x2 blocks has no clamping so
/// it vectorises (with AVX2 the table reads become gathers), and an odd width's last sample,
/// which covers one column, is done on its own.
#[multiversion(targets("x86_64+avx2"))]
fn colour_row(
    rows: [&[u8]; 2],
    chroma: [&[u8]; 2],
    luts: &ColorLuts,
    p: &MaskParams,
    low_sat: &mut [u8],
    yellow: &mut [u8],
    yb: &mut [i32],
) {
    let w = rows[0].len();
    let cw = chroma[0].len();
    let full = w / 2;
    let (top, bottom) = (rows[0].as_chunks::<2>().0, rows[1].as_chunks::<2>().0);
    let (top, bottom) = (&top[..full], &bottom[..full]);
    let (u, v) = (&chroma[0][..cw], &chroma[1][..cw]);
    let (low_sat, yellow, yb) = (&mut low_sat[..cw], &mut yellow[..cw], &mut yb[..cw]);
    let table = &luts.chroma[..65536];
    for cx in 0..full {
        let sum = top[cx][0] as u32 + top[cx][1] as u32 + bottom[cx][0] as u32;
        let ym = (sum + bottom[cx][1] as u32 + 2) / 4;
        let e = ChromaEntry::unpack(table[(u[cx] as usize) << 8 | v[cx] as usize]);
        (low_sat[cx], yellow[cx], yb[cx]) = sample(luts.luma[ym as usize], e, p);
    }
    if cw > full {
        let x = w - 1;
        let ym = (rows[0][x] as u32 + rows[1][x] as u32).div_ceil(2);
        let e = ChromaEntry::unpack(table[(u[full] as usize) << 8 | v[full] as usize]);
        (low_sat[full], yellow[full], yb[full]) = sample(luts.luma[ym as usize], e, p);
    }
}

/// The tests of one chroma sample of lightness `l` (full-scale luma): (low saturation, yellow
/// hue and saturation, yellowness), the first two 0 or [`ON`].
#[inline(always)]
fn sample(l: i32, e: ChromaEntry, p: &MaskParams) -> (u8, u8, i32) {
    let max = (l + e.hi).clamp(0, 255) as u32;
    let min = (l + e.lo).clamp(0, 255) as u32;
    let c = max - min;
    // HLS: S = C / (1 - |2L - 1|); with L2 = max + min in 0..=510 the denominator is
    // 255 - |L2 - 255|. Compared by cross-multiplying, so no division per sample.
    let denom = 255 - (max + min).abs_diff(255);
    let sat_num = c * 255;
    let low = sat_num <= p.white_max_sat * denom;
    let yel = e.yellow_hue & (denom > 0) & (sat_num >= p.yellow_min_sat * denom);
    let byte = |b: bool| 0u8.wrapping_sub(b as u8) & ON;
    (byte(low), byte(yel), e.yb)
}
