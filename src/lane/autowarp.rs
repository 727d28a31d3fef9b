//! Finding the bird's-eye warp of a new camera from one picture of a straight road
//! (`lanetrack calibrate-warp`): the two lane lines from the straight-lane detector
//! ([`crate::hough`]: Canny, probabilistic Hough, paint test, IQR rule, mean line per side),
//! their vanishing point, and the trapezoid between them.

use super::config::WarpConfig;
use crate::frame::Yuv420;
use crate::hough::{HoughBuffers, HoughConfig, HoughDetector, HoughRejection, Line};

/// The trapezoid's near edge, as a fraction of the frame height (just above a typical bonnet).
const NEAR_EDGE: f64 = 0.95;
/// How far the trapezoid's far edge is from the vanishing point, as a fraction of the distance
/// from the vanishing point down to the near edge. 0.15 puts it about 30 m ahead for a car-mounted
/// camera, like the Udacity default.
const FAR_EDGE_FRACTION: f64 = 0.15;

/// What `calibrate-warp` found.
#[derive(Clone, Debug, PartialEq)]
pub struct WarpEstimate {
    /// The two lines, `x = x0 + dxdy · y` in frame pixels.
    pub left: Line,
    pub right: Line,
    /// Where the two lines meet (frame pixels).
    pub vanishing_point: (f64, f64),
    /// The warp with the new source trapezoid (other fields from `base`).
    pub warp: WarpConfig,
}

/// Why no warp could be found.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AutoWarpError {
    #[error("no {0} lane line found (is this a straight road with both lines visible?)")]
    NoLine(&'static str),
    #[error("the two lines do not meet above the road (vanishing point at row {0:.0})")]
    BadVanishingPoint(f64),
    #[error("cannot look for lines: {0}")]
    Detector(#[from] crate::hough::HoughError),
}

/// Find the two ego lane lines of an undistorted straight-road `frame` with the straight-lane
/// detector set up by `hough`, and the warp that makes them parallel: its source points lie on
/// the lines at the far and near edges.
///
/// # Errors
/// [`AutoWarpError`] when a line is missing, the geometry is implausible, or the detector
/// cannot work on a frame this size.
pub fn estimate_warp(
    frame: &Yuv420,
    base: &WarpConfig,
    hough: &HoughConfig,
) -> Result<WarpEstimate, AutoWarpError> {
    let (w, h) = (frame.width, frame.height);
    let detector = HoughDetector::new(hough, w, h)?;
    let m = detector.detect(&frame.y, &mut HoughBuffers::default());
    let left = m.lines.left.ok_or(AutoWarpError::NoLine("left"))?;
    let right = m.lines.right.ok_or(AutoWarpError::NoLine("right"))?;
    let bottom = NEAR_EDGE * h as f64;
    let (vx, vy) = match (m.vanishing_point, m.rejection) {
        (Some(vp), _) => vp,
        (None, Some(HoughRejection::BadVanishingPoint)) => {
            let vy = left.intersection(&right).map_or(f64::NAN, |p| p.1);
            return Err(AutoWarpError::BadVanishingPoint(vy));
        }
        (None, _) => return Err(AutoWarpError::BadVanishingPoint(f64::NAN)),
    };
    // The lines must meet well above the near edge: a vanishing point low in the picture means
    // the "lines" found were something else (or the road is not straight).
    if !(vy.is_finite() && vy > 0.0 && vy < bottom - 0.15 * h as f64) {
        return Err(AutoWarpError::BadVanishingPoint(vy));
    }
    let top = vy + FAR_EDGE_FRACTION * (bottom - vy);
    let (fw, fh) = (w as f64, h as f64);
    let pt = |l: &Line, y: f64| [l.x_at(y) / fw, y / fh];
    let mut warp = base.clone();
    warp.src = [
        pt(&left, top),
        pt(&right, top),
        pt(&right, bottom),
        pt(&left, bottom),
    ];
    Ok(WarpEstimate {
        left,
        right,
        vanishing_point: (vx, vy),
        warp,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::ColorInfo;

    /// A dark frame with two bright lines meeting at (320, 200) of a 640x360 frame, in
    /// perspective: their width shrinks towards the vanishing point, so both edges of each
    /// painted line point at it, as on a real road.
    fn road() -> Yuv420 {
        let mut f = Yuv420::new(640, 360, ColorInfo::default());
        for row in 205..360 {
            let t = (row as f64 - 200.0) / 160.0;
            let half_width = 8.0 * t;
            for sign in [-1.0, 1.0] {
                let x = 320.0 + sign * t * 250.0;
                for c in 0..640 {
                    if (c as f64 - x).abs() <= half_width {
                        f.y[row * 640 + c] = 220;
                    }
                }
            }
        }
        f
    }

    #[test]
    fn finds_both_lines_and_their_vanishing_point() {
        let e = estimate_warp(&road(), &WarpConfig::default(), &HoughConfig::default()).unwrap();
        let (vx, vy) = e.vanishing_point;
        assert!(
            (vx - 320.0).abs() < 6.0 && (vy - 200.0).abs() < 8.0,
            "vp ({vx}, {vy})"
        );
        assert!(e.left.dxdy < 0.0 && e.right.dxdy > 0.0);
        // Source points lie on the painted lines (the detector averages the paint's two edges).
        let b = e.warp.src[3];
        let t = (b[1] * 360.0 - 200.0) / 160.0;
        let expect = 320.0 - t * 250.0;
        let half_width = 8.0 * t;
        assert!(
            (b[0] * 640.0 - expect).abs() <= half_width + 4.0,
            "{} vs {expect}",
            b[0] * 640.0
        );
    }

    #[test]
    fn a_blank_frame_has_no_lines() {
        let f = Yuv420::new(640, 360, ColorInfo::default());
        assert_eq!(
            estimate_warp(&f, &WarpConfig::default(), &HoughConfig::default()).unwrap_err(),
            AutoWarpError::NoLine("left")
        );
    }
}
