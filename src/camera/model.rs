//! Pinhole intrinsics with Brown–Conrady radial (k1, k2, k3) and tangential (p1, p2) distortion,
//! in OpenCV's convention, so imported OpenCV calibrations mean the same numbers.

use serde::{Deserialize, Serialize};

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
}
