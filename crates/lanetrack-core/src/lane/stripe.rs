//! Is a fitted line a painted stripe? Paint is a band 10–30 cm wide with road on both sides, so
//! its mask pixels are dense on the fit and sparse beside it; noise, blur and textured road
//! fill the line's surroundings alike.

use super::fit::{fit_x, Fit};
use super::masks::Masks;
use crate::markings::band_counts;

/// Half the width of the band around a fit that counts as "on the line": half the widest line
/// paint (0.3 m) plus a fit error.
const STRIPE_HALF_WIDTH_M: f64 = 0.2;
/// The bands beside the line that count as "the road next to it": clear of a double line's
/// partner (at most ~0.35 m away) and inside the lane.
const BESIDE_M: (f64, f64) = (0.4, 0.9);

/// How many times denser `m.combined` is within [`STRIPE_HALF_WIDTH_M`] of `fit` than in the
/// [`BESIDE_M`] bands on both sides, per unit width, over every row of the view. A painted
/// stripe on road is far above one; noise, blur and texture that fill a whole region score
/// about one. Pixels beside the line are counted with one pixel added, so a clean road gives a
/// large, finite number rather than a division by zero.
pub(super) fn stripe_contrast(m: &Masks, fit: &Fit, xm: f64) -> f64 {
    let on_half = (STRIPE_HALF_WIDTH_M / xm).max(1.0);
    let (b0, b1) = (BESIDE_M.0 / xm, BESIDE_M.1 / xm);
    let x_at = |y: f64| fit_x(fit, y);
    let (on, on_w) = band_counts(&m.combined, m.width, x_at, (-on_half, on_half));
    let (left, left_w) = band_counts(&m.combined, m.width, x_at, (-b1, -b0));
    let (right, right_w) = band_counts(&m.combined, m.width, x_at, (b0, b1));
    let (beside, beside_w) = (left + right, left_w + right_w);
    if on_w == 0 || beside_w == 0 {
        return 0.0;
    }
    let on_density = on as f64 / on_w as f64;
    let beside_density = (beside + 1) as f64 / beside_w as f64;
    on_density / beside_density
}
