//! The automatic view's shared vocabulary: the samples it reads, what it assumes, why it fails,
//! and the geometry rules every step of it (and `calibrate-warp`'s single-picture estimate)
//! obeys. A leaf: the orchestrator (`auto`) and its helpers import it, never the other way.

/// One sampled frame's luma, possibly reduced: `scale` frame pixels per sample pixel.
#[derive(Clone, Debug)]
pub struct LumaSample {
    pub y: Vec<u8>,
    pub width: usize,
    pub height: usize,
    pub scale: f64,
    pub pts_s: f64,
}

/// What the estimator assumes where the picture does not say.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoWarpOptions {
    /// The lane width the trapezoid's two sides are taken to be apart, metres.
    pub lane_width_m: f64,
    /// One dash plus one gap of a dashed line, metres (12: US 10 ft + 30 ft, and 3 m + 9 m).
    pub dash_period_m: f64,
    /// The camera's focal length in frame pixels, when a camera model gives it; else
    /// `hfov_deg` and the frame width give it.
    pub focal_px: Option<f64>,
    /// Horizontal field of view assumed without a camera model, degrees.
    pub hfov_deg: f64,
}

/// A typical windscreen dashcam's horizontal field of view once its picture is taken as
/// distortion-free (the Udacity camera's 1156 px focal length at 1280 px is 58°).
pub const DEFAULT_HFOV_DEG: f64 = 60.0;

impl Default for AutoWarpOptions {
    fn default() -> Self {
        AutoWarpOptions {
            lane_width_m: 3.7,
            dash_period_m: 12.0,
            focal_px: None,
            hfov_deg: DEFAULT_HFOV_DEG,
        }
    }
}

/// Why no view was found.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("no frames to look at")]
    NoFrames,
    #[error(
        "no road found: {found} of {sampled} sampled frames showed two lane lines meeting \
         above the road (expected at least {needed})"
    )]
    NoRoad {
        sampled: usize,
        found: usize,
        needed: usize,
    },
    #[error("cannot look for lines: {0}")]
    Detector(#[from] crate::hough::HoughError),
    #[error(
        "the view found reaches outside the picture (trapezoid corners {0:?}, as shares of it)"
    )]
    OutsidePicture([[f64; 2]; 4]),
    #[error("the view found is unusable: {0}")]
    Degenerate(#[from] crate::lane::LaneError),
}

/// The trapezoid's far edge, as a share of the way from the near edge's distance to the
/// horizon in rows: 0.15 puts it about 5.7 near-edge distances ahead (about 30 m for a
/// car-mounted camera), as the built-in Udacity warp does.
pub const FAR_EDGE_FRACTION: f64 = 0.15;
/// The near edge: just above the bonnet (this share of the frame height above its top edge),
/// and never below this share of the frame height.
pub const NEAR_EDGE_ABOVE_BONNET: f64 = 0.005;
pub const NEAR_EDGE_MAX: f64 = 0.95;
/// Frames needed to trust a consensus: this share of the samples, and at least `MIN_FRAMES`.
pub const MIN_SHARE: f64 = 0.2;
pub const MIN_FRAMES: usize = 3;
/// The view lengths an estimate may give, metres (the dashes' shortest lag is one period in the
/// longest).
pub const MIN_VIEW_LENGTH_M: f64 = 5.0;
pub const MAX_VIEW_LENGTH_M: f64 = 200.0;
