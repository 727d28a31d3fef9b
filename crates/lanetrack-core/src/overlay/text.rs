//! Text with a real font (DejaVu Sans Bold, bundled in `assets/` with its licence) via `ab_glyph`.
//!
//! Glyphs are rasterised once, when the renderer is built, into coverage bitmaps; drawing a string
//! is then a blit per glyph. The renderer is immutable after construction, so one instance can be
//! shared by every thread that draws.

use std::collections::HashMap;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};

use super::blend;
use crate::color::Yuv;
use crate::frame::Yuv420;

pub(crate) static FONT_BYTES: &[u8] = include_bytes!("../../../../assets/DejaVuSans-Bold.ttf");

/// Characters rasterised up front: printable ASCII plus the few symbols the overlay uses.
const EXTRA_CHARS: &str = "°±·–—";

#[derive(Debug)]
struct Glyph {
    /// Offset of the bitmap's top-left from the pen position on the baseline.
    left: i32,
    top: i32,
    w: usize,
    h: usize,
    coverage: Vec<u8>,
    advance: f32,
}

/// Rasterised glyphs of one font at one pixel size.
#[derive(Debug)]
pub struct TextRenderer {
    glyphs: HashMap<char, Glyph>,
    ascent: f32,
    line_height: f32,
}

impl TextRenderer {
    /// Rasterise the bundled font at `px` pixels (em height).
    pub fn new(px: f32) -> Self {
        // The bundled font is a fixed, known-good file: failing to parse it is a build defect.
        let font = FontRef::try_from_slice(FONT_BYTES).expect("bundled font parses");
        let scale = PxScale::from(px);
        let scaled = font.as_scaled(scale);
        let mut glyphs = HashMap::new();
        for c in (' '..='~').chain(EXTRA_CHARS.chars()) {
            let id = font.glyph_id(c);
            let advance = scaled.h_advance(id);
            let glyph = id.with_scale_and_position(scale, ab_glyph::point(0.0, 0.0));
            let g = match font.outline_glyph(glyph) {
                Some(outlined) => {
                    let b = outlined.px_bounds();
                    let (w, h) = (b.width() as usize, b.height() as usize);
                    let mut coverage = vec![0u8; w * h];
                    outlined.draw(|x, y, c| {
                        if let Some(p) = coverage.get_mut(y as usize * w + x as usize) {
                            *p = (c.clamp(0.0, 1.0) * 255.0).round() as u8;
                        }
                    });
                    Glyph {
                        left: b.min.x as i32,
                        top: b.min.y as i32,
                        w,
                        h,
                        coverage,
                        advance,
                    }
                }
                None => Glyph {
                    left: 0,
                    top: 0,
                    w: 0,
                    h: 0,
                    coverage: Vec::new(),
                    advance,
                },
            };
            glyphs.insert(c, g);
        }
        TextRenderer {
            glyphs,
            ascent: scaled.ascent(),
            line_height: scaled.height(),
        }
    }

    /// Height of a line of text in pixels.
    pub fn line_height(&self) -> f32 {
        self.line_height
    }

    /// Width of `text` in pixels.
    pub fn width(&self, text: &str) -> f32 {
        text.chars().map(|c| self.glyph(c).advance).sum()
    }

    fn glyph(&self, c: char) -> &Glyph {
        // Unknown characters draw as '?', so the layout stays right.
        self.glyphs
            .get(&c)
            .or_else(|| self.glyphs.get(&'?'))
            .expect("'?' is rasterised")
    }

    /// Draw `text` with its top-left at `(x, y)`, blending luma and chroma toward `color`.
    pub fn draw(&self, frame: &mut Yuv420, x: i64, y: i64, text: &str, color: Yuv) {
        let baseline = y as f32 + self.ascent;
        let mut pen = x as f32;
        for c in text.chars() {
            let g = self.glyph(c);
            let gx = pen.round() as i64 + g.left as i64;
            let gy = baseline.round() as i64 + g.top as i64;
            blit(frame, g, gx, gy, color);
            pen += g.advance;
        }
    }
}

fn blit(frame: &mut Yuv420, g: &Glyph, gx: i64, gy: i64, color: Yuv) {
    let (fw, fh) = (frame.width as i64, frame.height as i64);
    let cw = frame.chroma_width();
    for row in 0..g.h {
        let py = gy + row as i64;
        if py < 0 || py >= fh {
            continue;
        }
        for col in 0..g.w {
            let px = gx + col as i64;
            if px < 0 || px >= fw {
                continue;
            }
            let a = g.coverage[row * g.w + col];
            if a == 0 {
                continue;
            }
            let i = py as usize * frame.width + px as usize;
            frame.y[i] = blend(frame.y[i], color.y, a);
            // Chroma is shared by a 2x2 block: blend it once, from the block's top-left pixel,
            // at half strength per contributing pixel so thin strokes do not over-saturate.
            if px % 2 == 0 && py % 2 == 0 {
                let ci = (py as usize / 2) * cw + px as usize / 2;
                frame.u[ci] = blend(frame.u[ci], color.u, a);
                frame.v[ci] = blend(frame.v[ci], color.v, a);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::ColorInfo;

    #[test]
    fn text_marks_pixels_inside_its_box_only() {
        let r = TextRenderer::new(24.0);
        let mut f = Yuv420::new(200, 60, ColorInfo::default());
        let white = Yuv {
            y: 235,
            u: 128,
            v: 128,
        };
        r.draw(&mut f, 10, 10, "Frame 42", white);
        let w = r.width("Frame 42") as usize;
        assert!(w > 60 && w < 150, "width {w}");
        let lit: Vec<(usize, usize)> = (0..60)
            .flat_map(|y| (0..200).map(move |x| (x, y)))
            .filter(|&(x, y)| f.y[y * 200 + x] > 100)
            .collect();
        assert!(lit.len() > 100, "only {} pixels lit", lit.len());
        assert!(lit
            .iter()
            .all(|&(x, y)| (8..12 + w).contains(&x) && (8..10 + 30).contains(&y)));
    }

    #[test]
    fn text_off_frame_does_not_panic() {
        let r = TextRenderer::new(30.0);
        let mut f = Yuv420::new(16, 16, ColorInfo::default());
        r.draw(
            &mut f,
            -50,
            -20,
            "clipped ü",
            Yuv {
                y: 200,
                u: 90,
                v: 90,
            },
        );
        r.draw(
            &mut f,
            10,
            10,
            "clipped",
            Yuv {
                y: 200,
                u: 90,
                v: 90,
            },
        );
    }
}
