//! Finding the bird's-eye warp of a new camera from one picture of a straight road
//! (`lanetrack calibrate-warp`): the two lane lines from the straight-lane detector
//! ([`crate::hough`]: Canny, probabilistic Hough, paint test, IQR rule, mean line per side),
//! their vanishing point, and the trapezoid between them.

use crate::frame::Yuv420;
use crate::hough::{HoughBuffers, HoughConfig, HoughDetector, HoughRejection, Line};
use crate::lane::config::WarpConfig;
use crate::markings::{peak_over_road, PAINT_CONTRAST};

// The trapezoid's near edge, as a fraction of the frame height (just above a typical bonnet),
// and its far edge: the automatic view's rules, for one picture.
use super::types::{FAR_EDGE_FRACTION, NEAR_EDGE_MAX as NEAR_EDGE};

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

/// The length of road a warp's bird's-eye view covers, measured from a dashed line in it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DashMeasurement {
    /// Bird's-eye rows from one dash's far end to the next one's.
    pub period_rows: f64,
    /// Full dash periods seen (dash starts minus one).
    pub periods: usize,
    /// `dash_period_m · height / period_rows`.
    pub view_length_m: f64,
}

/// A dashed line is on for at most this fraction of the view (a solid line is on throughout).
const DASH_MAX_ON: f64 = 0.7;

/// Measure the road length the bird's-eye view `view` covers from the dashes of whichever of
/// the two lines is dashed: in a bird's-eye view rows are proportional to distance, so the rows
/// between the far ends of consecutive dashes are one dash period (`dash_period_m`: 12 m for
/// US highways' 10 ft dash + 30 ft gap and for the 3 m + 9 m of many others). The lines run
/// down the columns at `line_cols`. `None` when neither line shows two whole dashes.
pub fn measure_dashes(
    view: &Yuv420,
    line_cols: [f64; 2],
    band_px: usize,
    dash_period_m: f64,
) -> Option<DashMeasurement> {
    let (w, h) = (view.width, view.height);
    let best = line_cols
        .iter()
        .filter_map(|&col| {
            let c = col.round() as i64;
            let on: Vec<bool> = (0..h)
                .map(|y| {
                    let row = &view.y[y * w..(y + 1) * w];
                    // Clamped to the row: the edge columns stand in for the road beyond them.
                    let at = |x: i64| {
                        row.get(x.clamp(0, w as i64 - 1) as usize)
                            .map_or(0, |&v| i32::from(v))
                    };
                    peak_over_road(at, c, band_px as i64) > PAINT_CONTRAST
                })
                .collect();
            let on_rows = on.iter().filter(|&&b| b).count();
            if on_rows as f64 > DASH_MAX_ON * h as f64 {
                return None;
            }
            // Far ends of dashes: rows where paint starts after a gap of at least a few rows
            // (single missing rows inside a dash are noise, not gaps).
            let min_gap = (h / 40).max(2);
            let mut starts = Vec::new();
            let mut gap = 0usize;
            for (y, &b) in on.iter().enumerate() {
                if b {
                    // (A dash already on at the top row has no far end in view: gap is 0.)
                    if gap >= min_gap {
                        starts.push(y);
                    }
                    gap = 0;
                } else {
                    gap += 1;
                }
            }
            (starts.len() >= 2).then(|| {
                let periods = starts.len() - 1;
                let period_rows = (starts[periods] - starts[0]) as f64 / periods as f64;
                (periods, period_rows)
            })
        })
        .max_by_key(|&(periods, _)| periods)?;
    let (periods, period_rows) = best;
    Some(DashMeasurement {
        period_rows,
        periods,
        view_length_m: dash_period_m * h as f64 / period_rows,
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
    fn dashes_give_the_view_length_and_solid_lines_do_not() {
        // A 100x400 bird's-eye view: solid line at column 20, dashes at column 80 that are on
        // for 25 rows of every 100 (a 3 m + 9 m pattern at 12 m per 100 rows).
        let (w, h) = (100, 400);
        let mut v = Yuv420::new(w, h, ColorInfo::default());
        v.y.fill(60);
        for y in 0..h {
            for x in 18..23 {
                v.y[y * w + x] = 200;
            }
            if (y + 40) % 100 < 25 {
                for x in 78..83 {
                    v.y[y * w + x] = 200;
                }
            }
        }
        let m = measure_dashes(&v, [20.0, 80.0], 3, 12.0).unwrap();
        assert_eq!(m.period_rows, 100.0);
        assert!(m.periods >= 3);
        assert!((m.view_length_m - 48.0).abs() < 1e-9);
        // Only the solid line: nothing to measure.
        assert_eq!(measure_dashes(&v, [20.0, 20.0], 3, 12.0), None);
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
