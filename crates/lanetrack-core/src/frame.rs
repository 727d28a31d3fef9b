//! Planar 8-bit YUV 4:2:0 frames owned by lanetrack, independent of FFmpeg.
//!
//! Every stage after decoding works on [`Yuv420`]: the lane maths, the overlay and the tests build
//! without touching FFmpeg. Planes are tightly packed (stride = plane width) so kernels can walk
//! rows with `chunks_exact`.
//!
//! The stateless stages that only read a decoded picture (the bird's-eye warp, the lens
//! correction) read it in place through [`Planes`], a borrowed view whose rows may be padded, as
//! FFmpeg's are; the only copy into a [`Yuv420`] is the picture that is drawn on and encoded,
//! made only when a video is written: the lens correction's output (`--view undistorted`, by a
//! worker) or a plain copy (the original view, by the renderer).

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

    /// The frame as a borrowed [`Planes`] view (strides equal to the plane widths).
    pub fn planes(&self) -> Planes<'_> {
        let (cw, _) = chroma_size(self.width, self.height);
        Planes::new(
            self.width,
            self.height,
            self.color,
            (&self.y, self.width),
            (&self.u, cw),
            (&self.v, cw),
        )
    }

    /// Copy `src` into this frame, reshaped to its size, packing its rows.
    pub fn copy_from(&mut self, src: &Planes<'_>) {
        self.reshape(src.width, src.height);
        self.color = src.color;
        let (cw, ch) = chroma_size(src.width, src.height);
        copy_rows(src.y, src.y_stride, src.width, src.height, &mut self.y);
        copy_rows(src.u, src.u_stride, cw, ch, &mut self.u);
        copy_rows(src.v, src.v_stride, cw, ch, &mut self.v);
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

impl<'a> From<&'a Yuv420> for Planes<'a> {
    fn from(f: &'a Yuv420) -> Self {
        f.planes()
    }
}

/// A borrowed 8-bit YUV 4:2:0 picture whose rows may be padded: luma row `r` is
/// `y[r * y_stride..][..width]`, and likewise for the chroma planes with their own strides. It
/// lets a kernel read FFmpeg's decoded frame where it lies instead of a packed copy of it.
///
/// The constructor checks the sizes, so a kernel may rely on them: every stride is at least its
/// plane's width and every plane slice holds its last row.
#[derive(Clone, Copy, Debug)]
pub struct Planes<'a> {
    width: usize,
    height: usize,
    color: ColorInfo,
    y: &'a [u8],
    y_stride: usize,
    u: &'a [u8],
    u_stride: usize,
    v: &'a [u8],
    v_stride: usize,
}

impl<'a> Planes<'a> {
    /// View `width x height` luma and `ceil(w/2) x ceil(h/2)` chroma planes, each given as
    /// `(samples, stride)`.
    ///
    /// # Panics
    /// If a stride is smaller than its plane's width or a slice is too short for its rows (a
    /// programming error, not input).
    pub fn new(
        width: usize,
        height: usize,
        color: ColorInfo,
        (y, y_stride): (&'a [u8], usize),
        (u, u_stride): (&'a [u8], usize),
        (v, v_stride): (&'a [u8], usize),
    ) -> Self {
        let (cw, ch) = chroma_size(width, height);
        assert!(y_stride >= width, "luma stride {y_stride} < width {width}");
        assert!(
            y.len() >= plane_len(y_stride, width, height),
            "luma plane too short"
        );
        for (p, stride) in [(u, u_stride), (v, v_stride)] {
            assert!(stride >= cw, "chroma stride {stride} < width {cw}");
            assert!(
                p.len() >= plane_len(stride, cw, ch),
                "chroma plane too short"
            );
        }
        Planes {
            width,
            height,
            color,
            y,
            y_stride,
            u,
            u_stride,
            v,
            v_stride,
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn color(&self) -> ColorInfo {
        self.color
    }

    /// Luma and its stride.
    pub fn y(&self) -> (&'a [u8], usize) {
        (self.y, self.y_stride)
    }

    /// Cb and its stride.
    pub fn u(&self) -> (&'a [u8], usize) {
        (self.u, self.u_stride)
    }

    /// Cr and its stride.
    pub fn v(&self) -> (&'a [u8], usize) {
        (self.v, self.v_stride)
    }
}

/// Bytes a plane of `rows` rows of `width` needs at `stride`: the last row need not be padded.
pub fn plane_len(stride: usize, width: usize, rows: usize) -> usize {
    match rows {
        0 => 0,
        _ => stride * (rows - 1) + width,
    }
}

/// Copy `rows` rows of `width` bytes out of a plane with padded `stride` into packed `dst`.
fn copy_rows(src: &[u8], stride: usize, width: usize, rows: usize, dst: &mut [u8]) {
    if width == 0 {
        return;
    }
    for (row, d) in dst.chunks_exact_mut(width).take(rows).enumerate() {
        d.copy_from_slice(&src[row * stride..row * stride + width]);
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
    fn copy_from_packs_padded_rows() {
        // 3x3 luma at stride 5, 2x2 chroma at strides 4 and 3; padding bytes are 99 and must
        // not leak.
        let y = [1, 2, 3, 99, 99, 4, 5, 6, 99, 99, 7, 8, 9];
        let u = [10, 11, 99, 99, 12, 13];
        let v = [20, 21, 99, 22, 23, 99, 99];
        let color = ColorInfo::default();
        let p = Planes::new(3, 3, color, (&y, 5), (&u, 4), (&v, 3));
        let mut f = Yuv420::new(0, 0, color);
        f.copy_from(&p);
        assert_eq!(f.y, [1, 2, 3, 4, 5, 6, 7, 8, 9]);
        assert_eq!(f.u, [10, 11, 12, 13]);
        assert_eq!(f.v, [20, 21, 22, 23]);
        // And back: a packed frame's own view copies to itself.
        let mut g = Yuv420::new(1, 1, color);
        g.copy_from(&f.planes());
        assert_eq!(g, f);
    }

    #[test]
    #[should_panic(expected = "luma plane too short")]
    fn planes_check_the_slice_lengths() {
        let y = [0u8; 13];
        let c = [0u8; 6];
        Planes::new(4, 3, ColorInfo::default(), (&y, 5), (&c, 4), (&c, 4));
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
