//! The automatic view of one video file: sample it ([`super::sample`]), then estimate
//! ([`super::auto`]). What `lanetrack run` does before the first frame when no `[warp] src` is
//! configured (one view per stretch between the camera's moves, [`super::moves`]), and what
//! `calibrate-warp` does on a video (one view).

use std::path::Path;

use crate::camera::CameraModel;

use super::sample::{sample_video, SamplePlan, Sampled};
use crate::video::VideoError;
use lanetrack_core::view::moves::{find_moves, Move};
use lanetrack_core::view::{AutoWarp, LumaSample, ViewError, ViewEstimator};

/// Why a video's view was not found: the file could not be read, or what was read showed no
/// usable road. (The core's [`ViewError`] knows nothing of video files.)
#[derive(Debug, thiserror::Error)]
pub enum VideoViewError {
    #[error(transparent)]
    Video(#[from] VideoError),
    #[error(transparent)]
    View(#[from] ViewError),
}

/// The view of the camera that filmed `path`, by `estimator`, from frames spread over it;
/// `camera` (scaled to the video) undistorts them (its focal length is the estimator's to
/// know: [`ViewEstimator::camera_focal`]).
///
/// # Errors
/// [`VideoViewError::Video`] when the file cannot be read, [`ViewError::NoRoad`] (as
/// [`VideoViewError::View`]) when too few frames show a lane.
pub fn video_view(
    estimator: &ViewEstimator,
    path: &Path,
    plan: &SamplePlan,
    camera: Option<&CameraModel>,
) -> Result<AutoWarp, VideoViewError> {
    let sampled = sample_video(path, plan, camera, estimator.stop())?;
    Ok(estimator.samples(&sampled.samples)?)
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

/// The views of the camera that filmed `path`, as [`video_view`] finds one, but one per
/// stretch between the places where the camera moved for good ([`super::moves`]): the first
/// from the beginning, each later one from half way between the samples around its move. A
/// file sampled from its first seconds only (it cannot seek) gets one view. `accept` says
/// whether a view can be used (its trapezoid lies inside the picture); a later stretch whose
/// view cannot be found or used is taken as part of the stretch before it.
///
/// # Errors
/// As [`video_view`], for a file in which no view is found at all (or the first stretch's
/// cannot be used: then [`ViewError::OutsidePicture`]).
pub fn video_views(
    estimator: &ViewEstimator,
    path: &Path,
    plan: &SamplePlan,
    camera: Option<&CameraModel>,
    accept: &dyn Fn(&AutoWarp) -> Result<(), ViewError>,
) -> Result<Vec<ViewSegment>, VideoViewError> {
    let sampled = sample_video(path, plan, camera, estimator.stop())?;
    Ok(views_from(estimator, &sampled, accept)?)
}

/// [`video_views`] on frames already sampled (a stream's first seconds,
/// [`super::sample::sample_stream`]): one view per stretch between the camera's moves when the
/// samples are spread over the file, else one view.
///
/// # Errors
/// [`ViewError::NoRoad`] when too few frames show a lane, [`ViewError::OutsidePicture`] when the
/// first stretch's view cannot be used.
pub fn views_from(
    estimator: &ViewEstimator,
    sampled: &Sampled,
    accept: &dyn Fn(&AutoWarp) -> Result<(), ViewError>,
) -> Result<Vec<ViewSegment>, ViewError> {
    let samples = &sampled.samples;
    let (mut moves, first_pass) = if sampled.spread {
        let (vps, first_pass) = estimator.vanishing_points(samples)?;
        let times: Vec<f64> = samples.iter().map(|s| s.pts_s).collect();
        (
            find_moves(&vps, &times, estimator.frame_size().0),
            first_pass,
        )
    } else {
        (Vec::new(), None)
    };
    let estimate = |s: &[LumaSample]| {
        // The move check's line search is the estimate's first on the whole file (the usual
        // case, no move); a stretch has its own bonnet row and so its own search.
        let first = first_pass.as_ref().filter(|_| s.len() == samples.len());
        let e = estimator.samples_after(s, first)?;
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
