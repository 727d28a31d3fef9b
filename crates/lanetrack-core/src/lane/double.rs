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
    let [a, b] = strong[..] else {
        return None;
    };
    let spacing_m = (b - a) * xm;
    if !(SPACING_M.0..=SPACING_M.1).contains(&spacing_m) {
        return None;
    }
    Some(if inner_is_right { b } else { a })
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
