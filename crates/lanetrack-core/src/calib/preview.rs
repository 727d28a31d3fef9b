//! Preview images for `lanetrack calibrate --preview`: detected corners drawn on the photo,
//! and the photo undistorted with the fitted camera.

use image::{Rgb, RgbImage};

use super::detect::BoardDetection;
use crate::camera::CameraModel;
use crate::remap::RemapTable;

/// Row colours, cycling; consecutive rows differ so a mislabelled row stands out.
const ROW_COLOURS: [[u8; 3]; 6] = [
    [255, 40, 40],
    [255, 160, 0],
    [230, 230, 0],
    [40, 220, 40],
    [40, 160, 255],
    [200, 60, 255],
];
/// Half-size of the cross marking a corner, pixels.
const MARK: i64 = 6;

/// A copy of `img` with each row of corners joined by a line and each corner marked.
pub fn draw_corners(img: &RgbImage, det: &BoardDetection) -> RgbImage {
    let mut out = img.clone();
    for w in det.corners.windows(2) {
        if w[0].j == w[1].j {
            let c = ROW_COLOURS[w[0].j as usize % ROW_COLOURS.len()];
            line(&mut out, (w[0].x, w[0].y), (w[1].x, w[1].y), Rgb(c));
        }
    }
    for c in &det.corners {
        let col = Rgb(ROW_COLOURS[c.j as usize % ROW_COLOURS.len()]);
        let (x, y) = (c.x.round() as i64, c.y.round() as i64);
        for d in -MARK..=MARK {
            put(&mut out, x + d, y + d, col);
            put(&mut out, x + d, y - d, col);
        }
    }
    out
}

/// `img` with the lens distortion of `camera` removed (same size, same intrinsics).
pub fn undistort_rgb(camera: &CameraModel, img: &RgbImage) -> RgbImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let table = RemapTable::from_fn(w, h, w, h, |x, y| camera.distort_pixel(x, y));
    let mut planes = [vec![0u8; w * h], vec![0u8; w * h], vec![0u8; w * h]];
    for (i, p) in img.pixels().enumerate() {
        for (plane, &v) in planes.iter_mut().zip(&p.0) {
            plane[i] = v;
        }
    }
    let mut out = RgbImage::new(img.width(), img.height());
    let mut dst = vec![0u8; w * h];
    for (c, plane) in planes.iter().enumerate() {
        table.apply(plane, &mut dst, 0);
        for (i, p) in out.pixels_mut().enumerate() {
            p.0[c] = dst[i];
        }
    }
    out
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: Rgb<u8>) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as i64).max(1);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        put(img, x.round() as i64, y.round() as i64, c);
    }
}
