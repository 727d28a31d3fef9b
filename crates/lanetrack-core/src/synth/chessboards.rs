//! Chessboard views through a camera model, for testing `lanetrack calibrate` on pictures whose
//! camera is known (`lanetrack synth --chessboards DIR`).
//!
//! The poses are seeded: each board is tilted up to ~30° about each axis, held at a distance
//! where it fills about half the picture's width, and moved around the frame so that together
//! the views cover the corners, where the distortion is strongest. A pose is redrawn until every
//! square of the board lies inside the picture (a calibration needs whole boards).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::noise::SplitMix64;
use crate::calib::BoardSpec;
use crate::camera::CameraModel;

/// Samples per pixel side: enough anti-aliasing for sub-pixel corners.
pub const SUPERSAMPLE: u32 = 3;
/// Tilt range about the board's own x and y axes (rad), and the roll range.
const MAX_TILT_RAD: f64 = 0.55;
const MAX_ROLL_RAD: f64 = 0.3;
/// Fraction of the picture's width the board spans, frontally.
const WIDTH_FRACTION: (f64, f64) = (0.35, 0.55);
/// Keep every square this many pixels inside the picture.
const BORDER_PX: f64 = 8.0;
const MAX_TRIES_PER_VIEW: usize = 1000;

/// `count` seeded board poses (board → camera, millimetres) that keep the whole board in view.
/// `None` if the camera cannot see a whole board (a tiny or extremely distorted image).
pub fn chessboard_poses(
    camera: &CameraModel,
    board: &BoardSpec,
    count: usize,
    seed: u64,
) -> Option<Vec<Isometry3<f64>>> {
    let mut rng = SplitMix64::new(seed ^ 0xC4E5_5B0A_4D5B_0A4D);
    let (w, h) = (camera.image_width as f64, camera.image_height as f64);
    let s = board.square_mm;
    let bw = (board.cols + 1) as f64 * s;
    // The board's middle, in board coordinates (squares run from -s to cols·s).
    let centre = Vector3::new(
        (board.cols as f64 - 1.0) * s / 2.0,
        (board.rows as f64 - 1.0) * s / 2.0,
        0.0,
    );
    let mut poses = Vec::with_capacity(count);
    for view in 0..count {
        let mut found = None;
        for _ in 0..MAX_TRIES_PER_VIEW {
            let r = UnitQuaternion::from_euler_angles(
                rng.range(-MAX_TILT_RAD, MAX_TILT_RAD),
                rng.range(-MAX_TILT_RAD, MAX_TILT_RAD),
                rng.range(-MAX_ROLL_RAD, MAX_ROLL_RAD),
            );
            let z = camera.fx * bw / (rng.range(WIDTH_FRACTION.0, WIDTH_FRACTION.1) * w);
            // Aim at a point of a 3x3 grid over the frame (cycling), jittered.
            let (gx, gy) = ((view % 3) as f64, ((view / 3) % 3) as f64);
            let u = w * (0.3 + 0.2 * gx + rng.range(-0.05, 0.05));
            let v = h * (0.3 + 0.2 * gy + rng.range(-0.05, 0.05));
            let target = Vector3::new(
                (u - camera.cx) / camera.fx * z,
                (v - camera.cy) / camera.fy * z,
                z,
            );
            // Rotate about the board's middle and put that middle at the target.
            let t = target - r * centre;
            let pose = Isometry3::from_parts(Translation3::from(t), r);
            if board_in_view(camera, &pose, board) {
                found = Some(pose);
                break;
            }
        }
        poses.push(found?);
    }
    Some(poses)
}

/// Whether every outer square corner projects inside the picture, in front of the camera.
fn board_in_view(camera: &CameraModel, pose: &Isometry3<f64>, board: &BoardSpec) -> bool {
    let s = board.square_mm;
    let (w, h) = (camera.image_width as f64, camera.image_height as f64);
    // The outer squares' corners and points along the edges (distortion bends edges).
    let (x0, x1) = (-s, board.cols as f64 * s);
    let (y0, y1) = (-s, board.rows as f64 * s);
    (0..=8).all(|i| {
        let t = i as f64 / 8.0;
        [
            (x0 + t * (x1 - x0), y0),
            (x0 + t * (x1 - x0), y1),
            (x0, y0 + t * (y1 - y0)),
            (x1, y0 + t * (y1 - y0)),
        ]
        .iter()
        .all(|&(bx, by)| {
            let p = pose * Point3::new(bx, by, 0.0);
            if p.z <= 1.0 {
                return false;
            }
            let (iu, iv) = (
                camera.fx * p.x / p.z + camera.cx,
                camera.fy * p.y / p.z + camera.cy,
            );
            let (u, v) = camera.distort_pixel(iu, iv);
            (BORDER_PX..w - BORDER_PX).contains(&u) && (BORDER_PX..h - BORDER_PX).contains(&v)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_are_seeded_and_keep_the_board_in_view() {
        let cam = crate::synth::udacity_camera();
        let board = BoardSpec::new(9, 6, 25.0).unwrap();
        let a = chessboard_poses(&cam, &board, 9, 3).unwrap();
        assert_eq!(a, chessboard_poses(&cam, &board, 9, 3).unwrap());
        assert_ne!(a, chessboard_poses(&cam, &board, 9, 4).unwrap());
        for p in &a {
            assert!(board_in_view(&cam, p, &board));
        }
    }
}
