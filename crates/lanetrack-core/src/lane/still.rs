//! Still pictures ↔ [`Yuv420`], for `lanetrack frame`, tests and benches.
//!
//! Video never goes through here (the decoder hands over YUV); this is only for the `image`
//! crate's packed RGB. Chroma is the mean of each 2x2 block, the usual 4:2:0 downsampling.

use image::RgbImage;

use crate::color::{ColorInfo, Rgb, Yuv};
use crate::frame::Yuv420;

/// The colour space stills are carried in: decoded to RGB, BT.601 full range makes the
/// RGB → YUV → RGB trip near-lossless.
pub const STILL_COLOR: ColorInfo = ColorInfo {
    matrix: crate::color::Matrix::Bt601,
    full_range: true,
};

/// Convert a packed RGB picture into a 4:2:0 frame in colour space `color`.
pub fn yuv420_from_rgb(img: &RgbImage, color: ColorInfo) -> Yuv420 {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let mut f = Yuv420::new(w, h, color);
    let cw = f.chroma_width();
    let mut su = vec![0u32; f.u.len()];
    let mut sv = vec![0u32; f.v.len()];
    let mut n = vec![0u32; f.u.len()];
    for (x, y, p) in img.enumerate_pixels() {
        let (x, y) = (x as usize, y as usize);
        let c = color.yuv_from_rgb(Rgb(p[0], p[1], p[2]));
        f.y[y * w + x] = c.y;
        let i = (y / 2) * cw + x / 2;
        su[i] += c.u as u32;
        sv[i] += c.v as u32;
        n[i] += 1;
    }
    for i in 0..f.u.len() {
        f.u[i] = ((su[i] + n[i] / 2) / n[i].max(1)) as u8;
        f.v[i] = ((sv[i] + n[i] / 2) / n[i].max(1)) as u8;
    }
    f
}

/// Convert a 4:2:0 frame to packed RGB (nearest chroma sample).
pub fn rgb_from_yuv420(f: &Yuv420) -> RgbImage {
    let cw = f.chroma_width();
    RgbImage::from_fn(f.width as u32, f.height as u32, |x, y| {
        let (x, y) = (x as usize, y as usize);
        let i = (y / 2) * cw + x / 2;
        let c = f.color.rgb_from_yuv(Yuv {
            y: f.y[y * f.width + x],
            u: f.u[i],
            v: f.v[i],
        });
        image::Rgb([c.0, c.1, c.2])
    })
}

/// A grey picture of a one-byte-per-pixel plane (masks are 0/255 already).
pub fn gray_image(plane: &[u8], w: usize, h: usize) -> image::GrayImage {
    image::GrayImage::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([plane[y as usize * w + x as usize]])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::Matrix;

    #[test]
    fn round_trip_of_a_flat_colour() {
        let c = ColorInfo {
            matrix: Matrix::Bt601,
            full_range: true,
        };
        let img = RgbImage::from_pixel(5, 3, image::Rgb([200, 150, 40]));
        let back = rgb_from_yuv420(&yuv420_from_rgb(&img, c));
        for p in back.pixels() {
            for k in 0..3 {
                assert!((p[k] as i32 - img.get_pixel(0, 0)[k] as i32).abs() <= 2);
            }
        }
    }
}
