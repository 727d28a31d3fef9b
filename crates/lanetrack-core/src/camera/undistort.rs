//! Full-frame lens undistortion as a precomputed remap.
//!
//! The table maps each pixel of the ideal (undistorted) output image to where the lens put it
//! in the decoded frame, via [`CameraModel::distort_pixel`]. A later bird's-eye warp composes
//! the same way without a second resampling pass: build the table from
//! `|x, y| { let (u, v) = homography(x, y); camera.distort_pixel(u, v) }`.

use crate::remap::Yuv420Remap;

use super::model::CameraModel;

/// The remap that undistorts a full `image_width x image_height` frame into an image of the
/// same size and the same intrinsics (fx, fy, cx, cy), with the distortion removed. Pixels that
/// fall outside the source (the corners of a barrel lens) become black.
pub fn undistort_remap(camera: &CameraModel) -> Yuv420Remap {
    let (w, h) = (camera.image_width as usize, camera.image_height as usize);
    Yuv420Remap::from_fn(w, h, w, h, |x, y| camera.distort_pixel(x, y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::ColorInfo;
    use crate::frame::Yuv420;

    #[test]
    fn zero_distortion_is_the_identity() {
        let cam = CameraModel::pinhole(50.0, 50.0, 7.5, 5.5, 16, 12);
        let mut src = Yuv420::new(16, 12, ColorInfo::default());
        for (i, p) in src.y.iter_mut().enumerate() {
            *p = (i * 13 % 251) as u8;
        }
        let mut dst = Yuv420::new(1, 1, ColorInfo::default());
        undistort_remap(&cam).apply(&src, &mut dst);
        assert_eq!(dst.y, src.y);
        assert_eq!(dst.u, src.u);
    }
}
