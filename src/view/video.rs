//! The automatic view of one video file: sample it ([`super::sample`]), then estimate
//! ([`super::auto`]). What `lanetrack run` does before the first frame when no `[warp] src` is
//! configured, and what `calibrate-warp` does on a video.

use std::path::Path;

use crate::camera::CameraModel;
use crate::hough::HoughConfig;
use crate::lane::config::WarpConfig;

use super::auto::{estimate_auto_warp, AutoWarp, AutoWarpOptions, ViewError};
use super::sample::{sample_video, SamplePlan};

/// Estimate the view of the camera that filmed `path` from frames spread over it, for frames
/// of `size` (width, height); `camera` (scaled to the video) undistorts them and gives the focal
/// length.
///
/// # Errors
/// [`ViewError::Video`] when the file cannot be read, [`ViewError::NoRoad`] when too few frames
/// show a lane.
pub fn estimate_video_warp(
    path: &Path,
    size: (usize, usize),
    camera: Option<&CameraModel>,
    base: &WarpConfig,
    hough: &HoughConfig,
    plan: &SamplePlan,
    opts: &AutoWarpOptions,
) -> Result<AutoWarp, ViewError> {
    let sampled = sample_video(path, plan, camera)?;
    let opts = AutoWarpOptions {
        focal_px: opts.focal_px.or(camera.map(|c| c.fx)),
        ..opts.clone()
    };
    estimate_auto_warp(&sampled.samples, size.0, size.1, base, hough, &opts)
}

/// The automatic view from one picture (`lanetrack frame` without a configured warp): the
/// estimator of a video's view on a single frame, `frame` already undistorted when `camera`
/// is given (which then also gives the focal length). With one picture no bonnet can be told
/// from the road and no dash period measured, so the view's length comes from the focal length.
///
/// # Errors
/// [`ViewError::NoRoad`] when the picture does not show two lane lines meeting above the road.
pub fn estimate_picture_warp(
    frame: &crate::frame::Yuv420,
    camera: Option<&CameraModel>,
    base: &WarpConfig,
    hough: &HoughConfig,
    opts: &AutoWarpOptions,
) -> Result<AutoWarp, ViewError> {
    let sample = super::sample::reduce(frame, 0.0);
    let opts = AutoWarpOptions {
        focal_px: opts.focal_px.or(camera.map(|c| c.fx)),
        ..opts.clone()
    };
    estimate_auto_warp(&[sample], frame.width, frame.height, base, hough, &opts)
}
