//! Planar 8-bit YUV 4:2:0 frames owned by lanetrack, independent of FFmpeg.
//!
//! Every stage after decoding works on [`Yuv420`]: the lane maths, the overlay and the tests build
//! without touching FFmpeg. Planes are tightly packed (stride = plane width) so kernels can walk
//! rows with `chunks_exact`; the decoder copies out of FFmpeg's padded strides once per frame.

use crate::color::ColorInfo;

/// One 8-bit YUV 4:2:0 picture. Chroma planes are `ceil(w/2) x ceil(h/2)`, so odd sizes are exact.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Yuv420 {
    pub width: usize,
    pub height: usize,
    /// Luma, `width * height` bytes, row-major.
    pub y: Vec<u8>,
    /// Cb, `chroma_width() * chroma_height()` bytes.
    pub u: Vec<u8>,
    /// Cr, same size as `u`.
    pub v: Vec<u8>,
    /// How the samples map to RGB (matrix and range), carried so drawing and colour masks agree
    /// with what the encoder is told.
    pub color: ColorInfo,
}

impl Yuv420 {
    /// A black frame (in the frame's own range) of the given size.
    pub fn new(width: usize, height: usize, color: ColorInfo) -> Self {
        let (cw, ch) = chroma_size(width, height);
        let black = if color.full_range { 0 } else { 16 };
        Yuv420 {
            width,
            height,
            y: vec![black; width * height],
            u: vec![128; cw * ch],
            v: vec![128; cw * ch],
            color,
        }
    }

    pub fn chroma_width(&self) -> usize {
        self.width.div_ceil(2)
    }

    pub fn chroma_height(&self) -> usize {
        self.height.div_ceil(2)
    }

    /// Resize the planes for a new geometry, reusing the allocations (contents unspecified).
    pub fn reshape(&mut self, width: usize, height: usize) {
        let (cw, ch) = chroma_size(width, height);
        self.width = width;
        self.height = height;
        self.y.resize(width * height, 0);
        self.u.resize(cw * ch, 128);
        self.v.resize(cw * ch, 128);
    }
}

/// Chroma plane size for a 4:2:0 picture of `width x height`.
pub fn chroma_size(width: usize, height: usize) -> (usize, usize) {
    (width.div_ceil(2), height.div_ceil(2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_sizes_round_chroma_up() {
        let f = Yuv420::new(1279, 719, ColorInfo::default());
        assert_eq!((f.chroma_width(), f.chroma_height()), (640, 360));
        assert_eq!(f.u.len(), 640 * 360);
        assert_eq!(f.y.len(), 1279 * 719);
    }

    #[test]
    fn reshape_keeps_plane_sizes_consistent() {
        let mut f = Yuv420::new(4, 4, ColorInfo::default());
        f.reshape(7, 3);
        assert_eq!(f.y.len(), 21);
        assert_eq!(f.u.len(), 4 * 2);
        assert_eq!(f.v.len(), 4 * 2);
    }
}
