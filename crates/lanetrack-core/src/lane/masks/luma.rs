//! White (local lightness contrast) and paired-gradient masks at luma resolution, the yellow mask
//! widened from chroma resolution, and the union of the three.
//!
//! Each row is a handful of passes over equal-length slices (road level, side means, Sobel-x,
//! edge codes) that the compiler vectorises; the one sequential step, pairing a rising edge with
//! the next falling one, reads the edge codes eight columns at a time and so costs little on a
//! road where edges are rare.

use multiversion::multiversion;

use crate::frame::Yuv420;

use super::{prefix_sums, window_mean, MaskParams, MaskScratch, Masks, ON};

/// Largest Sobel-x magnitude of 8-bit pixels (4 · 255): any threshold above it behaves as
/// `SOBEL_MAX + 1`, which keeps thresholds in `i16` with the responses.
const SOBEL_MAX: u32 = 4 * 255;
/// Edge codes: a rising (dark → bright) or falling paint edge strong enough to count.
const RISE: u8 = 1;
const FALL: u8 = 2;

/// White, gradient, widened yellow and combined masks of `view` into `out`; `s.low_sat` and
/// `s.yellow_c` must hold this frame's chroma-resolution results.
pub(super) fn luma_masks(view: &Yuv420, p: &MaskParams, out: &mut Masks, s: &mut MaskScratch) {
    let (w, h) = (view.width, view.height);
    let cw = view.chroma_width();
    s.prefix.resize(w + 1 + 2 * p.road, 0);
    // 1/length of each column's clipped road window; its length only changes near the borders.
    s.road_recip.clear();
    s.road_recip.extend((0..w).map(|x| {
        let len = (x + p.road + 1).min(w) - x.saturating_sub(p.road);
        s.recip[len]
    }));
    s.level.resize(w, 0);
    s.need.resize(w, 0);
    s.sat_row.resize(w, 0);
    s.edges.resize(w.saturating_sub(2), 0);
    for y in 0..h {
        let row = &view.y[y * w..(y + 1) * w];
        let span = y * w..(y + 1) * w;
        padded_prefix_sums(row, p.road, &mut s.prefix);
        road_levels(&s.prefix, &s.road_recip, p, &mut s.level, &mut s.need);
        let prefix = &s.prefix[p.road..p.road + w + 1];
        let chroma_row = (y / 2) * cw..(y / 2 + 1) * cw;
        if y % 2 == 0 {
            widen(&s.low_sat[chroma_row.clone()], &mut s.sat_row);
        }
        widen(&s.yellow_c[chroma_row], &mut out.yellow[span.clone()]);
        white_row(
            row,
            prefix,
            &s.need,
            &s.sat_row,
            p,
            s.recip[p.window],
            &mut out.white[span.clone()],
        );
        let grad = &mut out.gradient[span.clone()];
        grad.fill(0);
        if y > 0 && y + 1 < h && w >= 3 {
            let up = &view.y[(y - 1) * w..y * w];
            let down = &view.y[(y + 1) * w..(y + 2) * w];
            sobel_x_row(up, row, down, &mut s.gx);
            edge_codes(&s.gx, &s.level[1..w - 1], p, &mut s.edges);
            pair_edges(&s.edges, prefix, &s.recip, &s.need, p, grad);
        }
        union(
            &out.white[span.clone()],
            &out.yellow[span.clone()],
            &out.gradient[span.clone()],
            &mut out.combined[span],
        );
    }
}

/// Road level of every column (mean of `[x-road, x+road]`, clipped to the row) and the
/// lightness paint needs above it. `padded` is the row's prefix sums with `road` copies of the
/// first one before and `road` of the last one after, so every column's clipped window is
/// `padded[x + 2·road + 1] - padded[x]` and one loop without a border case (which vectorises)
/// covers the row; `road_recip[x]` is 1/length of column `x`'s clipped window.
#[multiversion(targets("x86_64+avx2"))]
fn road_levels(
    padded: &[u32],
    road_recip: &[u32],
    p: &MaskParams,
    level: &mut [u32],
    need: &mut [u32],
) {
    let n = level.len();
    let (lo, hi) = (&padded[..n], &padded[2 * p.road + 1..][..n]);
    let (rc, need) = (&road_recip[..n], &mut need[..n]);
    for i in 0..n {
        // sum <= 255·len and recip <= 65536/len: the product fits in u32.
        let l = ((hi[i] - lo[i]) * rc[i]) >> 16;
        level[i] = l;
        need[i] = l + p.white_min_step.max((l * p.white_contrast_q8) >> 8);
    }
}

/// Prefix sums of `row` into the middle of `padded` (`road` + `row.len()` + 1 + `road` long),
/// the first sum (0) repeated before and the last after; see [`road_levels`].
fn padded_prefix_sums(row: &[u8], road: usize, padded: &mut [u32]) {
    let w = row.len();
    prefix_sums(row, &mut padded[road..road + w + 1], u32::from);
    let last = padded[road + w];
    padded[..road].fill(0);
    padded[road + w + 1..].fill(last);
}

/// Each chroma sample covers two luma columns: `dst[x] = src[x / 2]`.
#[multiversion(targets("x86_64+avx2"))]
fn widen(src: &[u8], dst: &mut [u8]) {
    let (pairs, rest) = dst.as_chunks_mut::<2>();
    for (pair, &c) in pairs.iter_mut().zip(src) {
        *pair = [c, c];
    }
    if let [last] = rest {
        *last = src[pairs.len()];
    }
}

/// One row of the white mask: brighter than the road level and than the brighter side window by
/// the Weber contrast, and unsaturated (`sat`, widened to luma columns, is 0 or [`ON`]).
///
/// Only columns whose two side windows are whole: a one-sided comparison cannot tell a line
/// from the bright side of a step edge. (Lines that close to the view's edge are outside any
/// plausible lane.)
#[multiversion(targets("x86_64+avx2"))]
fn white_row(
    row: &[u8],
    prefix: &[u32],
    need: &[u32],
    sat: &[u8],
    p: &MaskParams,
    recip_window: u32,
    out: &mut [u8],
) {
    let w = row.len();
    let reach = p.gap + p.window;
    let (lo, hi) = (reach, w.saturating_sub(reach));
    if hi <= lo {
        out.fill(0);
        return;
    }
    out[..lo].fill(0);
    out[hi..].fill(0);
    let n = hi - lo;
    // Sums of the side windows [x-gap-window, x-gap) and (x+gap, x+gap+window] for x in lo..hi.
    let l0 = &prefix[lo - reach..][..n];
    let l1 = &prefix[lo - p.gap..][..n];
    let r0 = &prefix[lo + p.gap + 1..][..n];
    let r1 = &prefix[lo + reach + 1..][..n];
    let (px, nd, st, o) = (&row[lo..hi], &need[lo..hi], &sat[lo..hi], &mut out[lo..hi]);
    let (step, contrast) = (p.white_min_step, p.white_contrast_q8);
    for i in 0..n {
        // sum <= 255·window and recip <= 65536/window: the products fit in u32.
        let ml = ((l1[i] - l0[i]) * recip_window) >> 16;
        let mr = ((r1[i] - r0[i]) * recip_window) >> 16;
        let m = ml.max(mr);
        let v = px[i] as u32;
        // `&`, not `&&`: both sides are cheap and a branch would stop the vectorisation.
        let bright = (v >= nd[i]) & (v >= m + step.max((m * contrast) >> 8));
        // A mask, not `if bright { st[i] } else { 0 }`: that reads `st[i]` conditionally, and
        // the compiler keeps such loops scalar (it would need a masked load).
        o[i] = st[i] & 0u8.wrapping_sub(bright as u8);
    }
}

/// Sobel-x of the middle row for columns `1..w-1` into `out[0..w-2]` (|response| <= 1020, so
/// `i16` holds it and the loop runs twice as many lanes as in `i32`).
#[multiversion(targets("x86_64+avx2"))]
fn sobel_x_row(up: &[u8], row: &[u8], down: &[u8], out: &mut Vec<i16>) {
    let n = row.len().saturating_sub(2);
    out.resize(n, 0);
    let (ul, ur) = (&up[..n], &up[2..2 + n]);
    let (rl, rr) = (&row[..n], &row[2..2 + n]);
    let (dl, dr) = (&down[..n], &down[2..2 + n]);
    let out = &mut out[..n];
    for i in 0..n {
        out[i] = (ur[i] as i16 - ul[i] as i16)
            + 2 * (rr[i] as i16 - rl[i] as i16)
            + (dr[i] as i16 - dl[i] as i16);
    }
}

/// [`RISE`] / [`FALL`] / 0 per column: a Sobel-x response beyond the threshold, which is relative
/// to the column's road level with a floor.
#[multiversion(targets("x86_64+avx2"))]
fn edge_codes(gx: &[i16], level: &[u32], p: &MaskParams, out: &mut [u8]) {
    let n = gx.len();
    let (level, out) = (&level[..n], &mut out[..n]);
    let cap = SOBEL_MAX + 1;
    let floor = (p.gradient_min.max(0) as u32).min(cap);
    for i in 0..n {
        let thr = floor.max((level[i] * p.gradient_contrast_q8) >> 8).min(cap) as i16;
        let g = gx[i];
        out[i] = if g >= thr {
            RISE
        } else if g <= -thr {
            FALL
        } else {
            0
        };
    }
}

/// Mark the bars between a rising edge and the next falling one within the widest line width.
/// Seams and shadow borders are single edges; cracks fall then rise.
#[multiversion(targets("x86_64+avx2"))]
fn pair_edges(
    edges: &[u8],
    prefix: &[u32],
    recip: &[u32],
    need: &[u32],
    p: &MaskParams,
    grad: &mut [u8],
) {
    let mut last_rise: Option<usize> = None;
    let mut i = 0;
    while i < edges.len() {
        // Most of a road has no strong edge: skip eight columns at a time.
        if edges[i..]
            .first_chunk::<8>()
            .is_some_and(|c| u64::from_ne_bytes(*c) == 0)
        {
            i += 8;
            continue;
        }
        let x = i + 1;
        match edges[i] {
            RISE => last_rise = Some(x),
            FALL => {
                if let Some(r) = last_rise.take() {
                    // The bar between the edges must rise above the road level too (clean
                    // concrete between two stains has the same pair of edges).
                    if x - r <= p.gap {
                        let bar = window_mean(prefix, recip, r, x + 1).unwrap_or(0);
                        if bar >= need[(r + x) / 2] {
                            grad[r..=x].fill(ON);
                        }
                    }
                }
            }
            _ => {}
        }
        i += 1;
    }
}

/// `out = a | b | c`, byte by byte.
#[multiversion(targets("x86_64+avx2"))]
fn union(a: &[u8], b: &[u8], c: &[u8], out: &mut [u8]) {
    for (((o, &a), &b), &c) in out.iter_mut().zip(a).zip(b).zip(c) {
        *o = a | b | c;
    }
}
