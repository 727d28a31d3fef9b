//! Pinhole intrinsics with Brown–Conrady radial (k1, k2, k3) and tangential (p1, p2) distortion,
//! in OpenCV's convention, so imported OpenCV calibrations mean the same numbers.

use serde::{Deserialize, Serialize};

use super::error::{CameraError, Warning};

/// Largest magnitude accepted for a distortion coefficient. Real lenses, even fisheyes fitted
/// with this model, stay well inside; a value beyond it is a unit or key mix-up.
pub const MAX_ABS_DISTORTION: f64 = 1.0e3;

/// Relative aspect-ratio difference still treated as "the same shape" when scaling a
/// calibration to another resolution. Encoders round sizes to even numbers or to the nearest
/// pixel (1281x721 against 1280x720 is ~0.06 %; 854x480 against 16:9 is 0.08 %; the worst at
/// small sizes, 100x56, 0.4 %), so half a percent admits every resample; a sensor crop or
/// padding to a multiple of 16 (1920x1088 against 1920x1080 is 0.7 %) moves the principal point
/// and must not pass as one. The one tolerance for this: `lane::warp::camera_for_frame` (which
/// allowed 1 %) calls [`CameraModel::scaled_to`].
const ASPECT_TOLERANCE: f64 = 0.005;

/// Iterations of the fixed-point inverse in [`CameraModel::undistort_normalized`]; it converges
/// geometrically for the distortions seen in dashcams, and stops earlier once the step is tiny.
const UNDISTORT_MAX_ITERS: usize = 30;
/// Stop the inverse once a step moves the point by less than this (normalised units, ~1e-9 px).
const UNDISTORT_EPS: f64 = 1.0e-12;
/// The share of each ray from the principal point to the image border over which the
/// distortion must be one to one (see `check_invertible`).
const MONOTONIC_SHARE: f64 = 0.85;
/// How far undistortion may move a pixel, as its ideal distance from the principal point over
/// its recorded one: a wide barrel dashcam lens reaches about 1.5 at the corners, a pincushion
/// lens rarely 0.9. Outside this, a coefficient is mistyped (`k1 = 50` is invertible, but
/// shrinks the picture to a third).
const MAGNIFICATION: std::ops::RangeInclusive<f64> = 0.5..=4.0;
/// Newton steps after the fixed point (quadratic convergence: a few are plenty).
const UNDISTORT_NEWTON_ITERS: usize = 8;

/// Intrinsics of one camera at one image size.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
    pub image_width: u32,
    pub image_height: u32,
}

impl CameraModel {
    /// A camera without distortion.
    pub fn pinhole(
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        image_width: u32,
        image_height: u32,
    ) -> Self {
        CameraModel {
            fx,
            fy,
            cx,
            cy,
            k1: 0.0,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
            image_width,
            image_height,
        }
    }

    /// Apply the distortion to normalised, undistorted image coordinates `(x, y) = (X/Z, Y/Z)`.
    pub fn distort_normalized(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        (xd, yd)
    }

    /// Where the pixel `(u, v)` of the ideal (undistorted) image lies in the distorted frame.
    /// This is the direction a remap table needs: output pixel → source sample.
    pub fn distort_pixel(&self, u: f64, v: f64) -> (f64, f64) {
        let x = (u - self.cx) / self.fx;
        let y = (v - self.cy) / self.fy;
        let (xd, yd) = self.distort_normalized(x, y);
        (self.fx * xd + self.cx, self.fy * yd + self.cy)
    }

    /// Inverse of [`distort_normalized`](Self::distort_normalized): the ideal normalised point
    /// that the lens moved to `(xd, yd)`.
    ///
    /// There is no closed form, so this iterates `x ← (xd − tangential(x)) / radial(x)` (the
    /// scheme OpenCV uses), which contracts wherever the model is monotonic in r. Far outside
    /// the calibrated field (where a fitted polynomial folds back) it may not converge; the
    /// result is then `NaN`s rather than a plausible-looking wrong point.
    pub fn undistort_normalized(&self, xd: f64, yd: f64) -> (f64, f64) {
        let (mut x, mut y) = (xd, yd);
        for _ in 0..UNDISTORT_MAX_ITERS {
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
            let dx = 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
            let dy = self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
            let (nx, ny) = ((xd - dx) / radial, (yd - dy) / radial);
            let step = (nx - x).abs() + (ny - y).abs();
            (x, y) = (nx, ny);
            if step < UNDISTORT_EPS {
                return (x, y);
            }
        }
        // Not converged: the fixed point contracts slowly near the edge of a strong barrel lens
        // (its rate is the radial term's slope there), so finish with Newton's method, which
        // converges quadratically wherever the model is locally one to one. Accept the result
        // only if it reproduces the input closely, otherwise say "no answer".
        if x.is_finite() && y.is_finite() {
            (x, y) = self.newton_undistort(xd, yd, x, y);
        }
        let (rx, ry) = self.distort_normalized(x, y);
        if ((rx - xd).powi(2) + (ry - yd).powi(2)).sqrt() < 1.0e-9 {
            (x, y)
        } else {
            (f64::NAN, f64::NAN)
        }
    }

    /// Newton steps on `distort(x, y) = (xd, yd)` from `(x, y)`, with a central-difference
    /// Jacobian (the model is a cheap polynomial; an analytic one would add code, not accuracy).
    fn newton_undistort(&self, xd: f64, yd: f64, mut x: f64, mut y: f64) -> (f64, f64) {
        const H: f64 = 1.0e-7;
        for _ in 0..UNDISTORT_NEWTON_ITERS {
            let (fx, fy) = self.distort_normalized(x, y);
            let (ex, ey) = (fx - xd, fy - yd);
            if ex.hypot(ey) < 1.0e-13 {
                break;
            }
            let (ax, ay) = self.distort_normalized(x + H, y);
            let (bx, by) = self.distort_normalized(x - H, y);
            let (cx, cy) = self.distort_normalized(x, y + H);
            let (dx, dy) = self.distort_normalized(x, y - H);
            let (j11, j21) = ((ax - bx) / (2.0 * H), (ay - by) / (2.0 * H));
            let (j12, j22) = ((cx - dx) / (2.0 * H), (cy - dy) / (2.0 * H));
            let det = j11 * j22 - j12 * j21;
            if !det.is_finite() || det.abs() <= 1.0e-12 {
                break;
            }
            x -= (j22 * ex - j12 * ey) / det;
            y -= (j11 * ey - j21 * ex) / det;
        }
        (x, y)
    }

    /// Where the distorted pixel `(u, v)` (as detected in a frame) lies in the ideal image.
    pub fn undistort_point(&self, u: f64, v: f64) -> (f64, f64) {
        let xd = (u - self.cx) / self.fx;
        let yd = (v - self.cy) / self.fy;
        let (x, y) = self.undistort_normalized(xd, yd);
        (self.fx * x + self.cx, self.fy * y + self.cy)
    }

    /// Project a point in camera coordinates (Z forward) to distorted pixel coordinates.
    pub fn project(&self, p: [f64; 3]) -> (f64, f64) {
        let (x, y) = (p[0] / p[2], p[1] / p[2]);
        let (xd, yd) = self.distort_normalized(x, y);
        (self.fx * xd + self.cx, self.fy * yd + self.cy)
    }

    /// Check that the numbers describe a plausible camera. `source` names where they came
    /// from (a file name, or "calibration") so the error can say so.
    ///
    /// # Errors
    /// [`CameraError::InvalidParameter`] naming the first offending key, its value and the
    /// allowed range.
    pub fn validate(&self, source: &str) -> Result<(), CameraError> {
        let (w, h) = (self.image_width as f64, self.image_height as f64);
        let bad = |key: &'static str, value: f64, expected: String| {
            Err(CameraError::InvalidParameter {
                source_name: source.to_string(),
                key,
                value,
                expected,
            })
        };
        if self.image_width < 2 || self.image_height < 2 {
            let v = self.image_width.min(self.image_height) as f64;
            let key = if self.image_width < 2 {
                "image_width"
            } else {
                "image_height"
            };
            return bad(key, v, ">= 2".into());
        }
        // A focal length below 1/100 of the image (a >175° pinhole field of view) or above 100x
        // the image size (a telescope) is not a dashcam calibration but a mix-up of units.
        let diag = w.hypot(h);
        for (key, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !v.is_finite() || v < diag * 0.01 || v > diag * 100.0 {
                return bad(
                    key,
                    v,
                    format!(
                        "{:.1}..{:.1} for a {}x{} image",
                        diag * 0.01,
                        diag * 100.0,
                        w,
                        h
                    ),
                );
            }
        }
        for (key, v, n) in [("cx", self.cx, w), ("cy", self.cy, h)] {
            if !v.is_finite() || v < 0.0 || v > n {
                return bad(key, v, format!("0..{n}"));
            }
        }
        for (key, v) in [
            ("k1", self.k1),
            ("k2", self.k2),
            ("p1", self.p1),
            ("p2", self.p2),
            ("k3", self.k3),
        ] {
            if !v.is_finite() || v.abs() > MAX_ABS_DISTORTION {
                return bad(
                    key,
                    v,
                    format!("-{MAX_ABS_DISTORTION}..{MAX_ABS_DISTORTION}"),
                );
            }
        }
        self.check_invertible(source)
    }

    /// The distortion must be undone one to one over the image: along every ray from the
    /// principal point, each pixel's ideal position maps back onto it, and farther pixels lie
    /// farther out. A polynomial that folds over inside the image (`k1 = 50`) has no such
    /// inverse, and lanes measured through it are wildly and confidently wrong.
    ///
    /// The check runs out to [`MONOTONIC_SHARE`] of each ray, not to the very corner: a
    /// chessboard calibration is a polynomial fitted where the boards were, and a strong barrel
    /// fit (OpenCV's as much as ours) often folds in the last few per cent towards a corner that
    /// no board reached. The lane search never looks there, the picture's remap (ideal →
    /// distorted) stays defined, and rejecting such a fit would refuse most real calibrations.
    fn check_invertible(&self, source: &str) -> Result<(), CameraError> {
        // 16 rays (the corners and edge midpoints among them), 64 steps each: a fold spans many
        // pixels, and this costs well under a millisecond per file.
        const RAYS: usize = 16;
        const STEPS: usize = 64;
        let (w, h) = (
            self.image_width as f64 - 1.0,
            self.image_height as f64 - 1.0,
        );
        let border = |a: f64| -> (f64, f64) {
            // A point on the image border at angle `a` seen from the principal point.
            let (dx, dy) = (a.cos(), a.sin());
            let tx = if dx > 0.0 {
                (w - self.cx) / dx
            } else if dx < 0.0 {
                -self.cx / dx
            } else {
                f64::INFINITY
            };
            let ty = if dy > 0.0 {
                (h - self.cy) / dy
            } else if dy < 0.0 {
                -self.cy / dy
            } else {
                f64::INFINITY
            };
            let t = tx.min(ty).max(0.0);
            (self.cx + t * dx, self.cy + t * dy)
        };
        let mut ends: Vec<(f64, f64)> = (0..RAYS)
            .map(|i| border(i as f64 * std::f64::consts::TAU / RAYS as f64))
            .collect();
        ends.extend([(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]);
        for (ex, ey) in ends {
            let mut last_r = 0.0;
            for s in 1..=STEPS {
                let f = s as f64 / STEPS as f64;
                if f > MONOTONIC_SHARE {
                    break;
                }
                let (u, v) = (self.cx + f * (ex - self.cx), self.cy + f * (ey - self.cy));
                let (iu, iv) = self.undistort_point(u, v);
                let (bu, bv) = self.distort_pixel(iu, iv);
                let r = (iu - self.cx).hypot(iv - self.cy);
                let ratio = r / (u - self.cx).hypot(v - self.cy);
                if !MAGNIFICATION.contains(&ratio) {
                    return Err(CameraError::ImplausibleDistortion {
                        source_name: source.to_string(),
                        coefficients: [self.k1, self.k2, self.p1, self.p2, self.k3],
                        at: (u, v),
                        size: (self.image_width, self.image_height),
                        ratio,
                        range: (*MAGNIFICATION.start(), *MAGNIFICATION.end()),
                    });
                }
                let round_trip = (bu - u).hypot(bv - v);
                if !(round_trip < 0.01 && r > last_r) {
                    return Err(CameraError::NotInvertible {
                        source_name: source.to_string(),
                        coefficients: [self.k1, self.k2, self.p1, self.p2, self.k3],
                        at: (u, v),
                        size: (self.image_width, self.image_height),
                    });
                }
                last_r = r;
            }
        }
        Ok(())
    }

    /// The same camera at another resolution (a calibration made on stills, used on video).
    ///
    /// Pixel-unit intrinsics scale with the image; the distortion coefficients act on
    /// normalised coordinates and stay. Pixel centres are at integer coordinates, so the
    /// principal point maps as `c' = (c + 0.5) * s − 0.5`. A size change returns a warning
    /// because it only holds if the video is the same sensor area, merely resampled.
    ///
    /// # Errors
    /// [`CameraError::AspectMismatch`] if the aspect ratio differs (a crop, not a resample:
    /// scaling would silently give a wrong principal point), or a zero target size.
    pub fn scaled_to(
        &self,
        width: u32,
        height: u32,
    ) -> Result<(CameraModel, Option<Warning>), CameraError> {
        if width == self.image_width && height == self.image_height {
            return Ok((*self, None));
        }
        if width == 0 || height == 0 || self.image_width == 0 || self.image_height == 0 {
            return Err(CameraError::AspectMismatch {
                from: (self.image_width, self.image_height),
                to: (width, height),
            });
        }
        let sx = width as f64 / self.image_width as f64;
        let sy = height as f64 / self.image_height as f64;
        if ((sx / sy) - 1.0).abs() > ASPECT_TOLERANCE {
            return Err(CameraError::AspectMismatch {
                from: (self.image_width, self.image_height),
                to: (width, height),
            });
        }
        let scaled = CameraModel {
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
            image_width: width,
            image_height: height,
            ..*self
        };
        let warning = Warning::Rescaled {
            from: (self.image_width, self.image_height),
            to: (width, height),
        };
        Ok((scaled, Some(warning)))
    }
}

/// The Udacity dashcam as OpenCV's `calibrateCamera` calibrated it (17 of the 20 chessboard
/// photos, RMS 1.00 px): the reference the calibration tests compare with, and the synthetic
/// generator's default camera.
pub fn udacity_reference() -> CameraModel {
    CameraModel {
        k1: -0.247,
        k2: -0.025,
        p1: -0.0007,
        p2: 0.0001,
        k3: 0.011,
        ..CameraModel::pinhole(1156.5, 1151.3, 671.3, 389.2, 1280, 720)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undistort_inverts_distort_at_the_corner() {
        let c = udacity_reference();
        let (u, v) = c.distort_pixel(0.0, 0.0);
        let (x, y) = c.undistort_point(u, v);
        assert!(x.abs() < 1e-6 && y.abs() < 1e-6, "{x} {y}");
    }

    /// Issue 19: `k1 = 50` was accepted and warped the lane beyond recognition.
    #[test]
    fn distortion_that_folds_over_or_shrinks_the_image_is_rejected() {
        let c = CameraModel {
            k1: 50.0,
            ..udacity_reference()
        };
        let e = c.validate("cam.toml").unwrap_err().to_string();
        assert!(
            e.contains("cam.toml") && e.contains("no dashcam lens"),
            "{e}"
        );
        // Barrel distortion whose polynomial turns back inside the image (r·(1 − 1.5 r²) peaks at
        // r = 0.47; the corners are at 0.63).
        let c = CameraModel {
            k1: -1.5,
            k2: 0.0,
            k3: 0.0,
            ..udacity_reference()
        };
        assert!(c.validate("x").is_err());
        udacity_reference().validate("x").unwrap();
        CameraModel::pinhole(1000.0, 1000.0, 640.0, 360.0, 1280, 720)
            .validate("x")
            .unwrap();
    }

    #[test]
    fn validate_names_the_key_and_range() {
        let c = CameraModel {
            cx: 5000.0,
            ..udacity_reference()
        };
        let msg = c.validate("cam.yaml").unwrap_err().to_string();
        assert!(
            msg.contains("cam.yaml") && msg.contains("cx") && msg.contains("5000"),
            "{msg}"
        );
        let c = CameraModel {
            k2: f64::NAN,
            ..udacity_reference()
        };
        assert!(c.validate("x").unwrap_err().to_string().contains("k2"));
        let c = CameraModel {
            fx: -3.0,
            ..udacity_reference()
        };
        assert!(c.validate("x").unwrap_err().to_string().contains("fx"));
        udacity_reference().validate("x").unwrap();
    }

    #[test]
    fn scaling_keeps_distortion_and_scales_pixels() {
        let c = udacity_reference();
        let (s, w) = c.scaled_to(640, 360).unwrap();
        assert!(w.is_some());
        assert!((s.fx - c.fx / 2.0).abs() < 1e-9);
        assert!((s.cx - ((c.cx + 0.5) / 2.0 - 0.5)).abs() < 1e-9);
        assert_eq!(s.k1, c.k1);
        // The same physical point lands on the scaled pixel.
        let (u, v) = c.distort_pixel(100.0, 50.0);
        let (us, vs) = s.distort_pixel((100.0 + 0.5) / 2.0 - 0.5, (50.0 + 0.5) / 2.0 - 0.5);
        assert!((us - ((u + 0.5) / 2.0 - 0.5)).abs() < 1e-9);
        assert!((vs - ((v + 0.5) / 2.0 - 0.5)).abs() < 1e-9);
        let (same, none) = c.scaled_to(1280, 720).unwrap();
        assert_eq!(same, c);
        assert!(none.is_none());
        assert!(matches!(
            c.scaled_to(1280, 960),
            Err(CameraError::AspectMismatch { .. })
        ));
    }
}

#[cfg(test)]
mod proptests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Over the whole (distorted) frame, undistorting then distorting returns the pixel.
        #[test]
        fn distort_of_undistort_is_identity(u in 0.0f64..1280.0, v in 0.0f64..720.0) {
            let c = udacity_reference();
            let (x, y) = c.undistort_point(u, v);
            prop_assert!(x.is_finite() && y.is_finite());
            let (u2, v2) = c.distort_pixel(x, y);
            prop_assert!((u2 - u).abs() < 1e-6 && (v2 - v).abs() < 1e-6, "{u},{v} -> {u2},{v2}");
        }

        /// Same with a strong barrel lens and tangential terms, at a different size.
        #[test]
        fn inverse_holds_for_strong_distortion(u in 0.0f64..640.0, v in 0.0f64..480.0) {
            let c = CameraModel {
                k1: -0.35,
                k2: 0.12,
                p1: 0.002,
                p2: -0.001,
                ..CameraModel::pinhole(500.0, 505.0, 318.0, 243.0, 640, 480)
            };
            let (x, y) = c.undistort_point(u, v);
            let (u2, v2) = c.distort_pixel(x, y);
            prop_assert!((u2 - u).abs() < 1e-6 && (v2 - v).abs() < 1e-6, "{u},{v} -> {u2},{v2}");
        }
    }
}
