//! Camera calibration from chessboard photos.
//!
//! Pipeline: [`detect::detect_board`] finds the labelled inner corners per image; each view's
//! homography gives Zhang's closed-form intrinsics and poses ([`zhang`]); Levenberg–Marquardt
//! ([`lm`]) then refines pinhole + Brown–Conrady intrinsics and all poses together, minimising
//! the reprojection error. [`render`] draws synthetic views through a known camera, the ground
//! truth the tests check the pipeline against.

pub mod board;
pub mod detect;
mod error;
pub mod lm;
pub mod preview;
pub mod render;
pub mod zhang;

use std::path::{Path, PathBuf};

use nalgebra::Matrix3;

pub use board::{BoardSize, BoardSpec};
pub use detect::{detect_board, BoardDetection, LabelledCorner, SkipReason};
pub use error::CalibError;
pub use render::render_chessboard_view;

use crate::camera::CameraModel;
use lm::{Observations, Params, N_INTRINSICS};

/// Fewest board views for a calibration: Zhang needs three for a general `K` (two with zero
/// skew), and distortion needs more; below this the fit is not trustworthy.
pub const MIN_VIEWS: usize = 3;

/// Images whose width/height differ from the others by at most this many pixels are used as
/// they are. The Udacity set has two 1281x721 photos among 1280x720 ones: an extra column and
/// row at the right/bottom edge, which moves no corner measured from the top-left.
pub const SIZE_TOLERANCE_PX: u32 = 1;

/// Which parameters the refinement may change. The default frees all nine, like OpenCV.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CalibOptions {
    /// Keep k3 at zero (OpenCV's `CALIB_FIX_K3`): with few or frontal views k3 trades off
    /// against k1/k2 and can run wild outside the area the boards covered.
    pub fix_k3: bool,
    /// Keep p1 = p2 = 0.
    pub zero_tangential: bool,
    /// Also use boards cut off by the frame edge (see [`detect_board`] for when their labels
    /// are trusted). Off by default: whole boards only is OpenCV's behaviour, so results
    /// compare with OpenCV calibrations of the same photos.
    pub allow_partial: bool,
}

/// One view that took part in the calibration.
#[derive(Clone, Debug)]
pub struct ViewResult {
    pub name: String,
    pub detection: BoardDetection,
    /// RMS reprojection error of this view's corners, pixels.
    pub rms_px: f64,
    /// Board → camera pose.
    pub rotation: nalgebra::Rotation3<f64>,
    pub translation: nalgebra::Vector3<f64>,
}

/// The result of [`calibrate`].
#[derive(Clone, Debug)]
pub struct Calibration {
    pub camera: CameraModel,
    /// sqrt(sum of squared reprojection distances / number of points): OpenCV's RMS.
    pub rms_px: f64,
    pub views: Vec<ViewResult>,
    pub iterations: usize,
}

/// Calibrate from detected boards in images of `width x height`.
///
/// # Errors
/// [`CalibError::TooFewViews`] with fewer than [`MIN_VIEWS`] views,
/// [`CalibError::Degenerate`] when the views do not determine the intrinsics,
/// [`CalibError::Implausible`] when the fit ends at parameters that fail validation.
pub fn calibrate(
    detections: &[(String, BoardDetection)],
    board: &BoardSpec,
    width: u32,
    height: u32,
    options: &CalibOptions,
) -> Result<Calibration, CalibError> {
    if detections.len() < MIN_VIEWS {
        return Err(CalibError::TooFewViews {
            used: detections.len(),
            needed: MIN_VIEWS,
            reasons: String::from("-"),
        });
    }
    let s = board.square_mm;
    let views: Vec<Observations> = detections
        .iter()
        .map(|(_, d)| Observations {
            obj: d
                .corners
                .iter()
                .map(|c| [c.i as f64 * s, c.j as f64 * s])
                .collect(),
            img: d.corners.iter().map(|c| [c.x, c.y]).collect(),
        })
        .collect();
    let degenerate = || CalibError::Degenerate {
        what: "a board view's homography (are its corners collinear?)",
    };
    let hs: Vec<Matrix3<f64>> = views
        .iter()
        .map(|v| zhang::homography(&v.obj, &v.img).ok_or_else(degenerate))
        .collect::<Result<_, _>>()?;
    let [fx, fy, cx, cy] = zhang::intrinsics(&hs, width, height)?;
    let k = Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0);
    let mut poses = Vec::with_capacity(hs.len());
    for h in &hs {
        let (r, t) = zhang::pose(h, &k).ok_or(CalibError::Degenerate {
            what: "a board pose from its homography",
        })?;
        let a = r.scaled_axis();
        poses.push([a.x, a.y, a.z, t.x, t.y, t.z]);
    }
    let mut params = Params {
        intrinsics: [fx, fy, cx, cy, 0.0, 0.0, 0.0, 0.0, 0.0],
        poses,
    };
    // Two stages: first the pinhole and the dominant radial terms from the linear start, then
    // everything. Freeing all five coefficients at once from zero lets k3 and the tangential
    // terms soak up the pose errors of the closed-form start and wander off.
    let mut iterations = lm::refine(
        &views,
        &mut params,
        [true, true, true, true, true, true, false, false, false],
    );
    let mut free = [true; N_INTRINSICS];
    free[8] = !options.fix_k3;
    free[6] = !options.zero_tangential;
    free[7] = !options.zero_tangential;
    iterations += lm::refine(&views, &mut params, free);

    let camera = params.camera(width, height);
    camera
        .validate("calibration")
        .map_err(CalibError::Implausible)?;
    let sq = lm::squared_errors(&params, &views);
    let total: f64 = sq.iter().sum();
    let npts: usize = views.iter().map(|v| v.obj.len()).sum();
    let rms_px = (total / npts as f64).sqrt();
    let results = detections
        .iter()
        .zip(&sq)
        .enumerate()
        .map(|(i, ((name, det), e))| {
            let (rotation, translation) = params.pose(i);
            ViewResult {
                name: name.clone(),
                detection: det.clone(),
                rms_px: (e / det.corners.len() as f64).sqrt(),
                rotation,
                translation,
            }
        })
        .collect();
    Ok(Calibration {
        camera,
        rms_px,
        views: results,
        iterations,
    })
}

/// What happened to each input image of [`calibrate_images`].
#[derive(Clone, Debug)]
pub struct ImageReport {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    /// `Ok` with the detection if the board was used, else why not.
    pub outcome: Result<BoardDetection, SkipReason>,
}

/// Read, check and detect every image, then calibrate.
///
/// All images must be within [`SIZE_TOLERANCE_PX`] of the most common size, which becomes the
/// calibration's image size.
///
/// # Errors
/// [`CalibError::NoImages`], [`CalibError::ReadImage`] naming the unreadable file,
/// [`CalibError::SizeMismatch`] naming the odd one out, [`CalibError::NoBoardFound`] when no
/// image had a usable board, and the errors of [`calibrate`].
pub fn calibrate_images(
    paths: &[PathBuf],
    board: &BoardSpec,
    options: &CalibOptions,
) -> Result<(Calibration, Vec<ImageReport>), CalibError> {
    if paths.is_empty() {
        return Err(CalibError::NoImages);
    }
    let mut grays = Vec::with_capacity(paths.len());
    for p in paths {
        let img = image::open(p).map_err(|source| CalibError::ReadImage {
            path: p.clone(),
            source,
        })?;
        grays.push(img.to_luma8());
    }
    let (w, h) = common_size(paths, &grays)?;
    let size = BoardSize {
        cols: board.cols,
        rows: board.rows,
    };
    let mut reports = Vec::with_capacity(paths.len());
    let mut used = Vec::new();
    for (p, g) in paths.iter().zip(&grays) {
        let outcome = detect_board(g, size, options.allow_partial);
        if let Ok(d) = &outcome {
            used.push((file_name(p), d.clone()));
        }
        reports.push(ImageReport {
            path: p.clone(),
            width: g.width(),
            height: g.height(),
            outcome,
        });
    }
    let reasons = || {
        reports
            .iter()
            .filter_map(|r| {
                r.outcome
                    .as_ref()
                    .err()
                    .map(|e| format!("{}: {e}", r.path.display()))
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    if used.is_empty() {
        return Err(CalibError::NoBoardFound {
            board: format!("{}x{}", board.cols, board.rows),
            tried: paths.len(),
            reasons: reasons(),
        });
    }
    if used.len() < MIN_VIEWS {
        return Err(CalibError::TooFewViews {
            used: used.len(),
            needed: MIN_VIEWS,
            reasons: reasons(),
        });
    }
    let cal = calibrate(&used, board, w, h, options)?;
    Ok((cal, reports))
}

/// The most common image size; every image must be within the tolerance of it.
fn common_size(paths: &[PathBuf], grays: &[image::GrayImage]) -> Result<(u32, u32), CalibError> {
    let mut counts: Vec<((u32, u32), usize)> = Vec::new();
    for g in grays {
        let s = g.dimensions();
        match counts.iter_mut().find(|(k, _)| *k == s) {
            Some((_, n)) => *n += 1,
            None => counts.push((s, 1)),
        }
    }
    // Ties go to the first size seen, so the result does not depend on hash order.
    let mut best = counts[0];
    for c in &counts {
        if c.1 > best.1 {
            best = *c;
        }
    }
    let (ew, eh) = best.0;
    for (p, g) in paths.iter().zip(grays) {
        let (gw, gh) = g.dimensions();
        if gw.abs_diff(ew) > SIZE_TOLERANCE_PX || gh.abs_diff(eh) > SIZE_TOLERANCE_PX {
            return Err(CalibError::SizeMismatch {
                path: p.clone(),
                width: gw,
                height: gh,
                expected_w: ew,
                expected_h: eh,
                tolerance: SIZE_TOLERANCE_PX,
            });
        }
    }
    Ok((ew, eh))
}

/// The file name for reports and the TOML's `images_used`.
pub fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    /// Board poses seen from a camera ~0.5 m away, tilted in different directions so the
    /// homographies constrain all intrinsics (Zhang needs non-parallel boards).
    fn poses() -> Vec<Isometry3<f64>> {
        let tilts = [
            (0.0, 0.0, 0.0),
            (0.45, 0.0, 0.1),
            (-0.45, 0.1, -0.1),
            (0.0, 0.5, 0.2),
            (0.1, -0.5, 0.0),
            (0.35, 0.35, -0.3),
            (-0.3, -0.35, 0.25),
        ];
        let offsets = [
            (-100.0, -62.0, 420.0),
            (-60.0, -40.0, 400.0),
            (-150.0, -80.0, 430.0),
            (-130.0, -90.0, 450.0),
            (-40.0, -50.0, 420.0),
            (-110.0, -30.0, 440.0),
            (-70.0, -100.0, 430.0),
        ];
        tilts
            .iter()
            .zip(offsets)
            .map(|(&(rx, ry, rz), (tx, ty, tz))| {
                // Rotate about the board's middle so a tilted board stays in view.
                let centre = Vector3::new(100.0, 62.5, 0.0);
                let r = UnitQuaternion::from_euler_angles(rx, ry, rz);
                let t = Vector3::new(tx, ty, tz) + centre - r * centre;
                Isometry3::from_parts(Translation3::from(t), r)
            })
            .collect()
    }

    #[test]
    fn synthetic_views_recover_the_camera() {
        let truth = CameraModel {
            k1: -0.18,
            k2: 0.04,
            p1: 0.0005,
            p2: -0.0003,
            ..CameraModel::pinhole(620.0, 610.0, 322.0, 236.0, 640, 480)
        };
        let board = BoardSpec::new(9, 6, 25.0).unwrap();
        let size = BoardSize { cols: 9, rows: 6 };
        let mut dets = Vec::new();
        for (i, pose) in poses().iter().enumerate() {
            let img = render_chessboard_view(&truth, pose, &board, 3);
            match detect_board(&img, size, false) {
                Ok(d) => dets.push((format!("view{i}"), d)),
                Err(e) => {
                    let _ = img.save(format!("/tmp/lanetrack_synthetic_view{i}.png"));
                    panic!("view {i}: {e}");
                }
            }
        }
        let cal = calibrate(
            &dets,
            &board,
            640,
            480,
            &CalibOptions {
                fix_k3: true,
                ..CalibOptions::default()
            },
        )
        .unwrap();
        let c = cal.camera;
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(c.fx, truth.fx) < 0.01, "fx {} vs {}", c.fx, truth.fx);
        assert!(rel(c.fy, truth.fy) < 0.01, "fy {} vs {}", c.fy, truth.fy);
        assert!(rel(c.cx, truth.cx) < 0.01, "cx {} vs {}", c.cx, truth.cx);
        assert!(rel(c.cy, truth.cy) < 0.01, "cy {} vs {}", c.cy, truth.cy);
        assert!(
            (c.k1 - truth.k1).abs() < 0.01,
            "k1 {} vs {}",
            c.k1,
            truth.k1
        );
        assert!(cal.rms_px < 0.3, "rms {}", cal.rms_px);
    }

    #[test]
    fn renderer_puts_corners_where_the_camera_projects_them() {
        // A frontal view without distortion: inner corner (i, j) at a known pixel.
        let cam = CameraModel::pinhole(400.0, 400.0, 159.5, 119.5, 320, 240);
        let board = BoardSpec::new(4, 3, 20.0).unwrap();
        let pose = Isometry3::translation(-30.0, -20.0, 400.0);
        let img = render_chessboard_view(&cam, &pose, &board, 4);
        // Corner (0,0) projects to (159.5 - 30, 119.5 - 20); the square up-left of it is
        // black (ix + iy = -2, even), the one up-right white.
        let (u, v) = (129.5, 99.5);
        let px = |du: f64, dv: f64| img.get_pixel((u + du) as u32, (v + dv) as u32).0[0];
        assert!(
            px(-5.0, -5.0) < 60 && px(5.0, 5.0) < 60,
            "diagonal squares are black"
        );
        assert!(
            px(5.0, -5.0) > 200 && px(-5.0, 5.0) > 200,
            "the others white"
        );
    }
}
