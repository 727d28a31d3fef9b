//! A double line (two parallel stripes less than half a metre apart: the double yellow of a
//! two-way road, a solid beside a dashed line) is one marking. The sliding windows and the
//! refinement take both stripes' pixels, so the fit lies between them; the ego lane's boundary
//! is the stripe on its own side, so the fit is moved onto that one.
//!
//! The test reads the mask across the fitted line: a profile of mask pixels by lateral
//! distance from the fit, summed over the view's rows (the stripes are parallel to the fit, so
//! they stay in their own bins all the way up). Two separate runs, each holding a good share of
//! the pixels, with their centres a double line's spacing apart, are a double line.

use super::fit::{fit_x, Fit};
use super::masks::Masks;
use crate::markings::across_profile;

/// Half the width of the profile read across a fit: a double line's outer edge is at most
/// about 0.35 m from its middle (two 15 cm stripes 20 cm apart), and more would take in a kerb.
const HALF_SPAN_M: f64 = 0.45;
/// Centre-to-centre spacing of a double line's stripes: at least a stripe and a gap (10 + 10 cm;
/// the two edges a gradient mask finds on one 15 cm stripe are closer), at most two wide stripes
/// and a wide gap.
const SPACING_M: (f64, f64) = (0.2, 0.5);
/// Each stripe holds at least this share of the profile's pixels: a few stray pixels or a
/// shadow's edge beside a single line is not a second stripe.
const MIN_STRIPE_SHARE: f64 = 0.2;
/// A bin belongs to a stripe when it holds at least this share of the profile's peak.
const RUN_LEVEL: f64 = 0.15;
/// Two stripes smeared into one run (the fit follows them only to a few pixels, so the gap
/// between them fills in) are still two where the profile dips between its two peaks to at
/// most this share of the lower one. Measured on a synthetic double yellow (10-15 cm stripes
/// 10-20 cm apart) through an untuned camera: peaks of 319 and 330 over a valley of 202 (0.63),
/// the fit left between the stripes and the lane read 0.28 m too wide. One stripe's profile,
/// however the fit wobbles, has a single peak.
const VALLEY_SHARE: f64 = 0.7;

/// The lateral shift (bird's-eye px) that puts `fit` on the inner stripe of the double line it
/// lies on, or `None` when it is a single line. `inner_is_right` says on which side the lane
/// lies (true for the left line). `xm` is metres per bird's-eye pixel across.
pub fn inner_stripe_shift(m: &Masks, fit: &Fit, xm: f64, inner_is_right: bool) -> Option<f64> {
    if m.width == 0 || xm.is_nan() || xm <= 0.0 {
        return None;
    }
    let half = (HALF_SPAN_M / xm).round() as i64;
    if half < 3 {
        // Too coarse a view to tell two stripes apart.
        return None;
    }
    let mut profile = vec![0u32; (2 * half + 1) as usize];
    across_profile(&m.combined, m.width, |y| fit_x(fit, y), &mut profile);
    let total: u64 = profile.iter().map(|&v| u64::from(v)).sum();
    let peak = *profile.iter().max()?;
    if total == 0 {
        return None;
    }
    // Runs of bins above the level: (first, last, pixels, weighted sum of offsets).
    let level = (f64::from(peak) * RUN_LEVEL).max(1.0);
    let mut runs: Vec<(i64, u64, f64)> = Vec::new();
    let mut open: Option<(u64, f64)> = None;
    for (i, &v) in profile.iter().chain(std::iter::once(&0)).enumerate() {
        let offset = i as i64 - half;
        if f64::from(v) >= level {
            let (n, s) = open.get_or_insert((0, 0.0));
            *n += u64::from(v);
            *s += f64::from(v) * offset as f64;
        } else if let Some((n, s)) = open.take() {
            runs.push((offset, n, s / n as f64));
        }
    }
    let strong: Vec<f64> = runs
        .iter()
        .filter(|r| r.1 as f64 >= MIN_STRIPE_SHARE * total as f64)
        .map(|r| r.2)
        .collect();
    let (a, b) = match strong[..] {
        [a, b] => (a, b),
        [_] => split_at_valley(&profile, half, total, (SPACING_M.0 / xm).ceil() as usize)?,
        _ => return None,
    };
    let spacing_m = (b - a) * xm;
    if !(SPACING_M.0..=SPACING_M.1).contains(&spacing_m) {
        return None;
    }
    Some(if inner_is_right { b } else { a })
}

/// The two stripes of a profile whose run did not part: its highest bin and the highest at
/// least `min_gap` bins from it, with the profile between them dipping to at most
/// `VALLEY_SHARE` of the lower one, and each side of the dip holding `MIN_STRIPE_SHARE` of
/// the `total` pixels. Each stripe's centre (offset from the fit, bins) is the centroid of its
/// side's excess over the dip.
fn split_at_valley(profile: &[u32], half: i64, total: u64, min_gap: usize) -> Option<(f64, f64)> {
    let highest = |range: &mut dyn Iterator<Item = usize>| {
        range.max_by_key(|&i| (profile[i], std::cmp::Reverse(i)))
    };
    let p1 = highest(&mut (0..profile.len()))?;
    let p2 = highest(&mut (0..profile.len()).filter(|&i| i.abs_diff(p1) >= min_gap))?;
    let (lo, hi) = (p1.min(p2), p1.max(p2));
    let valley = (lo..=hi).min_by_key(|&i| profile[i])?;
    let dip = f64::from(profile[valley]);
    if dip > VALLEY_SHARE * f64::from(profile[p1].min(profile[p2])) {
        return None;
    }
    let side = |bins: std::ops::Range<usize>| {
        let (mut n, mut w, mut s) = (0u64, 0.0, 0.0);
        for i in bins {
            n += u64::from(profile[i]);
            let excess = (f64::from(profile[i]) - dip).max(0.0);
            w += excess;
            s += excess * (i as i64 - half) as f64;
        }
        (n as f64 >= MIN_STRIPE_SHARE * total as f64 && w > 0.0).then(|| s / w)
    };
    Some((side(0..valley)?, side(valley + 1..profile.len())?))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w`x`h` mask with vertical stripes `[x0, x1)`.
    fn mask(w: usize, h: usize, stripes: &[(usize, usize)]) -> Masks {
        let mut combined = vec![0u8; w * h];
        for row in combined.chunks_exact_mut(w) {
            for &(x0, x1) in stripes {
                row[x0..x1].fill(255);
            }
        }
        Masks {
            width: w,
            height: h,
            white: Vec::new(),
            yellow: Vec::new(),
            gradient: Vec::new(),
            combined,
        }
    }

    // 1 cm per pixel: a 12 cm stripe is 12 px.
    const XM: f64 = 0.01;

    #[test]
    fn a_double_line_moves_the_fit_onto_the_stripe_beside_the_lane() {
        // Stripes at 194..206 and 224..236: centres 200 and 230, the fit between them at 215.
        let m = mask(400, 50, &[(194, 206), (224, 236)]);
        let fit = [0.0, 0.0, 215.0];
        let right = inner_stripe_shift(&m, &fit, XM, true).unwrap();
        let left = inner_stripe_shift(&m, &fit, XM, false).unwrap();
        assert!((right - 14.5).abs() < 1.0, "{right}");
        assert!((left + 15.5).abs() < 1.0, "{left}");
    }

    #[test]
    fn two_stripes_smeared_into_one_run_are_still_a_double_line() {
        // The double line's profile measured on a synthetic double yellow through an untuned
        // camera (the fit at bin 24, between the stripes): one run, two peaks over a dip.
        let profile = [
            0, 0, 1, 12, 37, 66, 91, 134, 167, 194, 226, 262, 284, 307, 319, 317, 318, 309, 295,
            253, 235, 234, 223, 214, 202, 204, 218, 258, 296, 319, 323, 327, 330, 323, 301, 259,
            220, 180, 135, 92, 51, 15, 0, 0, 0, 0, 0, 0, 0,
        ];
        let total = profile.iter().map(|&v| u64::from(v)).sum();
        let (a, b) = split_at_valley(&profile, 24, total, 11).unwrap();
        assert!(a < -6.0 && a > -14.0 && b > 4.0 && b < 12.0, "{a} {b}");
        // One wide stripe whose fit wobbles: a single hump, no dip.
        let one = [
            0, 5, 40, 120, 200, 260, 300, 320, 330, 320, 300, 260, 200, 120, 40, 5, 0,
        ];
        let total = one.iter().map(|&v| u64::from(v)).sum();
        assert_eq!(split_at_valley(&one, 8, total, 4), None);
        // A shallow dip (a stripe's two edges in a gradient mask) is not two stripes.
        let edges = [0, 50, 300, 320, 280, 250, 240, 250, 280, 320, 300, 50, 0];
        let total = edges.iter().map(|&v| u64::from(v)).sum();
        assert_eq!(split_at_valley(&edges, 6, total, 4), None);
    }

    #[test]
    fn a_single_line_or_a_far_second_one_is_left_alone() {
        let fit = [0.0, 0.0, 200.0];
        assert_eq!(
            inner_stripe_shift(&mask(400, 50, &[(194, 206)]), &fit, XM, true),
            None
        );
        // A second stripe 0.7 m away is another line, not the partner of this one.
        assert_eq!(
            inner_stripe_shift(&mask(400, 50, &[(194, 206), (264, 276)]), &fit, XM, true),
            None
        );
        // A few stray pixels beside a line are not a stripe.
        let mut m = mask(400, 50, &[(194, 206)]);
        m.combined[10 * 400 + 230] = 255;
        assert_eq!(inner_stripe_shift(&m, &fit, XM, true), None);
        // Nothing at all.
        assert_eq!(
            inner_stripe_shift(&mask(400, 50, &[]), &fit, XM, true),
            None
        );
    }
}
