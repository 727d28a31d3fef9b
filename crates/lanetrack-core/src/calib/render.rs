//! Synthetic chessboard views through a known camera: ground truth for testing calibration
//! (and, later, for synthetic dashcam footage).
//!
//! Rendering runs the camera model backwards: for each sample of an output pixel, undistort
//! it to a ray, intersect the ray with the board plane and look up the square's colour. The
//! pixel value is the mean over `supersample²` samples, a box-filter anti-aliasing that gives
//! corners the grey ramps a real lens and sensor produce, so sub-pixel detection is exercised.

use image::GrayImage;
use nalgebra::{Isometry3, Point3, Vector3};

use super::board::BoardSpec;
use crate::camera::CameraModel;

/// Grey level of everything that is not the board (background wall).
const BACKGROUND: f64 = 110.0;
const WHITE: f64 = 235.0;
const BLACK: f64 = 25.0;
/// White margin around the outermost squares, in squares: detectors need the outer
/// squares' edges to contrast with something.
const MARGIN_SQUARES: f64 = 0.75;

/// Render the board seen from `pose` (board → camera: a board point `P` is at `pose * P` in
/// camera coordinates, Z forward, millimetres) through `camera`.
///
/// The board's inner corner `(i, j)` is at `(i, j) * square_mm` on the board plane Z = 0;
/// squares extend one square beyond the inner corners on each side.
pub fn render_chessboard_view(
    camera: &CameraModel,
    pose: &Isometry3<f64>,
    board: &BoardSpec,
    supersample: u32,
) -> GrayImage {
    let (w, h) = (camera.image_width, camera.image_height);
    let n = supersample.max(1);
    let inv = pose.inverse();
    // The camera centre and ray directions in board coordinates.
    let origin = inv * Point3::origin();
    let s = board.square_mm;
    let (x_min, x_max) = (
        -s * (1.0 + MARGIN_SQUARES),
        s * (board.cols as f64 + MARGIN_SQUARES),
    );
    let (y_min, y_max) = (
        -s * (1.0 + MARGIN_SQUARES),
        s * (board.rows as f64 + MARGIN_SQUARES),
    );
    let shade = |u: f64, v: f64| -> f64 {
        let (x, y) = camera.undistort_point(u, v);
        let (xn, yn) = ((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy);
        if !(xn.is_finite() && yn.is_finite()) {
            return BACKGROUND;
        }
        let d = inv * Vector3::new(xn, yn, 1.0);
        if d.z.abs() < 1e-12 {
            return BACKGROUND;
        }
        let lambda = -origin.z / d.z;
        if lambda <= 0.0 {
            return BACKGROUND;
        }
        let (bx, by) = (origin.x + lambda * d.x, origin.y + lambda * d.y);
        if bx < x_min || bx > x_max || by < y_min || by > y_max {
            return BACKGROUND;
        }
        let (ix, iy) = ((bx / s).floor() as i64, (by / s).floor() as i64);
        let inside = (-1..board.cols as i64).contains(&ix) && (-1..board.rows as i64).contains(&iy);
        if !inside {
            WHITE
        } else if (ix + iy).rem_euclid(2) == 0 {
            BLACK
        } else {
            WHITE
        }
    };
    let mut img = GrayImage::new(w, h);
    let step = 1.0 / n as f64;
    for (px, py, out) in img.enumerate_pixels_mut() {
        let mut acc = 0.0;
        for sy in 0..n {
            for sx in 0..n {
                // Sample centres spread evenly over the pixel, whose centre is (px, py).
                let u = px as f64 - 0.5 + (sx as f64 + 0.5) * step;
                let v = py as f64 - 0.5 + (sy as f64 + 0.5) * step;
                acc += shade(u, v);
            }
        }
        out.0[0] = (acc / (n * n) as f64).round().clamp(0.0, 255.0) as u8;
    }
    img
}
