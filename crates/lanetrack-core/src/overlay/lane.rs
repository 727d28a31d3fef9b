//! The bird's-eye lane drawn directly into YUV 4:2:0 frames, and a debug picture-in-picture.
//!
//! The lane area and the lines are curved polygons defined in the bird's-eye view. Only their
//! vertices are mapped back to the frame (inverse homography, then lens distortion), and the
//! polygons are scan-filled with alpha blending on the full-resolution Y plane and, with halved
//! coordinates, on the U/V planes: no full-frame inverse warp and no RGB round trip.

use super::polygon::{fill_yuv, MAX_VERTICES};
use crate::color::{ColorInfo, Rgb, Yuv};
use crate::frame::Yuv420;
use crate::lane::config::DrawConfig;
use crate::lane::masks::Masks;
use crate::lane::search::SearchTrace;
use crate::lane::{fit_x, BirdsEyeWarp, Fit, LaneFinder, LaneMeasurement, Target};
use crate::track::TrackStatus;

/// Vertices per polygon side: bird's-eye rows sampled along each fitted line. 24 keeps the
/// chord error of a tight highway curve below a pixel in the frame.
pub const SAMPLES: usize = 24;
// The band's two sides must fit the polygon filler's fixed vertex buffer.
const _: () = assert!(2 * SAMPLES <= MAX_VERTICES);

/// Overlay colours in one frame's colour space, with opacities in 1/256ths.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlayStyle {
    pub lane: Yuv,
    pub lane_alpha: u32,
    pub left: Yuv,
    pub right: Yuv,
    pub line_alpha: u32,
    /// Half of the drawn line width, bird's-eye pixels.
    pub line_half_width: f64,
}

impl OverlayStyle {
    /// Colours from RGB for frames in colour space `color`.
    pub fn new(cfg: &DrawConfig, color: ColorInfo, xm_per_px: f64) -> Self {
        let c = |v: [u8; 3]| color.yuv_from_rgb(Rgb(v[0], v[1], v[2]));
        let q = |a: f64| (a * 256.0).round() as u32;
        OverlayStyle {
            lane: c(cfg.lane_rgb),
            lane_alpha: q(cfg.lane_alpha),
            left: c(cfg.left_rgb),
            right: c(cfg.right_rgb),
            line_alpha: q(cfg.line_alpha),
            line_half_width: cfg.line_width_m / xm_per_px / 2.0,
        }
    }

    /// The style `finder`'s `[draw]` settings give frames of colour space `color`.
    pub fn of_finder(finder: &LaneFinder, color: ColorInfo) -> Self {
        OverlayStyle::new(&finder.config.draw, color, finder.scale.xm)
    }
}

/// Lane colour by track state: green when measurements are accepted, amber when predicting.
pub fn status_rgb(s: TrackStatus) -> Rgb {
    match s {
        TrackStatus::Tracking => Rgb(0, 200, 0),
        TrackStatus::Acquiring => Rgb(120, 200, 60),
        TrackStatus::Coasting => Rgb(230, 160, 0),
        TrackStatus::Lost => Rgb(200, 0, 0),
    }
}

/// A polygon's vertices in frame pixels, on the stack.
struct Polygon {
    pts: [(f64, f64); MAX_VERTICES],
    n: usize,
}

impl Polygon {
    fn new() -> Self {
        Polygon {
            pts: [(0.0, 0.0); MAX_VERTICES],
            n: 0,
        }
    }

    fn points(&self) -> &[(f64, f64)] {
        &self.pts[..self.n]
    }

    fn push(&mut self, p: Option<(f64, f64)>) {
        if let Some(p) = p {
            if self.n < MAX_VERTICES && p.0.is_finite() && p.1.is_finite() {
                self.pts[self.n] = p;
                self.n += 1;
            }
        }
    }

    /// The band between `x = left(y)` and `x = right(y)` of the bird's-eye view, mapped to the
    /// frame: down the left side, back up the right side.
    fn band(
        warp: &BirdsEyeWarp,
        onto: Target,
        left: impl Fn(f64) -> f64,
        right: impl Fn(f64) -> f64,
    ) -> Polygon {
        let mut p = Polygon::new();
        let h = (warp.height - 1) as f64;
        for i in 0..SAMPLES {
            let y = h * i as f64 / (SAMPLES - 1) as f64;
            p.push(warp.to_target(onto, left(y), y));
        }
        for i in (0..SAMPLES).rev() {
            let y = h * i as f64 / (SAMPLES - 1) as f64;
            p.push(warp.to_target(onto, right(y), y));
        }
        p
    }
}

/// Draw the translucent lane area between the fits and the two lines onto `frame`, which is the
/// decoded picture or its undistorted version as `onto` says.
pub fn draw_lane(
    frame: &mut Yuv420,
    warp: &BirdsEyeWarp,
    onto: Target,
    left: &Fit,
    right: &Fit,
    style: &OverlayStyle,
) {
    let lane = Polygon::band(warp, onto, |y| fit_x(left, y), |y| fit_x(right, y));
    fill_yuv(frame, lane.points(), style.lane, style.lane_alpha);
    let hw = style.line_half_width;
    for (f, c) in [(left, style.left), (right, style.right)] {
        let line = Polygon::band(warp, onto, |y| fit_x(f, y) - hw, |y| fit_x(f, y) + hw);
        fill_yuv(frame, line.points(), c, style.line_alpha);
    }
}

/// Draw a detected measurement's lane onto `frame`, a decoded picture (nothing when not
/// detected): what `lanetrack frame` shows for a still.
pub fn draw_measurement(frame: &mut Yuv420, finder: &LaneFinder, meas: &LaneMeasurement) {
    if let Some(fit) = meas.fits() {
        let style = OverlayStyle::of_finder(finder, frame.color);
        draw_lane(
            frame,
            &finder.warp,
            Target::Decoded,
            &fit.left,
            &fit.right,
            &style,
        );
    }
}

/// Set one pixel of a frame (luma and its chroma sample) to `c`, ignoring out-of-frame points.
fn put(frame: &mut Yuv420, x: i64, y: i64, c: Yuv) {
    if x < 0 || y < 0 || x as usize >= frame.width || y as usize >= frame.height {
        return;
    }
    let (x, y) = (x as usize, y as usize);
    let w = frame.width;
    let cw = frame.chroma_width();
    frame.y[y * w + x] = c.y;
    frame.u[(y / 2) * cw + x / 2] = c.u;
    frame.v[(y / 2) * cw + x / 2] = c.v;
}

/// Debug picture-in-picture: the combined mask and the bird's-eye view with search windows and
/// fits, as thumbnails `thumb_h` rows tall in the top-right corner of `frame`.
#[allow(clippy::too_many_arguments)]
pub fn draw_debug_pip(
    frame: &mut Yuv420,
    view: &Yuv420,
    masks: &Masks,
    trace: &SearchTrace,
    fits: Option<(&Fit, &Fit)>,
    style: &OverlayStyle,
    thumb_h: usize,
) {
    let (vw, vh) = (view.width, view.height);
    if vw == 0 || vh == 0 || thumb_h == 0 {
        return;
    }
    let th = thumb_h.min(frame.height);
    let tw = (vw * th / vh).max(1);
    const PAD: usize = 8;
    if 2 * tw + 3 * PAD > frame.width {
        return;
    }
    let black = if frame.color.full_range { 0 } else { 16 };
    let white = if frame.color.full_range { 255 } else { 235 };
    let ox_mask = frame.width - 2 * tw - 2 * PAD;
    let ox_view = frame.width - tw - PAD;
    let (cw, vcw) = (frame.chroma_width(), view.chroma_width());
    for ty in 0..th {
        let sy = ty * vh / th;
        for tx in 0..tw {
            let sx = tx * vw / tw;
            let (fx, fy) = (ox_mask + tx, PAD + ty);
            let m = masks.combined.get(sy * vw + sx).copied().unwrap_or(0);
            frame.y[fy * frame.width + fx] = if m != 0 { white } else { black };
            frame.u[(fy / 2) * cw + fx / 2] = 128;
            frame.v[(fy / 2) * cw + fx / 2] = 128;
            let fx = ox_view + tx;
            frame.y[fy * frame.width + fx] = view.y[sy * vw + sx];
            frame.u[(fy / 2) * cw + fx / 2] = view.u[(sy / 2) * vcw + sx / 2];
            frame.v[(fy / 2) * cw + fx / 2] = view.v[(sy / 2) * vcw + sx / 2];
        }
    }
    let to_thumb = |x: f64, y: f64| -> (i64, i64) {
        (
            (ox_view as f64 + x * tw as f64 / vw as f64).round() as i64,
            (PAD as f64 + y * th as f64 / vh as f64).round() as i64,
        )
    };
    let green = Yuv {
        y: style.lane.y,
        u: style.lane.u,
        v: style.lane.v,
    };
    for win in &trace.windows {
        let (x0, y0) = to_thumb(win.x0 as f64, win.y0 as f64);
        let (x1, y1) = to_thumb(win.x1 as f64, win.y1 as f64);
        for x in x0..=x1 {
            put(frame, x, y0, green);
            put(frame, x, y1, green);
        }
        for y in y0..=y1 {
            put(frame, x0, y, green);
            put(frame, x1, y, green);
        }
    }
    if let Some((l, r)) = fits {
        for (f, c) in [(l, style.left), (r, style.right)] {
            for y in 0..vh {
                let (x, ty) = to_thumb(fit_x(f, y as f64), y as f64);
                put(frame, x, ty, c);
                put(frame, x + 1, ty, c);
            }
        }
    }
}
