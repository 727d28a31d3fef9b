//! The bird's-eye view a labelled set of still pictures is measured in.
//!
//! A benchmark's pictures come from one camera (TuSimple's) or one camera per folder (CULane's
//! drives), so by default the view is estimated once per group from a bounded spread of its
//! pictures, through the same [`ViewEstimator::samples`] a video's sampled frames go through:
//! many pictures show the bonnet (rows that stay the same) and the dash period, which one
//! picture cannot. `PerPicture` keeps `lanetrack frame`'s estimate from each picture alone, and
//! `Config` the configured `[warp]`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::error::EvalError;
use crate::camera::CameraModel;
use crate::frame::Yuv420;
use crate::hough::HoughConfig;
use crate::lane::config::WarpConfig;
use crate::lane::still::{yuv420_from_rgb, STILL_COLOR};
use crate::lane::LaneConfig;
use crate::remap::Yuv420Remap;
use crate::view::{AutoWarp, AutoWarpOptions, ViewEstimator};

/// At most this many pictures of a group are decoded for its view: as many frames as a video's
/// sampler wants (24), enough for the consensus to drop the pictures taken in a bend or a lane
/// change, and a bounded cost whatever the size of the set.
pub const SET_VIEW_PICTURES: usize = 24;

/// Where the view the pictures are measured in comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViewMode {
    /// The config's `[warp]` as it is.
    Config,
    /// One view per group (the whole TuSimple set, each CULane folder) from its pictures
    /// together.
    #[default]
    Set,
    /// Each picture's own view, estimated from it alone (`lanetrack frame`'s).
    PerPicture,
}

/// What every still-picture evaluation needs, validated once.
#[derive(Clone, Debug)]
pub struct StillsSetup {
    pub lane: LaneConfig,
    pub hough: HoughConfig,
    /// The pictures' camera (rescaled to each picture's size).
    pub camera: Option<CameraModel>,
    pub view: ViewMode,
    /// What the automatic view assumes (its lane width is the config's).
    pub auto: AutoWarpOptions,
    /// At most this many threads (the view's line search, the pictures).
    pub threads: usize,
}

impl StillsSetup {
    /// The setup with `lane`'s own view and defaults elsewhere.
    pub fn new(lane: LaneConfig) -> Self {
        let auto = AutoWarpOptions {
            lane_width_m: lane.warp.lane_width_m,
            ..AutoWarpOptions::default()
        };
        StillsSetup {
            lane,
            hough: HoughConfig::default(),
            camera: None,
            view: ViewMode::Set,
            auto,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

/// How one group's view was found, for the summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ViewNote {
    /// The group (the folder of a CULane drive; empty for a whole TuSimple set).
    pub group: String,
    pub pictures: usize,
    /// Pictures decoded for the estimate, and those it rests on.
    pub sampled: usize,
    pub used: usize,
    pub width: usize,
    pub height: usize,
    pub vanishing_point: Option<(f64, f64)>,
    pub view_length_m: Option<f64>,
    /// Why there is no view for the group (its pictures are then each given their own).
    pub error: Option<String>,
}

impl std::fmt::Display for ViewNote {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = if self.group.is_empty() {
            "the set".to_string()
        } else {
            self.group.clone()
        };
        match (&self.error, self.vanishing_point, self.view_length_m) {
            (None, Some((vx, vy)), Some(len)) => write!(
                f,
                "view of {what}: one for its {} pictures, estimated from {} of them together \
                 ({} used): vanishing point ({vx:.0}, {vy:.0}), {len:.1} m long",
                self.pictures, self.sampled, self.used
            ),
            (e, ..) => write!(
                f,
                "view of {what}: none from its pictures together ({}); each picture's own instead",
                e.as_deref().unwrap_or("no estimate")
            ),
        }
    }
}

/// The summary's lines saying where the view came from (one per group for a set's view).
pub(crate) fn write_view_lines(
    f: &mut std::fmt::Formatter<'_>,
    mode: ViewMode,
    notes: &[ViewNote],
) -> std::fmt::Result {
    match mode {
        ViewMode::Config => writeln!(f, "view:             the config's [warp]"),
        ViewMode::PerPicture => writeln!(
            f,
            "view:             each picture's own (--view per-picture)"
        ),
        ViewMode::Set => notes.iter().try_for_each(|n| writeln!(f, "{n}")),
    }
}

/// Decode a picture (any format the `image` crate reads) into the lane finder's frame layout.
///
/// # Errors
/// [`EvalError::Image`] naming the picture.
pub fn load_still(path: &Path) -> Result<Yuv420, EvalError> {
    let img = image::open(path)
        .map_err(|source| EvalError::Image {
            path: path.to_path_buf(),
            source,
        })?
        .to_rgb8();
    Ok(yuv420_from_rgb(&img, STILL_COLOR))
}

/// `n` indices spread evenly over `0..len` (all of them when `len <= n`).
pub fn spread(len: usize, n: usize) -> Vec<usize> {
    if len <= n {
        return (0..len).collect();
    }
    (0..n).map(|i| (2 * i + 1) * len / (2 * n)).collect()
}

/// The camera at one picture size, and the map that undistorts its pictures, built once per
/// size (a remap table costs as much as several pictures' detection).
#[derive(Default)]
pub struct Lenses {
    by_size: HashMap<(usize, usize), (CameraModel, Yuv420Remap)>,
}

impl Lenses {
    /// The camera scaled to `w x h` and its undistortion (`None` without a camera).
    ///
    /// # Errors
    /// [`EvalError::Camera`] when the camera does not fit the picture (named by `path`).
    pub fn at(
        &mut self,
        camera: Option<&CameraModel>,
        w: usize,
        h: usize,
        path: &Path,
    ) -> Result<Option<&(CameraModel, Yuv420Remap)>, EvalError> {
        let Some(cam) = camera else { return Ok(None) };
        let entry = match self.by_size.entry((w, h)) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => {
                let (scaled, _) =
                    cam.scaled_to(w as u32, h as u32)
                        .map_err(|source| EvalError::Camera {
                            path: path.to_path_buf(),
                            source: Box::new(source),
                        })?;
                let remap = crate::camera::undistort_remap(&scaled);
                e.insert((scaled, remap))
            }
        };
        Ok(Some(&*entry))
    }

    /// `frame` undistorted (as it is without a camera), with the camera's focal length.
    ///
    /// # Errors
    /// As [`Lenses::at`].
    pub fn undistorted(
        &mut self,
        camera: Option<&CameraModel>,
        frame: Yuv420,
        path: &Path,
    ) -> Result<(Yuv420, Option<f64>), EvalError> {
        match self.at(camera, frame.width, frame.height, path)? {
            Some((cam, remap)) => {
                let mut und = frame.clone();
                remap.apply(&frame, &mut und);
                Ok((und, Some(cam.fx)))
            }
            None => Ok((frame, None)),
        }
    }
}

/// The estimator for undistorted pictures of `w x h`.
fn estimator(setup: &StillsSetup, w: usize, h: usize, focal: Option<f64>) -> ViewEstimator<'_> {
    ViewEstimator::new(w, h, &setup.lane.warp, &setup.hough, &setup.auto)
        .camera_focal(focal)
        .threads(setup.threads)
}

/// One picture's own view (undistorted already): its warp, or why none.
pub fn picture_view(
    setup: &StillsSetup,
    undistorted: &Yuv420,
    focal: Option<f64>,
) -> Result<WarpConfig, String> {
    estimator(setup, undistorted.width, undistorted.height, focal)
        .picture(undistorted)
        .map(|e| e.warp)
        .map_err(|e| e.to_string())
}

/// A view and the picture size it was estimated at.
pub type SizedView = (WarpConfig, (usize, usize));

/// A group's view from a spread of its pictures, and the note saying how it was found. The
/// view is for the size of the first picture sampled; the others of that size join it.
///
/// # Errors
/// A sampled picture that cannot be decoded, or a camera that does not fit it.
pub fn group_view(
    setup: &StillsSetup,
    group: &str,
    pictures: &[PathBuf],
    lenses: &mut Lenses,
) -> Result<(Option<SizedView>, ViewNote), EvalError> {
    let mut note = ViewNote {
        group: group.to_string(),
        pictures: pictures.len(),
        sampled: 0,
        used: 0,
        width: 0,
        height: 0,
        vanishing_point: None,
        view_length_m: None,
        error: None,
    };
    let mut samples = Vec::new();
    let mut focal = None;
    for i in spread(pictures.len(), SET_VIEW_PICTURES) {
        let path = &pictures[i];
        let frame = load_still(path)?;
        if note.width == 0 {
            (note.width, note.height) = (frame.width, frame.height);
        }
        if (frame.width, frame.height) != (note.width, note.height) {
            continue;
        }
        let (und, f) = lenses.undistorted(setup.camera.as_ref(), frame, path)?;
        focal = f;
        samples.push(crate::view::luma::reduce(&und, samples.len() as f64));
    }
    note.sampled = samples.len();
    let found: Result<AutoWarp, String> = estimator(setup, note.width, note.height, focal)
        .samples(&samples)
        .map_err(|e| e.to_string());
    match found {
        Ok(est) => {
            note.used = est.frames_used;
            note.vanishing_point = Some(est.vanishing_point);
            note.view_length_m = Some(est.warp.view_length_m);
            Ok((Some((est.warp, (note.width, note.height))), note))
        }
        Err(e) => {
            note.error = Some(e);
            Ok((None, note))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_even_bounded_and_inside() {
        assert_eq!(spread(3, 24), vec![0, 1, 2]);
        let s = spread(100, 4);
        assert_eq!(s, vec![12, 37, 62, 87]);
        let s = spread(1000, SET_VIEW_PICTURES);
        assert_eq!(s.len(), SET_VIEW_PICTURES);
        assert!(s.windows(2).all(|w| w[0] < w[1]) && *s.last().unwrap() < 1000);
    }
}
