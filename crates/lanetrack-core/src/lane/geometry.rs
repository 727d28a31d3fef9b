//! Lane geometry in metres from bird's-eye fits: curvature at the car, centre offset, width.
//!
//! The bird's-eye view is a scaled top view of the road plane, so metres are pixels times the
//! per-axis scale from [`super::config::WarpConfig`]. The view starts some metres ahead of the
//! car; the car's own row (below the view) is where offset and curvature are read.

use super::config::LaneConfig;
use super::error::LaneError;
use super::fit::{fit_slope, fit_x, Fit};
use super::warp::BirdsEyeWarp;
use crate::camera::CameraModel;

/// A camera further than this behind the start of the view, and further than the view is long,
/// is not a dashcam looking at the road ahead; the warp is then taken to be a hand-drawn
/// trapezoid with no metric meaning beyond the view, and measurements stay at the view's bottom
/// row. The view's own length counts too because a long lens sees the road only from further
/// ahead: a 34° lens 1.8 m up and tilted 0.08 rad up sees it from 20 m (its picture's bottom
/// row) and has its view from 25 to 120 m; held to 20 m, its offset was read at the picture's
/// bottom middle 20 m ahead instead of under the camera, which a camera turned 0.03 rad on its
/// mount sees 0.6 m aside (and the car's own heading moved it by 25 m × the heading).
const MAX_CAMERA_BEHIND_VIEW_M: f64 = 20.0;
/// Largest tilt, across the view, of the bird's-eye line through the camera's ground point (the
/// camera's sideways direction): beyond it the camera looks well off the road's direction, or the
/// trapezoid is not a rectangle on the road.
const MAX_CAMERA_LINE_TILT: f64 = 0.1;

/// Bird's-eye column and row of the road point under the camera, `None` when the warp does not
/// place it plausibly behind the view (see [`BirdsEyeWarp::camera_ground_point`]).
fn camera_point(warp: &BirdsEyeWarp, car_col: f64, y_bottom: f64, ym: f64) -> Option<(f64, f64)> {
    let m = &warp.undistorted_from_birdseye.m;
    // The camera's sideways line in bird's-eye coordinates: m20·x + m21·y + m22 = 0.
    let level = m[(2, 1)].abs() > 1e-12 && (m[(2, 0)] / m[(2, 1)]).abs() < MAX_CAMERA_LINE_TILT;
    warp.camera_ground_point(car_col).filter(|&(_, y)| {
        let behind_m = (y - y_bottom) * ym;
        level && y >= y_bottom && behind_m <= MAX_CAMERA_BEHIND_VIEW_M.max(y_bottom * ym)
    })
}

/// The bird's-eye view of `frame_w x frame_h` frames that `config` describes: the warp and the
/// view's scale in metres, with the vehicle's column and the camera's row in it. Both detectors
/// measure in it.
///
/// # Errors
/// Whatever [`LaneConfig::validate`] and [`BirdsEyeWarp::new`] report, and
/// [`LaneError::FrameSize`] for frames smaller than 16x16.
pub fn birdseye_view(
    config: &LaneConfig,
    frame_w: usize,
    frame_h: usize,
    camera: Option<&CameraModel>,
) -> Result<(BirdsEyeWarp, ViewScale), LaneError> {
    config.validate()?;
    if frame_w < 16 || frame_h < 16 {
        return Err(LaneError::FrameSize {
            width: frame_w,
            height: frame_h,
        });
    }
    let warp = BirdsEyeWarp::new(&config.warp, frame_w, frame_h, camera)?;
    let xm = config.warp.xm_per_px();
    let ym = config.warp.ym_per_px();
    // The vehicle is on the camera's optical axis: the principal point's column when the
    // camera is calibrated (a forward-looking camera on the car's centre line), else the
    // frame's middle column.
    let car_col = warp
        .camera
        .map(|c| c.cx)
        .unwrap_or(frame_w as f64 / 2.0 - 0.5);
    let y_bottom = (config.warp.height - 1) as f64;
    // The car is where the camera is: the road point under it, which a camera turned on its
    // mount (yaw) does not see at its picture's bottom middle (that is `distance · tan(yaw)`
    // sideways: 13 cm at 6 m and 0.02 rad). Without a plausible ground point, the picture's
    // bottom middle and the view's bottom row.
    let (vehicle_x, y_camera) = match camera_point(&warp, car_col, y_bottom, ym) {
        Some(p) => p,
        None => (
            warp.birdseye_from_undistorted(car_col, frame_h as f64 - 1.0)
                .map(|p| p.0)
                .unwrap_or(config.warp.width as f64 / 2.0),
            y_bottom,
        ),
    };
    let scale = ViewScale {
        xm,
        ym,
        y_car: y_bottom,
        y_camera,
        vehicle_x,
    };
    Ok((warp, scale))
}

/// Scale and reference points of one bird's-eye view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewScale {
    /// Metres per pixel across / along the road.
    pub xm: f64,
    pub ym: f64,
    /// The view's bottom row, where the lane width is checked.
    pub y_car: f64,
    /// Row of the road point under the camera (at or below `y_car`, outside the view): offset
    /// and curvature are measured there, where the vehicle is.
    pub y_camera: f64,
    /// Bird's-eye column of the camera's optical centre line (the vehicle centre).
    pub vehicle_x: f64,
}

/// Signed curvature (1/m, positive = the road bends right) of a fit at row `y`.
pub fn curvature_per_m(f: &Fit, y: f64, s: &ViewScale) -> f64 {
    // x_m = A·y_m² + B·y_m + C with A = a·xm/ym², B = b·xm/ym. Rows grow towards the car, but
    // the second derivative does not change sign when the axis is flipped, so a > 0 (x grows
    // going away from the car on both sides of the vertex) means a right-hand bend.
    let a_m = f[0] * s.xm / (s.ym * s.ym);
    let slope_m = fit_slope(f, y) * s.xm / s.ym;
    2.0 * a_m / (1.0 + slope_m * slope_m).powf(1.5)
}

/// Radius (m) of a signed curvature; infinite for a straight line.
pub fn radius_from_curvature(k: f64) -> f64 {
    if k == 0.0 {
        f64::INFINITY
    } else {
        1.0 / k.abs()
    }
}

/// The mean of two fits: the lane's centre line.
pub fn centre_fit(l: &Fit, r: &Fit) -> Fit {
    [
        (l[0] + r[0]) / 2.0,
        (l[1] + r[1]) / 2.0,
        (l[2] + r[2]) / 2.0,
    ]
}

/// Signed offset (m) of the vehicle from the lane centre at the car, positive = vehicle right.
pub fn offset_m(l: &Fit, r: &Fit, s: &ViewScale) -> f64 {
    let centre = (fit_x(l, s.y_camera) + fit_x(r, s.y_camera)) / 2.0;
    (s.vehicle_x - centre) * s.xm
}

/// Lane width (m) at row `y`.
pub fn width_m(l: &Fit, r: &Fit, y: f64, s: &ViewScale) -> f64 {
    (fit_x(r, y) - fit_x(l, y)) * s.xm
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: ViewScale = ViewScale {
        xm: 0.02,
        ym: 0.05,
        y_car: 599.0,
        y_camera: 599.0,
        vehicle_x: 200.0,
    };

    #[test]
    fn straight_lines_have_infinite_radius_and_centred_offset() {
        let (l, r) = ([0.0, 0.0, 100.0], [0.0, 0.0, 300.0]);
        let k = curvature_per_m(&centre_fit(&l, &r), S.y_car, &S);
        assert_eq!(radius_from_curvature(k), f64::INFINITY);
        assert_eq!(offset_m(&l, &r, &S), 0.0);
        assert!((width_m(&l, &r, 0.0, &S) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn circle_radius_is_recovered() {
        // x_m = y_m² / (2R) near the vertex: a = xm... choose R = 500 m with vertex at the car.
        let r_m = 500.0;
        let a_m = 1.0 / (2.0 * r_m);
        let a = a_m * S.ym * S.ym / S.xm;
        let f = [a, -2.0 * a * S.y_car, 200.0 + a * S.y_car * S.y_car];
        let k = curvature_per_m(&f, S.y_car, &S);
        assert!((radius_from_curvature(k) - r_m).abs() < 1e-6);
        assert!(k > 0.0, "a > 0 bends right");
    }

    #[test]
    fn vehicle_right_of_centre_is_positive() {
        let (l, r) = ([0.0, 0.0, 90.0], [0.0, 0.0, 290.0]);
        assert!((offset_m(&l, &r, &S) - 0.2).abs() < 1e-12);
    }
}
