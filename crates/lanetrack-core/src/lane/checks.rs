//! The sanity checks that decide whether a fitted pair is `detected`: pixels, span, residual,
//! lane width and parallelism where both lines are seen, the ego lane, curvature, and that each
//! line is a painted stripe.

use super::fit::{fit_x, Fit, LineFit};
use super::masks::Masks;
use super::stripe::stripe_contrast;
use super::{geometry, LaneFinder, LaneMeasurement, Rejection, Side};

impl LaneFinder {
    /// Both lines must be stripes of paint, denser in mask pixels on the fit than beside it
    /// (the last check: it reads the mask, the others only the fits).
    pub(super) fn check_paint(&self, m: &Masks, meas: &LaneMeasurement) -> Option<Rejection> {
        let min = self.checks.cfg.min_stripe_contrast;
        if min <= 0.0 {
            return None;
        }
        for (side, fit) in [(Side::Left, &meas.fit.left), (Side::Right, &meas.fit.right)] {
            let contrast = stripe_contrast(m, fit, self.scale.xm);
            if contrast < min {
                return Some(Rejection::NotPaint {
                    side,
                    contrast,
                    min,
                });
            }
        }
        None
    }

    /// Narrowest and widest lane width over the rows where both lines are seen: from the car up
    /// to the lower of the two lines' topmost pixels (at least the nearest 30 % of the view), in
    /// rows where both fits are inside the view. Beyond that a fit is extrapolation: on a tight
    /// bend a line leaves the side of the view, and its parabola past that point says nothing
    /// about the road.
    fn width_range(&self, lf: &LineFit, rf: &LineFit) -> (f64, f64) {
        let (h, view_h) = (self.scale.y_car, self.config.warp.height as f64);
        let view_w = self.config.warp.width as f64;
        let top = (lf.top.max(rf.top) * view_h).min(0.7 * h);
        let (mut wmin, mut wmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..=8 {
            let y = top + (h - top) * i as f64 / 8.0;
            let inside = |f: &Fit| (0.0..=view_w).contains(&fit_x(f, y));
            // The car's row is always measured (it may lie below the view).
            if i < 8 && !(inside(&lf.fit) && inside(&rf.fit)) {
                continue;
            }
            let wm = geometry::width_m(&lf.fit, &rf.fit, y, &self.scale);
            wmin = wmin.min(wm);
            wmax = wmax.max(wm);
        }
        (wmin, wmax)
    }

    pub(super) fn check(
        &self,
        lf: &LineFit,
        rf: &LineFit,
        meas: &LaneMeasurement,
    ) -> Option<Rejection> {
        let c = &self.checks.cfg;
        for (side, f) in [(Side::Left, lf), (Side::Right, rf)] {
            if f.pixels < self.checks.min_pixels {
                return Some(Rejection::TooFewPixels {
                    side,
                    pixels: f.pixels,
                    min: self.checks.min_pixels,
                });
            }
        }
        // One line must cover a good part of the view; the other may be a dash or two whose
        // shape was borrowed above.
        let best_span = lf.span.max(rf.span);
        if best_span < c.min_line_span {
            let side = if lf.span < rf.span {
                Side::Left
            } else {
                Side::Right
            };
            return Some(Rejection::TooShort {
                side,
                span: best_span,
                min: c.min_line_span,
            });
        }
        for (side, f) in [(Side::Left, lf), (Side::Right, rf)] {
            let rms_m = f.rms_px * self.scale.xm;
            if rms_m > c.max_residual_m {
                return Some(Rejection::Residual {
                    side,
                    rms_m,
                    max: c.max_residual_m,
                });
            }
        }
        let h = self.scale.y_car;
        let (wmin, wmax) = self.width_range(lf, rf);
        for wm in [wmin, wmax, meas.lane_width_m] {
            if !(c.min_lane_width_m..=c.max_lane_width_m).contains(&wm) {
                return Some(Rejection::LaneWidth {
                    width_m: wm,
                    min: c.min_lane_width_m,
                    max: c.max_lane_width_m,
                });
            }
        }
        // The lane must contain the car: its left line left of the camera's ground point, its
        // right line right of it (the offset is measured from the lane centre).
        if meas.offset_m.abs() >= meas.lane_width_m / 2.0 {
            return Some(Rejection::NotEgoLane {
                offset_m: meas.offset_m,
                width_m: meas.lane_width_m,
            });
        }
        if wmax - wmin > c.max_width_spread_m {
            return Some(Rejection::NotParallel {
                spread_m: wmax - wmin,
                max: c.max_width_spread_m,
            });
        }
        // Each line must be plausibly curved on its own, not only their mean.
        for f in [&meas.fit.left, &meas.fit.right] {
            let k = geometry::curvature_per_m(f, h, &self.scale);
            let r = geometry::radius_from_curvature(k);
            if r < c.min_radius_m {
                return Some(Rejection::Curvature {
                    radius_m: r,
                    min: c.min_radius_m,
                });
            }
        }
        None
    }
}
