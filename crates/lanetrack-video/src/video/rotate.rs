//! Turning decoded pictures to their display orientation.
//!
//! Phones and upside-down dashcam mounts record the sensor's picture as it is and put the turn
//! needed to show it in the stream's display matrix. Players apply it; a decoder does not. Lane
//! finding needs the road the right way up (the sky at the top), so frames are turned before
//! anything looks at them, and the output is written upright with no display matrix.

/// A turn by a multiple of 90°, clockwise, as displaying the stream needs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Rotation {
    None,
    Clockwise90,
    Half,
    Clockwise270,
}

impl Rotation {
    /// The turn a display matrix asks for (FFmpeg's layout: nine 32-bit values, the first four
    /// of the 2x2 part 16.16 fixed point). `None` for no turn, and for what is not a multiple of
    /// 90° or has a mirror in it (left as it is; the caller may warn).
    pub(super) fn from_display_matrix(m: &[i32; 9]) -> Option<Rotation> {
        let (a, b, c, d) = (
            f64::from(m[0]),
            f64::from(m[1]),
            f64::from(m[3]),
            f64::from(m[4]),
        );
        let (sx, sy) = (a.hypot(c), b.hypot(d));
        // A mirrored matrix (negative determinant) is not a plain turn.
        if sx == 0.0 || sy == 0.0 || a * d - b * c <= 0.0 {
            return None;
        }
        // The same angle FFmpeg's command line turns by (its autorotate): the matrix maps
        // the stored picture onto the displayed one.
        let deg = (b / sy).atan2(a / sx).to_degrees().rem_euclid(360.0);
        let nearest = (deg / 90.0).round() * 90.0;
        if (deg - nearest).abs() > 1.0 {
            return None;
        }
        match nearest as i32 % 360 {
            90 => Some(Rotation::Clockwise90),
            180 => Some(Rotation::Half),
            270 => Some(Rotation::Clockwise270),
            _ => Some(Rotation::None),
        }
    }

    /// The size of a `w x h` picture after the turn.
    pub(super) fn size(self, w: usize, h: usize) -> (usize, usize) {
        match self {
            Rotation::None | Rotation::Half => (w, h),
            Rotation::Clockwise90 | Rotation::Clockwise270 => (h, w),
        }
    }

    /// Degrees clockwise, for messages.
    pub(super) fn degrees(self) -> u32 {
        match self {
            Rotation::None => 0,
            Rotation::Clockwise90 => 90,
            Rotation::Half => 180,
            Rotation::Clockwise270 => 270,
        }
    }
}

/// Turn one `w x h` plane (rows `src_stride` bytes apart) into `dst` (rows `dst_stride` apart,
/// sized by [`Rotation::size`]).
///
/// # Panics
/// If a buffer is too small for its plane (a caller bug: both come from FFmpeg's frames).
pub(super) fn rotate_plane(
    src: &[u8],
    src_stride: usize,
    w: usize,
    h: usize,
    dst: &mut [u8],
    dst_stride: usize,
    rotation: Rotation,
) {
    let (dw, dh) = rotation.size(w, h);
    for y in 0..dh {
        let row = &mut dst[y * dst_stride..y * dst_stride + dw];
        match rotation {
            Rotation::None => row.copy_from_slice(&src[y * src_stride..y * src_stride + w]),
            Rotation::Half => {
                let s = &src[(h - 1 - y) * src_stride..(h - 1 - y) * src_stride + w];
                for (d, v) in row.iter_mut().zip(s.iter().rev()) {
                    *d = *v;
                }
            }
            // Output row y is input column y, read bottom to top.
            Rotation::Clockwise90 => {
                for (x, d) in row.iter_mut().enumerate() {
                    *d = src[(h - 1 - x) * src_stride + y];
                }
            }
            // Output row y is input column w-1-y, read top to bottom.
            Rotation::Clockwise270 => {
                for (x, d) in row.iter_mut().enumerate() {
                    *d = src[x * src_stride + (w - 1 - y)];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// FFmpeg's av_display_rotation_set for a counter-clockwise angle, in 16.16.
    fn matrix(ccw_deg: f64) -> [i32; 9] {
        let r = ccw_deg.to_radians();
        let (c, s) = (r.cos(), r.sin());
        let f = |v: f64| (v * 65536.0).round() as i32;
        [f(c), f(-s), 0, f(s), f(c), 0, 0, 0, 1 << 30]
    }

    #[test]
    fn display_matrices_give_the_turn_ffmpeg_applies() {
        // `ffmpeg -display_rotation 90` (counter-clockwise) is shown turned clockwise by 270.
        assert_eq!(
            Rotation::from_display_matrix(&matrix(0.0)),
            Some(Rotation::None)
        );
        assert_eq!(
            Rotation::from_display_matrix(&matrix(180.0)),
            Some(Rotation::Half)
        );
        assert_eq!(
            Rotation::from_display_matrix(&matrix(90.0)),
            Some(Rotation::Clockwise270)
        );
        assert_eq!(
            Rotation::from_display_matrix(&matrix(-90.0)),
            Some(Rotation::Clockwise90)
        );
        assert_eq!(Rotation::from_display_matrix(&matrix(30.0)), None);
        let mut mirrored = matrix(0.0);
        mirrored[0] = -mirrored[0];
        assert_eq!(Rotation::from_display_matrix(&mirrored), None);
    }

    #[test]
    fn planes_turn_as_pictures_do() {
        // 3x2, rows "abc" / "def", with a padded stride of 4.
        let src = *b"abc.def.";
        let turn = |r: Rotation| {
            let (w, h) = r.size(3, 2);
            let mut dst = vec![b'?'; w * h];
            rotate_plane(&src, 4, 3, 2, &mut dst, w, r);
            String::from_utf8(dst).unwrap()
        };
        assert_eq!(turn(Rotation::None), "abcdef");
        assert_eq!(turn(Rotation::Half), "fedcba");
        // Clockwise: the left column, read upwards, becomes the top row.
        assert_eq!(turn(Rotation::Clockwise90), "daebfc");
        assert_eq!(turn(Rotation::Clockwise270), "cfbead");
    }
}
