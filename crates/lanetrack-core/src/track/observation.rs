//! What the tracker is given each frame: parabola fits in the bird's-eye view, and the scale that
//! turns bird's-eye pixels into metres on the road.
//!
//! Conventions (shared with the lane finder): row `y = 0` is the far end of the bird's-eye image,
//! `y = height_px − 1` is at the car; a line is `x = a·y² + b·y + c` in bird's-eye pixels; the car
//! centre is column `width_px / 2`. The road frame used by the tracker has `s` metres ahead of the
//! car (`s = 0` at the bottom row) and `x` metres to the right of the car.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One lane line as the lane finder fitted it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineObservation {
    /// `[a, b, c]` of `x = a·y² + b·y + c`, bird's-eye pixels.
    pub fit: [f64; 3],
    /// How many lane pixels the fit came from.
    pub pixels: usize,
    /// RMS distance of those pixels from the fit, pixels.
    pub residual_px: f64,
}

impl LineObservation {
    /// Column of the fit at bird's-eye row `y`.
    pub fn x_at(&self, y: f64) -> f64 {
        eval_fit(&self.fit, y)
    }
}

/// The lane finder's output for one frame. Either line may be missing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LaneObservation {
    pub left: Option<LineObservation>,
    pub right: Option<LineObservation>,
}

/// `a·y² + b·y + c`.
pub fn eval_fit(fit: &[f64; 3], y: f64) -> f64 {
    (fit[0] * y + fit[1]) * y + fit[2]
}

/// The parabola `x = a·y² + b·y + c` through three points with distinct `y`.
pub fn fit_through(ys: [f64; 3], xs: [f64; 3]) -> [f64; 3] {
    // Newton's divided differences: exact for three points and cheaper than a 3x3 solve.
    let [y0, y1, y2] = ys;
    let [x0, x1, x2] = xs;
    let d01 = (x1 - x0) / (y1 - y0);
    let d12 = (x2 - x1) / (y2 - y1);
    let a = (d12 - d01) / (y2 - y0);
    let b = d01 - a * (y0 + y1);
    let c = x0 - (a * y0 + b) * y0;
    [a, b, c]
}

/// Geometry of the bird's-eye view, constant for a video.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BirdsEyeScale {
    pub width_px: usize,
    pub height_px: usize,
    /// Metres per pixel across the road.
    pub xm_per_px: f64,
    /// Metres per pixel along the road.
    pub ym_per_px: f64,
    /// Bird's-eye column of the vehicle's centre line at the bottom row; `None` = the middle
    /// column. The lane finder knows it from the camera (its principal point).
    #[serde(default)]
    pub car_col_px: Option<f64>,
    /// Bird's-eye row of the road point under the camera (below the bottom row: the view starts
    /// some metres ahead of the car); `None` = the bottom row. Distances ahead (`s`) count from
    /// it, so the state, the offset and the curvature are where the vehicle is rather than where
    /// the view happens to begin: with a heading error the two offsets differ by distance ×
    /// heading, and only at the car does the heading of a car following a bend decay to zero,
    /// as the transition model assumes. The lane finder knows the row from the warp.
    #[serde(default)]
    pub car_row_px: Option<f64>,
}

/// Why a [`BirdsEyeScale`] cannot be used.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ScaleError {
    #[error("invalid bird's-eye size {width}x{height} (expected both >= {min})")]
    TooSmall {
        width: usize,
        height: usize,
        min: usize,
    },
    #[error("invalid {name} {value} (expected a finite value in {min}..={max} m/px)")]
    MetresPerPixel {
        name: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
}

/// Pixels of the bird's-eye view that the tracker's pixel counts (`reference_pixels`,
/// `min_pixels`) are stated for: the default 400x480 view.
pub const REFERENCE_VIEW_PIXELS: f64 = 400.0 * 480.0;

/// Fewer rows than this cannot carry three distinct measurement rows with any lever arm.
const MIN_BIRDS_EYE_PX: usize = 16;
/// A millimetre per pixel to a metre per pixel covers any camera that could see a lane.
const MIN_M_PER_PX: f64 = 1e-3;
const MAX_M_PER_PX: f64 = 1.0;

impl BirdsEyeScale {
    /// How many of this view's pixels one pixel of the reference view is worth: a line covers
    /// the same road in either, so its pixel count grows with the view's area.
    pub fn pixel_count_scale(&self) -> f64 {
        (self.width_px * self.height_px) as f64 / REFERENCE_VIEW_PIXELS
    }

    /// The Udacity highway clip warped to 640x720: 3.7 m of lane ≈ 600 px, 30 m ahead in 720 rows.
    pub const UDACITY: BirdsEyeScale = BirdsEyeScale {
        width_px: 640,
        height_px: 720,
        xm_per_px: 3.7 / 600.0,
        ym_per_px: 30.0 / 720.0,
        car_col_px: None,
        car_row_px: None,
    };

    /// # Errors
    /// [`ScaleError`] naming the bad value and the accepted range.
    pub fn validate(&self) -> Result<(), ScaleError> {
        if self.width_px < MIN_BIRDS_EYE_PX || self.height_px < MIN_BIRDS_EYE_PX {
            return Err(ScaleError::TooSmall {
                width: self.width_px,
                height: self.height_px,
                min: MIN_BIRDS_EYE_PX,
            });
        }
        for (name, value) in [("xm_per_px", self.xm_per_px), ("ym_per_px", self.ym_per_px)] {
            if !(MIN_M_PER_PX..=MAX_M_PER_PX).contains(&value) {
                return Err(ScaleError::MetresPerPixel {
                    name,
                    value,
                    min: MIN_M_PER_PX,
                    max: MAX_M_PER_PX,
                });
            }
        }
        Ok(())
    }

    /// Bird's-eye row at the car.
    pub fn bottom_row(&self) -> f64 {
        (self.height_px - 1) as f64
    }

    /// Column of the car centre.
    pub fn centre_col(&self) -> f64 {
        self.car_col_px.unwrap_or(self.width_px as f64 / 2.0)
    }

    /// Bird's-eye row of the car: [`Self::car_row_px`] when it is a finite row at or below the
    /// bottom row, else the bottom row.
    pub fn car_row(&self) -> f64 {
        self.car_row_px
            .filter(|y| y.is_finite() && *y >= self.bottom_row())
            .unwrap_or_else(|| self.bottom_row())
    }

    /// Distance ahead of the car, metres, of bird's-eye row `y`.
    pub fn s_of_row(&self, y: f64) -> f64 {
        (self.car_row() - y) * self.ym_per_px
    }

    /// Bird's-eye row at `s` metres ahead.
    pub fn row_of_s(&self, s: f64) -> f64 {
        self.car_row() - s / self.ym_per_px
    }

    /// Metres right of the car centre of bird's-eye column `x`.
    pub fn metres_of_col(&self, x: f64) -> f64 {
        (x - self.centre_col()) * self.xm_per_px
    }

    /// Bird's-eye column of a point `x` metres right of the car centre.
    pub fn col_of_metres(&self, x: f64) -> f64 {
        self.centre_col() + x / self.xm_per_px
    }

    /// How far ahead the view reaches, metres.
    pub fn look_ahead_m(&self) -> f64 {
        self.s_of_row(0.0)
    }

    /// How far ahead the view starts, metres (0 when the car is taken to be at the bottom row).
    pub fn view_start_m(&self) -> f64 {
        self.s_of_row(self.bottom_row())
    }
}

/// Lane geometry at the car read straight off one frame's pair of fits, with no filtering: what a
/// tracker-less pipeline would draw, and what the tracker is initialised from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RawGeometry {
    /// Lateral position of the lane centre at the car, metres right of the car.
    pub centre_m: f64,
    /// `dx/ds` of the lane centre at the car (tangent of the lane's heading relative to the car).
    pub slope: f64,
    /// `d²x/ds²` of the lane centre at the car, 1/m.
    pub second_derivative: f64,
    /// Lane width measured across the lane (perpendicular to it), metres.
    pub width_m: f64,
}

impl RawGeometry {
    /// From the two fits: the centre line is their mean, the width their separation at the car
    /// corrected for the lane's heading.
    pub fn from_pair(left: &[f64; 3], right: &[f64; 3], scale: &BirdsEyeScale) -> RawGeometry {
        let centre = [
            0.5 * (left[0] + right[0]),
            0.5 * (left[1] + right[1]),
            0.5 * (left[2] + right[2]),
        ];
        // At the car: the fits are carried down past the view's bottom row to the car's row.
        let y0 = scale.car_row();
        let (xm, ym) = (scale.xm_per_px, scale.ym_per_px);
        // x_m(s) = xm·(fit(y0 − s/ym) − W/2), so each s-derivative brings a factor −1/ym.
        let centre_m = scale.metres_of_col(eval_fit(&centre, y0));
        let slope = -xm * (2.0 * centre[0] * y0 + centre[1]) / ym;
        let second_derivative = xm * 2.0 * centre[0] / (ym * ym);
        let gap_m = (eval_fit(right, y0) - eval_fit(left, y0)) * xm;
        RawGeometry {
            centre_m,
            slope,
            second_derivative,
            width_m: gap_m / (1.0 + slope * slope).sqrt(),
        }
    }

    /// Signed offset of the car from the lane centre, metres, positive = car right of centre.
    pub fn offset_m(&self) -> f64 {
        -self.centre_m
    }

    /// Signed curvature of the lane centre at the car, 1/m, positive = bending right.
    pub fn curvature_per_m(&self) -> f64 {
        curvature_of(self.slope, self.second_derivative)
    }
}

/// Curvature `x'' / (1 + x'²)^{3/2}` of a curve `x(s)` from its first two derivatives.
pub fn curvature_of(slope: f64, second_derivative: f64) -> f64 {
    second_derivative / (1.0 + slope * slope).powf(1.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_through_recovers_parabola() {
        let fit = [1e-4, -0.3, 250.0];
        let ys = [719.0, 359.5, 0.0];
        let xs = ys.map(|y| eval_fit(&fit, y));
        let back = fit_through(ys, xs);
        for (a, b) in fit.iter().zip(back) {
            assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn straight_centred_lane_reads_zero_offset() {
        let s = BirdsEyeScale::UDACITY;
        let half = 1.85 / s.xm_per_px;
        let left = [0.0, 0.0, s.centre_col() - half];
        let right = [0.0, 0.0, s.centre_col() + half];
        let g = RawGeometry::from_pair(&left, &right, &s);
        assert!(g.offset_m().abs() < 1e-12);
        assert!(g.curvature_per_m().abs() < 1e-12);
        assert!((g.width_m - 3.7).abs() < 1e-9);
    }

    #[test]
    fn lane_shifted_left_means_car_right_of_centre() {
        let s = BirdsEyeScale::UDACITY;
        let shift = -0.3 / s.xm_per_px;
        let half = 1.85 / s.xm_per_px;
        let left = [0.0, 0.0, s.centre_col() - half + shift];
        let right = [0.0, 0.0, s.centre_col() + half + shift];
        let g = RawGeometry::from_pair(&left, &right, &s);
        assert!((g.offset_m() - 0.3).abs() < 1e-9);
    }

    #[test]
    fn scale_validation_names_the_value() {
        let mut s = BirdsEyeScale::UDACITY;
        s.xm_per_px = 0.0;
        let msg = s.validate().unwrap_err().to_string();
        assert!(msg.contains("xm_per_px 0"), "{msg}");
        s = BirdsEyeScale::UDACITY;
        s.height_px = 4;
        assert!(s.validate().unwrap_err().to_string().contains("640x4"));
        assert!(BirdsEyeScale::UDACITY.validate().is_ok());
    }
}
