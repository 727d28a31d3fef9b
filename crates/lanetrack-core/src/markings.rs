//! What paint looks like: the one home of the "is this a painted line?" kernels that every
//! detector and the view use. A painted line is a band 10–30 cm wide, brighter than the road on
//! both sides; a crack is darker, a seam or a barrier's foot is a step (bright on one side only),
//! and noise, blur or texture fill a region evenly. Each kernel reads caller-owned rows (a luma
//! line, a mask plane) through plain slices or a sampling closure, so the lane finder, the
//! straight-line finder and the view share them without depending on each other. The
//! thresholds applied to their answers stay with each caller, which knows its picture's scale.
//!
//! Hand-written: a few sums over a row are all they are, and they run per row per frame.

/// A painted line's typical width, metres (15 cm: US 4–6 in, most of Europe 12–15 cm).
pub const PAINT_WIDTH_M: f64 = 0.15;
/// A painted line is about this share of the lane's width (15 cm of 3.7 m).
pub const PAINT_SHARE_OF_LANE: f64 = 0.04;
/// Paint is at least this many luma levels brighter than the road beside it, in a view that
/// samples the line at one pixel a row (the dashes' on/off test).
pub const PAINT_CONTRAST: i32 = 30;

/// Peak over road: the brightest sample within `band` of column `c` less the darker of the two
/// samples `3·band` either side (the road beside a stripe `band` wide, clear of its blur).
/// `at(x)` samples the row, giving 0 (never paint) where it has nothing.
pub fn peak_over_road(at: impl Fn(i64) -> i32, c: i64, band: i64) -> i32 {
    let paint = (c - band..=c + band).map(&at).max().unwrap_or(0);
    let road = at(c - 3 * band).min(at(c + 3 * band));
    paint - road
}

/// Top-hat over a row's prefix sums (`prefix[i]`: the sum of its first `i` values): the mean
/// over the `2·half + 1` columns centred on `x` less the brighter of the means over the same
/// width `gap` columns beyond either edge. The caller keeps `x ± (2·half + gap)` inside the row.
pub fn top_hat(prefix: &[u32], x: usize, half: usize, gap: usize) -> f64 {
    let mean = |a: usize, b: usize| f64::from(prefix[b] - prefix[a]) / (b - a) as f64;
    let reach = half + gap + half;
    let on = mean(x - half, x + half + 1);
    let left = mean(x - reach, x - gap - half + 1);
    let right = mean(x + gap + half, x + reach + 1);
    on - left.max(right)
}

/// Ridge over a row: the mean of `line` over the `2·half + 1` columns centred on `c` less the
/// brighter of the two single columns `side` away. The caller keeps `c ± side` inside the row.
pub fn ridge(line: &[u8], c: i64, half: i64, side: i64) -> f64 {
    let at = |i: i64| f64::from(line[i as usize]);
    let core = (c - half..=c + half).map(at).sum::<f64>() / (2 * half + 1) as f64;
    core - at(c - side).max(at(c + side))
}

/// Paint edge: samples across a straight edge, `near` inside and `far` beyond on each of its
/// two sides (`pos`, `neg`). The brighter near side is the paint, so it must also beat the far
/// sample on its own side (a stripe ends, a step does not): the brighter near sample less the
/// larger of the other near sample and its own far one, levels.
pub fn edge_contrast(pos_near: f64, neg_near: f64, pos_far: f64, neg_far: f64) -> f64 {
    if pos_near >= neg_near {
        pos_near - neg_near.max(pos_far)
    } else {
        neg_near - pos_near.max(neg_far)
    }
}

/// Set-pixel counts of a binary mask (`rows`, `width` wide, non-zero set) in a band that
/// follows a line down the rows: for each row `y` with a finite `x_at(y)`, the columns from
/// `x + lo` to `x + hi` (rounded inwards, clipped to the row) add their set pixels to `.0` and
/// their count to `.1`.
pub fn band_counts(
    rows: &[u8],
    width: usize,
    x_at: impl Fn(f64) -> f64,
    (lo, hi): (f64, f64),
) -> (u64, u64) {
    let (mut set, mut cells) = (0u64, 0u64);
    if width == 0 {
        return (0, 0);
    }
    let w = width as i64;
    for (y, row) in rows.chunks_exact(width).enumerate() {
        let x = x_at(y as f64);
        if !x.is_finite() {
            continue;
        }
        let (a, b) = ((x + lo).ceil() as i64, (x + hi).floor() as i64);
        let (a, b) = (a.max(0), b.min(w - 1));
        if a > b {
            continue;
        }
        let band = &row[a as usize..=b as usize];
        set += band.iter().filter(|&&v| v != 0).count() as u64;
        cells += band.len() as u64;
    }
    (set, cells)
}

/// The profile of a binary mask across a line: `profile[i]` counts the rows whose pixel at
/// lateral offset `i − half` from the line's (rounded) column `x_at(y)` is set, with
/// `half = (profile.len() − 1) / 2`. Stripes parallel to the line stay in their own bins all
/// the way up. `profile` is the caller's, cleared here.
pub fn across_profile(rows: &[u8], width: usize, x_at: impl Fn(f64) -> f64, profile: &mut [u32]) {
    profile.fill(0);
    if width == 0 {
        return;
    }
    let half = (profile.len() as i64 - 1) / 2;
    let w = width as i64;
    for (y, row) in rows.chunks_exact(width).enumerate() {
        let xc = x_at(y as f64);
        if !xc.is_finite() {
            continue;
        }
        let xc = xc.round() as i64;
        for (i, p) in profile.iter_mut().enumerate() {
            let x = xc - half + i as i64;
            if (0..w).contains(&x) && row[x as usize] != 0 {
                *p += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row of road at 90 with a stripe at 200 over columns `lo..=hi`.
    fn row(w: usize, lo: usize, hi: usize) -> Vec<u8> {
        (0..w)
            .map(|x| if (lo..=hi).contains(&x) { 200 } else { 90 })
            .collect()
    }

    fn prefix(r: &[u8]) -> Vec<u32> {
        std::iter::once(0)
            .chain(r.iter().scan(0u32, |s, &v| {
                *s += u32::from(v);
                Some(*s)
            }))
            .collect()
    }

    #[test]
    fn a_stripe_stands_out_and_a_step_or_flat_road_does_not() {
        let stripe = row(60, 28, 32);
        let at = |r: &[u8], x: i64| r.get(x as usize).map_or(0, |&v| i32::from(v));
        assert_eq!(peak_over_road(|x| at(&stripe, x), 30, 2), 110);
        // A step: bright from column 30 on. Peak over road takes the darker side as the road,
        // so a step reads as paint (its callers read it only along lines already found); the
        // ridge and the edge test, which the line finders use, take the brighter side.
        let step: Vec<u8> = (0..60).map(|x| if x >= 30 { 200 } else { 90 }).collect();
        assert_eq!(peak_over_road(|x| at(&step, x), 30, 2), 110);
        assert_eq!(peak_over_road(|x| at(&row(60, 0, 0), x), 30, 2), 0);
        let p = prefix(&stripe);
        assert!(top_hat(&p, 30, 2, 4) > 100.0);
        assert_eq!(top_hat(&prefix(&row(60, 0, 0)), 30, 2, 4), 0.0);
        assert!(ridge(&stripe, 30, 2, 4) > 100.0);
        assert!(ridge(&step, 30, 2, 4) < 0.0);
        assert_eq!(edge_contrast(200.0, 90.0, 90.0, 90.0), 110.0);
        assert_eq!(edge_contrast(200.0, 90.0, 200.0, 90.0), 0.0);
    }

    #[test]
    fn mask_bands_and_profiles_follow_the_line() {
        // A 20 x 10 mask with one column set at x = 8 + y/3 (a leaning line).
        let (w, h) = (20, 10);
        let x_at = |y: f64| 8.0 + (y / 3.0).floor();
        let mut mask = vec![0u8; w * h];
        for y in 0..h {
            mask[y * w + x_at(y as f64) as usize] = 255;
        }
        assert_eq!(band_counts(&mask, w, x_at, (-1.0, 1.0)), (10, 30));
        assert_eq!(band_counts(&mask, w, x_at, (2.0, 4.0)), (0, 30));
        let mut profile = [7u32; 5];
        across_profile(&mask, w, x_at, &mut profile);
        assert_eq!(profile, [0, 0, 10, 0, 0]);
        assert_eq!(band_counts(&mask, 0, x_at, (-1.0, 1.0)), (0, 0));
    }
}
