//! The straight-lane detector for one video: region of interest, working plane, Canny, Hough,
//! the two lines, their vanishing point and the turn hint.

use serde::Serialize;

use super::canny::{canny, normal_angles, CannyScratch};
use super::config::HoughConfig;
use super::error::HoughError;
use super::lines::{fit_sides, Line, SideLines, Verdict};
use super::pht::{segments, PhtParams, PhtScratch, Segment};
use crate::markings;

/// The far sample of the paint test, as a fraction of the region's width at that row: about
/// twice a lane line's width when the region spans about 1.4 lane widths (the default).
const PAINT_FAR_OF_SPAN: f64 = 0.045;

/// Which way the road ahead turns, from where the two lines meet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Turn {
    Left,
    Straight,
    Right,
}

impl Turn {
    /// As in the report: `"left"`, `"straight"`, `"right"`.
    pub fn name(self) -> &'static str {
        match self {
            Turn::Left => "left",
            Turn::Straight => "straight",
            Turn::Right => "right",
        }
    }

    /// The overlay's words.
    pub fn label(self) -> &'static str {
        match self {
            Turn::Left => "Turn left",
            Turn::Straight => "Straight",
            Turn::Right => "Turn right",
        }
    }

    /// A vanishing point at column `vp_x` of a `width`-wide picture: more than
    /// `threshold · width` left (right) of the centre is a left (right) turn.
    pub fn from_vanishing_point(vp_x: f64, width: usize, threshold: f64) -> Turn {
        let d = vp_x - width as f64 / 2.0;
        if d < -threshold * width as f64 {
            Turn::Left
        } else if d > threshold * width as f64 {
            Turn::Right
        } else {
            Turn::Straight
        }
    }
}

/// Why a frame's pair of lines is not a detection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HoughRejection {
    NoLeftLine,
    NoRightLine,
    /// The lines cross below the top of the region of interest, or not at all: not a lane.
    BadVanishingPoint,
}

impl std::fmt::Display for HoughRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            HoughRejection::NoLeftLine => "no left line",
            HoughRejection::NoRightLine => "no right line",
            HoughRejection::BadVanishingPoint => "lines do not meet above the road",
        })
    }
}

/// One frame's result, in the pixels of the plane the detector was given.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HoughMeasurement {
    pub lines: SideLines,
    /// Both lines found and meeting above the region of interest.
    pub detected: bool,
    pub rejection: Option<HoughRejection>,
    pub vanishing_point: Option<(f64, f64)>,
}

/// Buffers of one worker, reused from frame to frame.
#[derive(Clone, Debug, Default)]
pub struct HoughBuffers {
    /// The region's bounding box of the luma, averaged down to working resolution.
    pub gray: Vec<u8>,
    /// Canny's output over `gray` with the outside of the polygon cleared.
    pub edges: Vec<u8>,
    /// Each edge pixel's gradient direction, degrees, for the Hough transform.
    angles: Vec<u8>,
    canny: CannyScratch,
    pht: PhtScratch,
    segments: Vec<Segment>,
}

/// The detector for `width x height` luma planes, set up once per video.
#[derive(Clone, Debug)]
pub struct HoughDetector {
    pub config: HoughConfig,
    pub width: usize,
    pub height: usize,
    /// The region's bounding box in frame pixels (`x0, y0` inclusive; a multiple of the
    /// downscale) and the working plane's size.
    x0: usize,
    y0: usize,
    pub work_w: usize,
    pub work_h: usize,
    /// Per working row, the columns `[from, to)` inside the polygon.
    spans: Vec<(usize, usize)>,
    params: PhtParams,
    /// Frame row the lines' crossings are compared at (the polygon's bottom).
    y_ref: f64,
    /// Lines must meet above this frame row.
    max_vp_y: f64,
    /// The paint test's far sample as a share of the region's width at its row
    /// ([`PAINT_FAR_OF_SPAN`] unless [`HoughDetector::with_region_lanes`] says otherwise).
    paint_far_of_span: f64,
}

impl HoughDetector {
    /// # Errors
    /// [`HoughError::Config`] for an invalid config, [`HoughError::FrameSize`] when the region
    /// of interest is smaller than the edge detector can work on at this frame size.
    pub fn new(config: &HoughConfig, width: usize, height: usize) -> Result<Self, HoughError> {
        config.validate()?;
        let ds = config.downscale;
        let (fw, fh) = (width as f64, height as f64);
        let px: Vec<(f64, f64)> = config.roi.iter().map(|p| (p[0] * fw, p[1] * fh)).collect();
        let xmin = px.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let xmax = px.iter().map(|p| p.0).fold(0.0, f64::max);
        let ymin = px.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let ymax = px.iter().map(|p| p.1).fold(0.0, f64::max);
        // Three working pixels of margin around the polygon: the blur and Sobel need them, and
        // the polygon's own border must not be mistaken for an edge (it is cleared after Canny).
        let margin = 3 * ds;
        let x0 = ((xmin as usize).saturating_sub(margin) / ds) * ds;
        let y0 = ((ymin as usize).saturating_sub(margin) / ds) * ds;
        let x1 = ((xmax.ceil() as usize + margin).min(width)) / ds * ds;
        let y1 = ((ymax.ceil() as usize + margin).min(height)) / ds * ds;
        let (work_w, work_h) = ((x1.saturating_sub(x0)) / ds, (y1.saturating_sub(y0)) / ds);
        if work_w < 16 || work_h < 16 {
            return Err(HoughError::FrameSize {
                width,
                height,
                work_w,
                work_h,
            });
        }
        let spans = (0..work_h)
            .map(|r| {
                let y = (y0 + r * ds) as f64 + (ds as f64 - 1.0) / 2.0;
                let (a, b) = polygon_span(&px, y);
                let to_work = |x: f64| ((x - x0 as f64) / ds as f64).clamp(0.0, work_w as f64);
                (to_work(a).ceil() as usize, to_work(b).floor() as usize)
            })
            .collect();
        let scale = height as f64 / ds as f64;
        let params = PhtParams::new(
            config.min_lean_deg,
            config.max_lean_deg,
            config.hough_votes,
            (config.min_segment * scale).max(2.0),
            (config.max_gap * scale).round() as usize,
        );
        let y_ref = (px[2].1 + px[3].1) / 2.0;
        let top = (px[0].1 + px[1].1) / 2.0;
        Ok(HoughDetector {
            config: config.clone(),
            width,
            height,
            x0,
            y0,
            work_w,
            work_h,
            spans,
            params,
            y_ref,
            max_vp_y: top + 0.25 * (y_ref - top),
            paint_far_of_span: PAINT_FAR_OF_SPAN,
        })
    }

    /// The same detector for a region about `times` as wide, in lane widths, as the default
    /// (which spans about 1.4 lanes): the paint test then expects paint `times` narrower than
    /// the region's width says. A wide region over a road that is small in the picture (a long
    /// lens, a horizon low in the frame) is several lanes wide at every row, and paint as wide
    /// as the default expects there is wider than the lane's own lines.
    #[must_use]
    pub fn with_region_lanes(mut self, times: f64) -> Self {
        if times.is_finite() && times > 0.0 {
            self.paint_far_of_span = PAINT_FAR_OF_SPAN / times;
        }
        self
    }

    /// The region of interest's top and bottom rows (frame pixels).
    pub fn roi_rows(&self) -> (f64, f64) {
        let fh = self.height as f64;
        let r = &self.config.roi;
        ((r[0][1] + r[1][1]) / 2.0 * fh, self.y_ref)
    }

    /// Find the two lines in the luma plane `y` (`width x height`, row-major).
    pub fn detect(&self, y: &[u8], buf: &mut HoughBuffers) -> HoughMeasurement {
        if y.len() < self.width * self.height {
            return HoughMeasurement::default();
        }
        self.working_plane(y, &mut buf.gray);
        canny(
            &buf.gray,
            self.work_w,
            self.work_h,
            self.config.canny_low.round() as u16,
            self.config.canny_high.round() as u16,
            &mut buf.canny,
            &mut buf.edges,
        );
        for (row, &(a, b)) in buf.edges.chunks_exact_mut(self.work_w).zip(&self.spans) {
            let b = b.max(a);
            row[..a].fill(0);
            row[b..].fill(0);
        }
        normal_angles(&buf.edges, self.work_w, &buf.canny, &mut buf.angles);
        segments(
            &buf.edges,
            Some(&buf.angles),
            self.work_w,
            self.work_h,
            &self.params,
            &mut buf.pht,
            &mut buf.segments,
        );
        let ds = self.config.downscale as f64;
        let half = (ds - 1.0) / 2.0;
        let to_frame = |s: &Segment| Segment {
            x1: s.x1 * ds + half + self.x0 as f64,
            y1: s.y1 * ds + half + self.y0 as f64,
            x2: s.x2 * ds + half + self.x0 as f64,
            y2: s.y2 * ds + half + self.y0 as f64,
        };
        let mut paint = Vec::with_capacity(buf.segments.len());
        let mut not_paint = Vec::new();
        for s in &buf.segments {
            let min = self.config.paint_contrast;
            if min <= 0.0 || self.paint_contrast(&buf.gray, s) >= min {
                paint.push(to_frame(s));
            } else {
                not_paint.push(to_frame(s));
            }
        }
        let mut lines = fit_sides(
            &paint,
            self.width as f64 / 2.0,
            self.y_ref,
            self.config.min_lean_deg,
            self.config.max_lean_deg,
            self.config.iqr_k,
        );
        lines
            .segments
            .extend(not_paint.into_iter().map(|s| (s, Verdict::NotPaint)));
        let mut m = HoughMeasurement {
            lines,
            ..HoughMeasurement::default()
        };
        match (m.lines.left, m.lines.right) {
            (None, _) => m.rejection = Some(HoughRejection::NoLeftLine),
            (_, None) => m.rejection = Some(HoughRejection::NoRightLine),
            (Some(l), Some(r)) => match self.vanishing_point(&l, &r) {
                Some(vp) => {
                    m.vanishing_point = Some(vp);
                    m.detected = true;
                }
                None => m.rejection = Some(HoughRejection::BadVanishingPoint),
            },
        }
        m
    }

    /// Where `l` and `r` meet, when that is above the road (and the left line is left of the
    /// right one at the bottom).
    pub fn vanishing_point(&self, l: &Line, r: &Line) -> Option<(f64, f64)> {
        let (vx, vy) = l.intersection(r)?;
        let ok = vy.is_finite()
            && vy < self.max_vp_y
            && vy > -(self.height as f64)
            && l.x_at(self.y_ref) < r.x_at(self.y_ref);
        ok.then_some((vx, vy))
    }

    /// The turn hint for a vanishing point.
    pub fn turn(&self, vp: (f64, f64)) -> Turn {
        Turn::from_vanishing_point(vp.0, self.width, self.config.turn_threshold)
    }

    /// How much a segment (working pixels) looks like the edge of a painted line: paint is a
    /// narrow band brighter than the road on both sides, so beside a paint edge the brighter
    /// side is bright close by and dark again a little further out. A crack (a narrow dark
    /// band), a seam between asphalt and concrete or the foot of a barrier (steps) are not.
    /// Returns, averaged along the segment, the near sample on the brighter side minus the
    /// larger of the near sample on the other side and the far sample on its own side (levels).
    fn paint_contrast(&self, gray: &[u8], s: &Segment) -> f64 {
        const SAMPLES: usize = 8;
        let (ww, wh) = (self.work_w as isize, self.work_h as isize);
        let len = s.length().max(1e-9);
        // Unit normal to the segment.
        let (nx, ny) = (-(s.y2 - s.y1) / len, (s.x2 - s.x1) / len);
        let at = |x: f64, y: f64| {
            let (xi, yi) = (x.round() as isize, y.round() as isize);
            (xi >= 0 && yi >= 0 && xi < ww && yi < wh).then(|| gray[(yi * ww + xi) as usize] as f64)
        };
        let (mut sum, mut n) = (0.0, 0usize);
        for k in 0..SAMPLES {
            let t = (k as f64 + 0.5) / SAMPLES as f64;
            let (x, y) = (s.x1 + t * (s.x2 - s.x1), s.y1 + t * (s.y2 - s.y1));
            // Paint width scales with the road's width at this row, which the region's span
            // follows: the far sample at ~2 paint widths, the near one inside the paint.
            let row = (y.round() as usize).min(self.spans.len() - 1);
            let (a, b) = self.spans[row];
            let far = (self.paint_far_of_span * b.saturating_sub(a) as f64).max(3.0);
            let near = (far / 8.0).max(1.0);
            let side = |d: f64| at(x + d * nx, y + d * ny);
            let (Some(p_near), Some(m_near), Some(p_far), Some(m_far)) =
                (side(near), side(-near), side(far), side(-far))
            else {
                continue;
            };
            sum += markings::edge_contrast(p_near, m_near, p_far, m_far);
            n += 1;
        }
        if n == 0 {
            0.0
        } else {
            sum / n as f64
        }
    }

    /// Copy (downscale 1) or block-average the region's bounding box into `out`.
    fn working_plane(&self, y: &[u8], out: &mut Vec<u8>) {
        let ds = self.config.downscale;
        let (ww, wh) = (self.work_w, self.work_h);
        out.clear();
        out.resize(ww * wh, 0);
        let w = self.width;
        for (r, dst) in out.chunks_exact_mut(ww).enumerate() {
            let fy = self.y0 + r * ds;
            if ds == 1 {
                dst.copy_from_slice(&y[fy * w + self.x0..fy * w + self.x0 + ww]);
                continue;
            }
            let round = (ds * ds / 2) as u32;
            let shift = (ds * ds).trailing_zeros();
            for (c, d) in dst.iter_mut().enumerate() {
                let mut s = 0u32;
                for k in 0..ds {
                    let at = (fy + k) * w + self.x0 + c * ds;
                    for v in &y[at..at + ds] {
                        s += *v as u32;
                    }
                }
                *d = ((s + round) >> shift) as u8;
            }
        }
    }
}

/// The columns where a convex polygon crosses row `y` (empty span when it does not).
fn polygon_span(pts: &[(f64, f64)], y: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..pts.len() {
        let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
        if (a.1 <= y) != (b.1 <= y) {
            let x = a.0 + (y - a.1) * (b.0 - a.0) / (b.1 - a.1);
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if lo > hi {
        (0.0, 0.0)
    } else {
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grey road with two bright painted bands meeting at `vp`, in a `w x h` luma plane.
    pub(crate) fn road(w: usize, h: usize, vp: (f64, f64), bottom: (f64, f64)) -> Vec<u8> {
        let mut y = vec![70u8; w * h];
        for row in (vp.1 as usize + 5)..h {
            let t = (row as f64 - vp.1) / (h as f64 - vp.1);
            let half = 1.0 + 12.0 * t;
            for xb in [bottom.0, bottom.1] {
                let x = vp.0 + t * (xb - vp.0);
                for c in 0..w {
                    if (c as f64 - x).abs() <= half {
                        y[row * w + c] = 210;
                    }
                }
            }
        }
        y
    }

    #[test]
    fn drawn_lane_lines_are_found_where_they_were_drawn() {
        let (w, h) = (1280, 720);
        let vp = (640.0, 420.0);
        let plane = road(w, h, vp, (200.0, 1100.0));
        let d = HoughDetector::new(&HoughConfig::default(), w, h).unwrap();
        let m = d.detect(&plane, &mut HoughBuffers::default());
        assert!(m.detected, "{:?}", m.rejection);
        let (l, r) = (m.lines.left.unwrap(), m.lines.right.unwrap());
        // The band centres at the bottom row of the region: within the band's half width.
        let yb = 0.93 * h as f64;
        let t = (yb - vp.1) / (h as f64 - vp.1);
        let (el, er) = (vp.0 + t * (200.0 - vp.0), vp.0 + t * (1100.0 - vp.0));
        assert!((l.x_at(yb) - el).abs() < 12.0, "{} vs {el}", l.x_at(yb));
        assert!((r.x_at(yb) - er).abs() < 12.0, "{} vs {er}", r.x_at(yb));
        let (vx, vy) = m.vanishing_point.unwrap();
        assert!(
            (vx - vp.0).abs() < 10.0 && (vy - vp.1).abs() < 15.0,
            "{vx} {vy}"
        );
        assert_eq!(d.turn((vx, vy)), Turn::Straight);
    }

    #[test]
    fn a_vanishing_point_off_centre_is_a_turn_and_a_blank_frame_is_no_line() {
        let (w, h) = (1280, 720);
        let d = HoughDetector::new(&HoughConfig::default(), w, h).unwrap();
        assert_eq!(d.turn((400.0, 420.0)), Turn::Left);
        assert_eq!(d.turn((900.0, 420.0)), Turn::Right);
        let m = d.detect(&vec![90; w * h], &mut HoughBuffers::default());
        assert!(!m.detected);
        assert_eq!(m.rejection, Some(HoughRejection::NoLeftLine));
        // Too small a frame for the region: an error, not a panic.
        assert!(matches!(
            HoughDetector::new(&HoughConfig::default(), 40, 30),
            Err(HoughError::FrameSize { .. })
        ));
    }
}
