//! The two output views (`--view original|undistorted`) put the lane in the same place once the
//! lens is accounted for: the lane drawn onto the decoded picture (through the lens model) and
//! the lane drawn onto the undistorted picture cover the same road, pixel for pixel within the
//! polygons' chord error, when one is carried into the other's picture by the lens model.

use super::lane::{draw_lane, OverlayStyle};
use crate::camera::{udacity_reference, CameraModel};
use crate::color::{ColorInfo, Yuv};
use crate::frame::Yuv420;
use crate::lane::config::{DrawConfig, WarpConfig};
use crate::lane::{BirdsEyeWarp, Target};

const W: usize = 1280;
const H: usize = 720;
const GRAY: u8 = 100;

/// Which pixels the lane's two lines cover in the picture `onto` names.
fn lane_mask(warp: &BirdsEyeWarp, onto: Target, left: &[f64; 3], right: &[f64; 3]) -> Vec<bool> {
    let color = ColorInfo::default();
    let mut frame = Yuv420::new(W, H, color);
    frame.y.fill(GRAY);
    let mut style = OverlayStyle::new(&DrawConfig::default(), color, 0.01);
    let c = Yuv {
        y: 200,
        u: 60,
        v: 60,
    };
    (style.lane, style.left, style.right) = (c, c, c);
    // The lines only (the area between them would hide a shift inside itself), opaque.
    (style.lane_alpha, style.line_alpha) = (0, 256);
    // Thin lines (4 bird's-eye pixels, a few frame pixels), so that a shift by the lens's few
    // pixels near the picture's middle moves them off themselves.
    style.line_half_width = 2.0;
    draw_lane(&mut frame, warp, onto, left, right, &style);
    frame.y.iter().map(|&v| v != GRAY).collect()
}

/// Pixels of `from` whose centre, carried into the other picture by `map`, lands more than one
/// pixel away from every pixel of `into` (and inside that picture), and how many were checked.
///
/// The band's top and bottom edges are single chords in either picture, and the lens bends a
/// chord across the lane by a few pixels, so rows within `END_ROWS` of the band's ends are left
/// out: the claim is about where the lane and its lines run, row by row.
fn misplaced(from: &[bool], into: &[bool], map: impl Fn(f64, f64) -> (f64, f64)) -> (usize, usize) {
    const END_ROWS: usize = 12;
    let rows: Vec<usize> = (0..H)
        .filter(|r| from[r * W..][..W].contains(&true))
        .collect();
    let (top, bottom) = (rows[0] + END_ROWS, rows[rows.len() - 1] - END_ROWS);
    let (mut bad, mut checked) = (0, 0);
    let on = |i: usize| from[i] && (top..=bottom).contains(&(i / W));
    for i in (0..from.len()).filter(|&i| on(i)) {
        let (u, v) = map((i % W) as f64, (i / W) as f64);
        let (c, r) = (u.round() as i64, v.round() as i64);
        if !(1..W as i64 - 1).contains(&c) || !(1..H as i64 - 1).contains(&r) {
            continue;
        }
        checked += 1;
        let near =
            (-1..=1).any(|dr| (-1..=1).any(|dc| into[((r + dr) as usize) * W + (c + dc) as usize]));
        bad += usize::from(!near);
    }
    (bad, checked)
}

fn warp(cam: &CameraModel) -> BirdsEyeWarp {
    BirdsEyeWarp::new(&WarpConfig::default(), W, H, Some(cam)).unwrap()
}

#[test]
fn both_views_put_the_lane_in_the_same_place_through_the_lens() {
    // The Udacity lens with twice its barrel distortion, a wide dashcam's: the bundled one moves
    // the lane's pixels by about a pixel only, too little to tell a lens-aware drawing from one
    // that ignores the lens.
    let mut cam = udacity_reference();
    cam.k1 *= 2.0;
    let warp = warp(&cam);
    // A curving lane, 200 bird's-eye pixels wide (the default view's lane), drifting right.
    for (a, b) in [(0.0, 0.0), (3e-4, -0.2), (-3e-4, 0.1)] {
        let (left, right) = ([a, b, 100.0], [a, b, 300.0]);
        let original = lane_mask(&warp, Target::Decoded, &left, &right);
        let undistorted = lane_mask(&warp, Target::Undistorted, &left, &right);
        let area = original.iter().filter(|&&on| on).count();
        assert!(area > 1_000, "lines of {area} pixels");

        // Decoded pixel → undistorted picture, and back.
        let (bad_o, n_o) = misplaced(&original, &undistorted, |x, y| cam.undistort_point(x, y));
        let (bad_u, n_u) = misplaced(&undistorted, &original, |x, y| cam.distort_pixel(x, y));
        assert!(n_o > area / 2 && n_u > area / 2, "too few pixels compared");
        // Polygon edges are chords between 24 samples a side; a pixel or so of them may fall
        // outside the other picture's band.
        let limit = |n: usize| n / 100;
        assert!(
            bad_o <= limit(n_o),
            "original → undistorted: {bad_o} of {n_o} misplaced"
        );
        assert!(
            bad_u <= limit(n_u),
            "undistorted → original: {bad_u} of {n_u} misplaced"
        );

        // And the comparison can fail: ignoring the lens (the same pixel in both pictures)
        // misses the same limit twice over and more (the true map misplaces none).
        let (bad_id, n_id) = misplaced(&original, &undistorted, |x, y| (x, y));
        assert!(
            bad_id > 2 * limit(n_id),
            "identity: only {bad_id} of {n_id} misplaced"
        );
    }
}

#[test]
fn without_a_lens_model_both_views_are_the_same_picture() {
    let warp = BirdsEyeWarp::new(&WarpConfig::default(), W, H, None).unwrap();
    let (left, right) = ([2e-4, -0.1, 100.0], [2e-4, -0.1, 300.0]);
    assert_eq!(
        lane_mask(&warp, Target::Decoded, &left, &right),
        lane_mask(&warp, Target::Undistorted, &left, &right)
    );
}
