//! Colour matrices and ranges, and exact-enough conversions between RGB and YUV.
//!
//! The decoder tells us the stream's matrix (BT.601 when untagged, as FFmpeg assumes) and range
//! (`yuvj*` formats are full range). Drawing colours and colour masks are converted with the same
//! matrix the encoder is tagged with, so a green lane stays the same green after the round trip.

use serde::{Deserialize, Serialize};

/// YCbCr matrix coefficients.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Matrix {
    /// ITU-R BT.601 (SD, and FFmpeg's fallback for untagged streams).
    #[default]
    Bt601,
    /// ITU-R BT.709 (HD).
    Bt709,
    /// ITU-R BT.2020 non-constant luminance.
    Bt2020,
}

impl Matrix {
    /// Luma weights (Kr, Kb).
    pub fn kr_kb(self) -> (f32, f32) {
        match self {
            Matrix::Bt601 => (0.299, 0.114),
            Matrix::Bt709 => (0.2126, 0.0722),
            Matrix::Bt2020 => (0.2627, 0.0593),
        }
    }
}

/// How a frame's samples map to RGB.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ColorInfo {
    pub matrix: Matrix,
    /// Full (JPEG, 0..=255) range instead of limited (MPEG, 16..=235 luma, 16..=240 chroma).
    pub full_range: bool,
}

/// An 8-bit RGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// A colour in a frame's YUV space.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Yuv {
    pub y: u8,
    pub u: u8,
    pub v: u8,
}

fn clamp_u8(x: f32) -> u8 {
    x.round().clamp(0.0, 255.0) as u8
}

impl ColorInfo {
    /// (luma offset, luma scale, chroma scale) for mapping normalised values to code values.
    fn scales(self) -> (f32, f32, f32) {
        if self.full_range {
            (0.0, 255.0, 255.0)
        } else {
            (16.0, 219.0, 224.0)
        }
    }

    /// Convert an RGB colour into this colour space.
    pub fn yuv_from_rgb(self, c: Rgb) -> Yuv {
        let (kr, kb) = self.matrix.kr_kb();
        let kg = 1.0 - kr - kb;
        let (r, g, b) = (c.0 as f32 / 255.0, c.1 as f32 / 255.0, c.2 as f32 / 255.0);
        let y = kr * r + kg * g + kb * b;
        let pb = (b - y) / (2.0 * (1.0 - kb));
        let pr = (r - y) / (2.0 * (1.0 - kr));
        let (off, ys, cs) = self.scales();
        Yuv {
            y: clamp_u8(off + ys * y),
            u: clamp_u8(128.0 + cs * pb),
            v: clamp_u8(128.0 + cs * pr),
        }
    }

    /// Convert a YUV sample of this colour space to RGB.
    pub fn rgb_from_yuv(self, c: Yuv) -> Rgb {
        let (kr, kb) = self.matrix.kr_kb();
        let kg = 1.0 - kr - kb;
        let (off, ys, cs) = self.scales();
        let y = (c.y as f32 - off) / ys;
        let pb = (c.u as f32 - 128.0) / cs;
        let pr = (c.v as f32 - 128.0) / cs;
        let r = y + 2.0 * (1.0 - kr) * pr;
        let b = y + 2.0 * (1.0 - kb) * pb;
        let g = (y - kr * r - kb * b) / kg;
        Rgb(
            clamp_u8(r * 255.0),
            clamp_u8(g * 255.0),
            clamp_u8(b * 255.0),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn limited_range_black_and_white() {
        let c = ColorInfo {
            matrix: Matrix::Bt709,
            full_range: false,
        };
        assert_eq!(
            c.yuv_from_rgb(Rgb(0, 0, 0)),
            Yuv {
                y: 16,
                u: 128,
                v: 128
            }
        );
        assert_eq!(
            c.yuv_from_rgb(Rgb(255, 255, 255)),
            Yuv {
                y: 235,
                u: 128,
                v: 128
            }
        );
    }

    proptest! {
        #[test]
        fn rgb_round_trip_within_two_codes(r in 0u8.., g in 0u8.., b in 0u8.., full in any::<bool>(), m in 0usize..3) {
            let matrix = [Matrix::Bt601, Matrix::Bt709, Matrix::Bt2020][m];
            let c = ColorInfo { matrix, full_range: full };
            let back = c.rgb_from_yuv(c.yuv_from_rgb(Rgb(r, g, b)));
            // Limited range quantises to 219/224 levels, so a couple of codes of error is expected.
            prop_assert!((back.0 as i32 - r as i32).abs() <= 2);
            prop_assert!((back.1 as i32 - g as i32).abs() <= 2);
            prop_assert!((back.2 as i32 - b as i32).abs() <= 2);
        }
    }
}
