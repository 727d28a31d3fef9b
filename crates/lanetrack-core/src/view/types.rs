//! The automatic view's shared vocabulary: the samples it reads, what it assumes, why it fails,
//! and the geometry rules every step of it (and `calibrate-warp`'s single-picture estimate)
//! obeys, and the estimator itself ([`ViewEstimator`]: its settings here, its entry points
//! beside the steps they start from). A leaf: the orchestrator (`auto`) and its helpers import
//! it, never the other way.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::hough::HoughConfig;
use crate::lane::config::WarpConfig;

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

/// The fields of view an estimate may assume, degrees: from a narrow telephoto dashcam to a
/// fisheye's picture taken as distortion-free (past 170° the pinhole focal length is near 0).
pub const HFOV_DEG_RANGE: crate::range::Expected = crate::range::Expected::closed(20.0, 170.0);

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
    #[error("stopped before the view was found")]
    Stopped,
    #[error("cannot start a thread for the view's line search: {0}")]
    Thread(std::io::Error),
}

/// The bird's-eye view's estimator for one camera: the size of its frames, the view to start
/// from (`base`: the view's size and margin), the line finder's thresholds (its region of
/// interest is replaced), what is assumed where the pictures do not say, and the CPU budget
/// and stop flag of the run it serves. Built once; its entry points are
/// [`ViewEstimator::picture`] and [`ViewEstimator::samples`] (the automatic view),
/// [`ViewEstimator::vanishing_points`] (each sample's own, for the move check),
/// [`ViewEstimator::straight_road`] (`calibrate-warp`'s single picture) and
/// [`ViewEstimator::dash_length`]; the video crate adds a video file's.
#[derive(Clone, Debug)]
pub struct ViewEstimator<'a> {
    pub(crate) frame_w: usize,
    pub(crate) frame_h: usize,
    pub(crate) base: WarpConfig,
    pub(crate) hough: HoughConfig,
    pub(crate) opts: AutoWarpOptions,
    pub(crate) threads: usize,
    pub(crate) stop: Option<&'a AtomicBool>,
}

impl<'a> ViewEstimator<'a> {
    /// The estimator for frames of `frame_w x frame_h`, on as many threads as there are cores
    /// and with no stop flag.
    pub fn new(
        frame_w: usize,
        frame_h: usize,
        base: &WarpConfig,
        hough: &HoughConfig,
        opts: &AutoWarpOptions,
    ) -> Self {
        ViewEstimator {
            frame_w,
            frame_h,
            base: base.clone(),
            hough: hough.clone(),
            opts: opts.clone(),
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            stop: None,
        }
    }

    /// The camera model's focal length (frame pixels) where the options gave none.
    pub fn camera_focal(mut self, focal_px: Option<f64>) -> Self {
        self.opts.focal_px = self.opts.focal_px.or(focal_px);
        self
    }

    /// At most `n` threads for the line searches (the run's CPU budget; at least one).
    pub fn threads(mut self, n: usize) -> Self {
        self.threads = n.max(1);
        self
    }

    /// Give up with [`ViewError::Stopped`] once `stop` is set.
    pub fn stop_flag(mut self, stop: &'a AtomicBool) -> Self {
        self.stop = Some(stop);
        self
    }

    /// What is assumed where the pictures do not say (with the camera's focal length).
    pub fn options(&self) -> &AutoWarpOptions {
        &self.opts
    }

    /// The stop flag it gives up on, for the steps before it (the sampling of a video).
    pub fn stop(&self) -> Option<&'a AtomicBool> {
        self.stop
    }

    /// The frames' size (width, height).
    pub fn frame_size(&self) -> (usize, usize) {
        (self.frame_w, self.frame_h)
    }

    /// [`ViewError::Stopped`] once the stop flag is set.
    pub(crate) fn check_stop(&self) -> Result<(), ViewError> {
        match self.stop {
            Some(s) if s.load(Ordering::Relaxed) => Err(ViewError::Stopped),
            _ => Ok(()),
        }
    }
}

/// Whether two lines crossing at `vp`, `xl` and `xr` apart at the near edge (row `bottom`) of
/// a picture `w x h`, can be a lane's: they meet above the road, well up from the near edge,
/// roughly ahead, and are a plausible lane apart at the bottom. The one rule for every
/// estimate of the view, from many frames or one picture.
pub(crate) fn plausible_pair(
    vp: (f64, f64),
    xl: f64,
    xr: f64,
    bottom: f64,
    w: f64,
    h: f64,
) -> bool {
    let (vx, vy) = vp;
    vy.is_finite()
        && vy > 0.1 * h
        && vy < bottom - 0.15 * h
        && (-0.25 * w..1.25 * w).contains(&vx)
        && xr - xl > 0.15 * w
}

/// The trapezoid's far edge, as a share of the way from the near edge's distance to the
/// horizon in rows: 0.15 puts it about 5.7 near-edge distances ahead (about 30 m for a
/// car-mounted camera), as the built-in Udacity warp does.
pub(super) const FAR_EDGE_FRACTION: f64 = 0.15;
/// The near edge: just above the bonnet (this share of the frame height above its top edge),
/// and never below this share of the frame height.
pub(super) const NEAR_EDGE_ABOVE_BONNET: f64 = 0.005;
pub(super) const NEAR_EDGE_MAX: f64 = 0.95;
/// Frames needed to trust a consensus: this share of the samples, and at least `MIN_FRAMES`.
pub(super) const MIN_SHARE: f64 = 0.2;
pub const MIN_FRAMES: usize = 3;
/// The view lengths an estimate may give, metres (the dashes' shortest lag is one period in the
/// longest).
pub(super) const MIN_VIEW_LENGTH_M: f64 = 5.0;
pub const MAX_VIEW_LENGTH_M: f64 = 200.0;
