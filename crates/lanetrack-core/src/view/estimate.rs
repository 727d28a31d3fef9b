//! Finding the bird's-eye warp of a new camera from one picture of a straight road
//! (`lanetrack calibrate-warp`): the two lane lines from the straight-lane detector
//! ([`crate::hough`]: Canny, probabilistic Hough, paint test, IQR rule, mean line per side),
//! their vanishing point, and the trapezoid between them.

use crate::frame::Yuv420;
use crate::hough::{HoughBuffers, HoughDetector, HoughRejection, Line};
use crate::lane::config::WarpConfig;

// The trapezoid's near edge (the lowest the automatic view puts it, as no bonnet can be told
// from the road in one picture) and its far edge, and the rule for a lane's two lines: the
// automatic view's, for one picture.
use super::types::{plausible_pair, ViewEstimator, FAR_EDGE_FRACTION, NEAR_EDGE_MAX};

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

/// Why no warp could be found in a picture of a straight road.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StraightRoadError {
    #[error("no {0} lane line found (is this a straight road with both lines visible?)")]
    NoLine(&'static str),
    #[error("the two lines do not meet above the road (vanishing point at row {0:.0})")]
    BadVanishingPoint(f64),
    #[error("cannot look for lines: {0}")]
    Detector(#[from] crate::hough::HoughError),
}

impl ViewEstimator<'_> {
    /// Find the two ego lane lines of an undistorted straight-road `frame` with the
    /// straight-lane detector set up by the estimator's line finder settings, and the warp
    /// that makes them parallel: its source points lie on the lines at the far and near edges
    /// (the estimator's `base` gives the rest).
    ///
    /// # Errors
    /// [`StraightRoadError`] when a line is missing, the geometry is implausible, or the
    /// detector cannot work on a frame this size.
    pub fn straight_road(&self, frame: &Yuv420) -> Result<WarpEstimate, StraightRoadError> {
        let (w, h) = (frame.width, frame.height);
        let detector = HoughDetector::new(&self.hough, w, h)?;
        let m = detector.detect(&frame.y, &mut HoughBuffers::default());
        let left = m.lines.left.ok_or(StraightRoadError::NoLine("left"))?;
        let right = m.lines.right.ok_or(StraightRoadError::NoLine("right"))?;
        let bottom = NEAR_EDGE_MAX * h as f64;
        let (vx, vy) = match (m.vanishing_point, m.rejection) {
            (Some(vp), _) => vp,
            (None, Some(HoughRejection::BadVanishingPoint)) => {
                let vy = left.intersection(&right).map_or(f64::NAN, |p| p.1);
                return Err(StraightRoadError::BadVanishingPoint(vy));
            }
            (None, _) => return Err(StraightRoadError::BadVanishingPoint(f64::NAN)),
        };
        // The lines must meet well above the near edge, as a lane's do in every estimate of
        // the view: a vanishing point low in the picture means the "lines" found were
        // something else (or the road is not straight).
        let (fw, fh) = (w as f64, h as f64);
        let (xl, xr) = (left.x_at(bottom), right.x_at(bottom));
        if !plausible_pair((vx, vy), xl, xr, bottom, fw, fh) {
            return Err(StraightRoadError::BadVanishingPoint(vy));
        }
        let top = vy + FAR_EDGE_FRACTION * (bottom - vy);
        let pt = |l: &Line, y: f64| [l.x_at(y) / fw, y / fh];
        let mut warp = self.base.clone();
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::ColorInfo;
    use crate::hough::HoughConfig;
    use crate::view::AutoWarpOptions;

    fn estimator() -> ViewEstimator<'static> {
        let opts = AutoWarpOptions::default();
        ViewEstimator::new(
            640,
            360,
            &WarpConfig::default(),
            &HoughConfig::default(),
            &opts,
        )
    }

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
        let e = estimator().straight_road(&road()).unwrap();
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
            estimator().straight_road(&f).unwrap_err(),
            StraightRoadError::NoLine("left")
        );
    }
}
