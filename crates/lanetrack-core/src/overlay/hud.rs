//! The on-screen text: the lane's numbers (or "No lane found"), the departure banner and the
//! frame/throughput box, the same for every detector.

use super::{fill_rect, TextRenderer};
use crate::color::{Rgb, Yuv};
use crate::frame::Yuv420;
use crate::track::Side;
use crate::track::TrackOutput;

/// Radii beyond this are shown as "straight": at highway scale the difference between 3 km and
/// 30 km is noise in the fit, not information.
const STRAIGHT_RADIUS_M: f64 = 3000.0;

/// What is shown while no lane is shown: before the first lane is confirmed, and after a track
/// was given up. Never a number or a "tracking" that nothing measured.
pub const NO_LANE: &str = "No lane found";

/// What is shown on every frame of a run whose view found no road to measure in: no lane is
/// looked for in a view made for another camera (its lane would be drawn in the wrong place,
/// with wrong metres).
pub const NO_ROAD: &str = "No road found to set the view: no lane measured";

/// Text renderers sized for one video's frames.
pub struct Hud {
    text: TextRenderer,
    small_text: TextRenderer,
}

impl Hud {
    /// Text about 1/24 of the frame height: readable at 480p, not huge at 1080p.
    pub fn for_frame_height(height: usize) -> Self {
        let px = (height as f32 / 24.0).clamp(12.0, 64.0);
        Hud {
            text: TextRenderer::new(px),
            small_text: TextRenderer::new((px * 0.7).max(10.0)),
        }
    }

    /// Lines of white text on a translucent box in the top-left corner.
    pub fn draw_text_lines(&self, frame: &mut Yuv420, lines: &[String]) {
        let line = self.text.line_height().ceil() as i64;
        let w = lines
            .iter()
            .map(|s| self.text.width(s).ceil() as i64)
            .max()
            .unwrap_or(0);
        let (x, mut y) = (line / 2, line / 2);
        let dark = frame.color.yuv_from_rgb(Rgb(0, 0, 0));
        fill_rect(
            frame,
            x - 8,
            y - 6,
            w + 16,
            line * lines.len() as i64 + 12,
            dark,
            120,
        );
        let white = frame.color.yuv_from_rgb(Rgb(255, 255, 255));
        for s in lines {
            self.text.draw(frame, x, y, s, white);
            y += line;
        }
    }

    /// A red banner at the top centre, with an arrow on the side of the line being crossed.
    pub fn draw_departure(&self, frame: &mut Yuv420, side: Side) {
        let label = match side {
            Side::Left => "<<  LANE DEPARTURE LEFT",
            Side::Right => "LANE DEPARTURE RIGHT  >>",
        };
        let line = self.text.line_height().ceil() as i64;
        let w = self.text.width(label).ceil() as i64;
        let x = (frame.width as i64 - w) / 2;
        // Below the three-line numbers box in the top-left corner, which it would overlap at
        // the top on frames narrower than about twice the banner.
        let y = line / 2 + line * 4;
        let red = frame.color.yuv_from_rgb(Rgb(210, 20, 20));
        fill_rect(frame, x - line / 2, y - 6, w + line, line + 12, red, 210);
        let white = frame.color.yuv_from_rgb(Rgb(255, 255, 255));
        self.text.draw(frame, x, y, label, white);
    }

    /// The frame number and throughput in the bottom-left corner.
    pub fn draw_stats(&self, frame: &mut Yuv420, frame_no: u64, fps: f64) {
        let label = format!("frame {frame_no}   {fps:.1} fps");
        let text = &self.small_text;
        let line = text.line_height().ceil() as i64;
        let (x, y) = (line / 2, frame.height as i64 - line * 3 / 2);
        let w = text.width(&label).ceil() as i64;
        let dark = frame.color.yuv_from_rgb(Rgb(0, 0, 0));
        let white: Yuv = frame.color.yuv_from_rgb(Rgb(255, 255, 255));
        fill_rect(frame, x - 6, y - 4, w + 12, line + 8, dark, 140);
        text.draw(frame, x, y, &label, white);
    }
}

/// "Vehicle 0.12 m left of centre" for a signed offset (positive: right of the lane centre).
pub fn offset_line(offset_m: f64) -> String {
    if offset_m.abs() < 0.005 {
        "Vehicle at lane centre".to_string()
    } else {
        format!(
            "Vehicle {:.2} m {} of centre",
            offset_m.abs(),
            if offset_m > 0.0 { "right" } else { "left" }
        )
    }
}

/// The tracked lane's numbers: radius, offset and track state, while a lane is shown
/// (`tracking` or `coasting`); else [`NO_LANE`].
pub fn track_lines(t: &TrackOutput) -> Vec<String> {
    if !t.status.shows_lane() || t.radius_m.is_none() {
        return vec![NO_LANE.to_string()];
    }
    let radius = match t.radius_m {
        Some(r) if r.abs() < STRAIGHT_RADIUS_M => {
            let dir = if r > 0.0 { "right" } else { "left" };
            format!("Radius of curvature: {:.0} m ({dir})", r.abs())
        }
        _ => "Radius of curvature: straight".to_string(),
    };
    let offset = t.offset_m.map(offset_line).unwrap_or_default();
    let status = format!("{} · confidence {:.2}", t.status.name(), t.confidence);
    vec![radius, offset, status]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_read_with_their_side_and_centre_within_half_a_centimetre() {
        assert_eq!(offset_line(0.004), "Vehicle at lane centre");
        assert_eq!(offset_line(-0.004), "Vehicle at lane centre");
        assert_eq!(offset_line(0.123), "Vehicle 0.12 m right of centre");
        assert_eq!(offset_line(-0.5), "Vehicle 0.50 m left of centre");
    }
}
