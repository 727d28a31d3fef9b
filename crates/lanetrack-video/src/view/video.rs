//! The automatic view of one video file: sample it ([`super::sample`]), then estimate
//! ([`super::auto`]). What `lanetrack run` does before the first frame when no `[warp] src` is
//! configured (one view per stretch between the camera's moves, [`super::moves`]), and what
//! `calibrate-warp` does on a video (one view).

use std::path::Path;

use crate::camera::CameraModel;
use crate::hough::HoughConfig;
use crate::lane::config::WarpConfig;

use super::sample::{sample_video, SamplePlan, Sampled};
use crate::video::VideoError;
use lanetrack_core::view::auto::{
    estimate_auto_warp, estimate_auto_warp_after, sample_vanishing_points, AutoWarp,
    AutoWarpOptions, LumaSample, ViewError,
};
use lanetrack_core::view::moves::{find_moves, Move};

/// Why a video's view was not found: the file could not be read, or what was read showed no
/// usable road. (The core's [`ViewError`] knows nothing of video files.)
#[derive(Debug, thiserror::Error)]
pub enum VideoViewError {
    #[error(transparent)]
    Video(#[from] VideoError),
    #[error(transparent)]
    View(#[from] ViewError),
}

/// Estimate the view of the camera that filmed `path` from frames spread over it, for frames
/// of `size` (width, height); `camera` (scaled to the video) undistorts them and gives the focal
/// length.
///
/// # Errors
/// [`VideoViewError::Video`] when the file cannot be read, [`ViewError::NoRoad`] (as
/// [`VideoViewError::View`]) when too few frames show a lane.
pub fn estimate_video_warp(
    path: &Path,
    size: (usize, usize),
    camera: Option<&CameraModel>,
    base: &WarpConfig,
    hough: &HoughConfig,
    plan: &SamplePlan,
    opts: &AutoWarpOptions,
) -> Result<AutoWarp, VideoViewError> {
    let sampled = sample_video(path, plan, camera)?;
    let opts = with_camera_focal(opts, camera);
    Ok(estimate_auto_warp(
        &sampled.samples,
        size.0,
        size.1,
        base,
        hough,
        &opts,
    )?)
}

/// One stretch of a file seen from one mount, and its view.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewSegment {
    /// The move that starts it (`None` for the first stretch, which starts at the beginning).
    pub moved: Option<Move>,
    /// Where the stretch begins, seconds of the stream: half way between the samples before
    /// and after the move (so within half their spacing of it); minus infinity for the first.
    pub from_s: f64,
    pub estimate: AutoWarp,
}

/// Estimate the views of the camera that filmed `path`, as [`estimate_video_warp`] does, but
/// one per stretch between the places where the camera moved for good ([`super::moves`]): the
/// first from the beginning, each later one from half way between the samples around its move.
/// A file sampled from its first seconds only (it cannot seek) gets one view. `accept` says
/// whether a view can be used (its trapezoid lies inside the picture); a later stretch whose
/// view cannot be found or used is taken as part of the stretch before it.
///
/// # Errors
/// As [`estimate_video_warp`], for a file in which no view is found at all (or the first
/// stretch's cannot be used: then [`ViewError::OutsidePicture`]).
// Over 7 parameters: the view estimators' shared list (size, camera, base warp, line finder,
// plan, options) and the caller's test; one estimator built once is where they are to go.
#[allow(clippy::too_many_arguments)]
pub fn estimate_video_views(
    path: &Path,
    size: (usize, usize),
    camera: Option<&CameraModel>,
    base: &WarpConfig,
    hough: &HoughConfig,
    plan: &SamplePlan,
    opts: &AutoWarpOptions,
    accept: &dyn Fn(&AutoWarp) -> Result<(), ViewError>,
) -> Result<Vec<ViewSegment>, VideoViewError> {
    let sampled = sample_video(path, plan, camera)?;
    Ok(estimate_views_from(
        &sampled, size, camera, base, hough, opts, accept,
    )?)
}

/// [`estimate_video_views`] on frames already sampled (a stream's first seconds,
/// [`super::sample::sample_stream`]): one view per stretch between the camera's moves when the
/// samples are spread over the file, else one view.
///
/// # Errors
/// [`ViewError::NoRoad`] when too few frames show a lane, [`ViewError::OutsidePicture`] when the
/// first stretch's view cannot be used.
pub fn estimate_views_from(
    sampled: &Sampled,
    size: (usize, usize),
    camera: Option<&CameraModel>,
    base: &WarpConfig,
    hough: &HoughConfig,
    opts: &AutoWarpOptions,
    accept: &dyn Fn(&AutoWarp) -> Result<(), ViewError>,
) -> Result<Vec<ViewSegment>, ViewError> {
    let opts = with_camera_focal(opts, camera);
    let samples = &sampled.samples;
    let (mut moves, first_pass) = if sampled.spread {
        let (vps, first_pass) = sample_vanishing_points(samples, hough)?;
        let times: Vec<f64> = samples.iter().map(|s| s.pts_s).collect();
        (find_moves(&vps, &times, size.0), first_pass)
    } else {
        (Vec::new(), None)
    };
    let estimate = |s: &[LumaSample]| {
        // The move check's line search is the estimate's first on the whole file (the usual
        // case, no move); a stretch has its own bonnet row and so its own search.
        let first = first_pass.as_ref().filter(|_| s.len() == samples.len());
        let e = estimate_auto_warp_after(s, size.0, size.1, base, hough, &opts, first)?;
        accept(&e).map(|()| e)
    };
    'again: loop {
        let mut out = Vec::with_capacity(moves.len() + 1);
        let starts = std::iter::once(0).chain(moves.iter().map(|m| m.at));
        let ends = moves
            .iter()
            .map(|m| m.at)
            .chain(std::iter::once(samples.len()));
        for (i, (a, b)) in starts.zip(ends).enumerate() {
            let moved = i.checked_sub(1).map(|k| moves[k]);
            match (estimate(&samples[a..b]), moved) {
                (Ok(estimate), _) => out.push(ViewSegment {
                    moved,
                    from_s: moved
                        .map_or(f64::NEG_INFINITY, |m| (m.between_s.0 + m.between_s.1) / 2.0),
                    estimate,
                }),
                // The first stretch, or the whole file, without a view: nothing to fall back on.
                (Err(e), None) if moves.is_empty() => return Err(e),
                // The stretch joins the one before it (the first joins the second).
                (Err(_), _) => {
                    moves.remove(i.saturating_sub(1));
                    continue 'again;
                }
            }
        }
        return Ok(out);
    }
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
    let sample = lanetrack_core::view::luma::reduce(frame, 0.0);
    let opts = with_camera_focal(opts, camera);
    estimate_auto_warp(&[sample], frame.width, frame.height, base, hough, &opts)
}

/// `opts` with the camera model's focal length where none was given.
fn with_camera_focal(opts: &AutoWarpOptions, camera: Option<&CameraModel>) -> AutoWarpOptions {
    AutoWarpOptions {
        focal_px: opts.focal_px.or(camera.map(|c| c.fx)),
        ..opts.clone()
    }
}
