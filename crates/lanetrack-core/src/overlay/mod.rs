//! Everything drawn on [`Yuv420`] frames, in place: translucent boxes
//! (here), polygons (`polygon`), the bird's-eye lane and the debug thumbnails (`lane`), straight
//! lines (`line`), text (`text`) and the on-screen numbers (`hud`). Stages call these; they do
//! not draw for themselves.
//!
//! We draw in YUV rather than converting each frame to RGB and back: the round trip costs more
//! than all of the drawing (one direction alone, even with swscale, costs more than the whole
//! overlay; `docs/benchmarks.md`).

mod hud;
pub mod lane;
mod line;
pub mod polygon;
mod text;
#[cfg(test)]
mod view_tests;

pub use hud::{offset_line, track_lines, Hud, NO_LANE, NO_ROAD};
pub use lane::{draw_debug_pip, draw_lane, draw_measurement, status_rgb, OverlayStyle};
pub use line::{draw_line, draw_line_mapped};
pub use text::TextRenderer;
pub(crate) use text::FONT_BYTES;

use crate::color::Yuv;
use crate::frame::Yuv420;

/// Blend `a` toward `b` by `alpha` in 0..=255.
#[inline]
pub fn blend(a: u8, b: u8, alpha: u8) -> u8 {
    let (a, b, t) = (a as u32, b as u32, alpha as u32);
    ((a * (255 - t) + b * t + 127) / 255) as u8
}

/// Blend the rectangle `[x, x+w) x [y, y+h)` (clipped to the frame) toward `color` by `alpha`.
pub fn fill_rect(frame: &mut Yuv420, x: i64, y: i64, w: i64, h: i64, color: Yuv, alpha: u8) {
    let (fw, fh) = (frame.width as i64, frame.height as i64);
    let (x0, x1) = (x.clamp(0, fw) as usize, (x + w).clamp(0, fw) as usize);
    let (y0, y1) = (y.clamp(0, fh) as usize, (y + h).clamp(0, fh) as usize);
    if x0 >= x1 || y0 >= y1 {
        return;
    }
    for row in frame.y.chunks_exact_mut(frame.width).take(y1).skip(y0) {
        for p in &mut row[x0..x1] {
            *p = blend(*p, color.y, alpha);
        }
    }
    let cw = frame.chroma_width();
    let (cx0, cx1, cy0, cy1) = (x0 / 2, x1.div_ceil(2), y0 / 2, y1.div_ceil(2));
    for plane in [(&mut frame.u, color.u), (&mut frame.v, color.v)] {
        for row in plane.0.chunks_exact_mut(cw).take(cy1).skip(cy0) {
            for p in &mut row[cx0..cx1] {
                *p = blend(*p, plane.1, alpha);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::ColorInfo;

    #[test]
    fn blend_endpoints() {
        assert_eq!(blend(10, 200, 0), 10);
        assert_eq!(blend(10, 200, 255), 200);
        assert_eq!(blend(0, 255, 128), 128);
    }

    #[test]
    fn fill_rect_clips_to_the_frame() {
        let mut f = Yuv420::new(8, 6, ColorInfo::default());
        fill_rect(
            &mut f,
            -4,
            4,
            100,
            100,
            Yuv {
                y: 200,
                u: 50,
                v: 60,
            },
            255,
        );
        assert!(f.y[..8 * 4].iter().all(|&p| p == 16));
        assert!(f.y[8 * 4..].iter().all(|&p| p == 200));
        assert!(f.u[4 * 2..].iter().all(|&p| p == 50));
        assert!(f.u[..4 * 2].iter().all(|&p| p == 128));
    }
}
