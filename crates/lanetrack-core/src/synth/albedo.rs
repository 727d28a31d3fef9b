//! What the road's surfaces reflect: the asphalt's and the paint's albedos, and the contrast of
//! paint under night lighting.
//!
//! A leaf of its own because two sides need the same numbers: the shading draws with them, and
//! the scenario's truth labels a night line only where that contrast is large enough to see.
//! Kept here, neither imports the other.

use super::night::Night;
use super::road::{Marking, Paint};
use super::view::haze_at;

/// Linear-ish RGB in `[0, 1]` (treated as gamma-encoded: the video is display-referred anyway).
pub(super) type Rgb = [f32; 3];

pub(super) const ASPHALT: Rgb = [0.42, 0.42, 0.43];

const YELLOW: Rgb = [0.90, 0.74, 0.16];
const WHITE: Rgb = [0.92, 0.92, 0.92];

/// Opacity of fresh paint.
pub(super) const PAINT_OPACITY: f32 = 0.97;

pub(super) fn paint_albedo(paint: Paint) -> Rgb {
    match paint {
        Paint::SolidYellow => YELLOW,
        Paint::SolidWhite | Paint::DashedWhite => WHITE,
    }
}

/// Luma difference (0..1, BT.709 weights) between marking `m`'s fresh paint and the asphalt
/// beside it at road point `(s, m.d)`, `x` right and `z` ahead of the camera and at world
/// `(e, n)`, as the night shading lights and hazes it. Mean albedos: the textures' ±10 % average
/// out along a line. The truth labels a night line only where this is large enough to see.
pub(super) fn night_paint_contrast(
    night: &Night,
    m: &Marking,
    x: f64,
    z: f64,
    e: f64,
    n: f64,
    s: f64,
) -> f32 {
    let light = night.irradiance(x, z, e, n, s);
    let paint = paint_albedo(m.paint);
    let diff: Rgb = std::array::from_fn(|i| PAINT_OPACITY * (paint[i] - ASPHALT[i]) * light[i]);
    let luma = 0.2126 * diff[0] + 0.7152 * diff[1] + 0.0722 * diff[2];
    luma * (1.0 - haze_at(x.hypot(z)))
}
