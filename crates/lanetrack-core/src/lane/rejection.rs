//! Why a frame's lane measurement was not accepted: one variant per check, with the measured
//! value and the limit it broke, as the report's `reason` prints it.

use std::fmt;

use crate::track::Side;

/// Why a frame's measurement is not `detected`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rejection {
    /// No pair of line bases a plausible lane width apart (e.g. a blank or uniform frame).
    NoBases,
    /// A line had too few pixels to fit.
    NoFit(Side),
    TooFewPixels {
        side: Side,
        pixels: usize,
        min: usize,
    },
    TooShort {
        side: Side,
        span: f64,
        min: f64,
    },
    Residual {
        side: Side,
        rms_m: f64,
        max: f64,
    },
    LaneWidth {
        width_m: f64,
        min: f64,
        max: f64,
    },
    NotParallel {
        spread_m: f64,
        max: f64,
    },
    Curvature {
        radius_m: f64,
        min: f64,
    },
    /// The car is not between the two lines: a neighbouring lane, not the ego lane.
    NotEgoLane {
        offset_m: f64,
        width_m: f64,
    },
    /// A crosswalk crosses the view: the lane ends there.
    Crossing {
        distance_m: f64,
    },
    /// A line's pixels are no denser on it than beside it: not a painted stripe.
    NotPaint {
        side: Side,
        contrast: f64,
        min: f64,
    },
}

impl Rejection {
    /// The road says the lane ends here (a crosswalk): a track must not be carried across it.
    pub fn ends_the_lane(&self) -> bool {
        matches!(self, Rejection::Crossing { .. })
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Rejection::NoBases => write!(f, "no pair of line bases a lane width apart"),
            Rejection::NoFit(s) => write!(f, "{s} line: too few pixels to fit"),
            Rejection::TooFewPixels { side, pixels, min } => {
                write!(f, "{side} line: {pixels} pixels (need >= {min})")
            }
            Rejection::TooShort { side, span, min } => {
                write!(f, "{side} line spans {span:.2} of the view (need >= {min})")
            }
            Rejection::Residual { side, rms_m, max } => {
                write!(f, "{side} line: RMS residual {rms_m:.2} m (max {max})")
            }
            Rejection::LaneWidth { width_m, min, max } => {
                write!(f, "lane width {width_m:.2} m (expected {min} ..= {max})")
            }
            Rejection::NotParallel { spread_m, max } => {
                write!(
                    f,
                    "lines not parallel: width varies by {spread_m:.2} m (max {max})"
                )
            }
            Rejection::Curvature { radius_m, min } => {
                write!(f, "radius {radius_m:.0} m (expected >= {min})")
            }
            Rejection::NotEgoLane { offset_m, width_m } => write!(
                f,
                "not the ego lane: the car is {offset_m:.2} m from the centre of a {width_m:.2} m lane"
            ),
            Rejection::Crossing { distance_m } => {
                write!(f, "a crosswalk {distance_m:.1} m ahead: the lane ends there")
            }
            Rejection::NotPaint {
                side,
                contrast,
                min,
            } => write!(
                f,
                "{side} line: not a painted stripe (on/beside density {contrast:.1}, need >= {min})"
            ),
        }
    }
}
