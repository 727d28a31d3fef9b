//! Tracking the two straight lines over time with the crate's Kalman filter ([`crate::track::ekf`]).
//!
//! Each line is its own two-number state, `x = [dxdy, x_ref]ᵀ`: slope and the column where it
//! crosses the reference row (the bottom of the region of interest). The crossing is used
//! instead of `x0` (the column at row 0) because it is where the segments are, so its error is
//! nearly independent of the slope's. The lines are not coupled (a straight-lane model has no
//! shared curvature to couple them by), and nothing about a straight line's motion is known
//! beyond "slowly", so the model is a random walk:
//!
//! ```text
//!   F = I        Q = diag(q_slope², q_x²) · dt        H = I        R = diag(r_slope², r_x²)
//! ```
//!
//! Each measured line is gated on its own (squared Mahalanobis distance against
//! `[hough] gate_chi2`); a line unmeasured or rejected for `coast_timeout_s` is dropped and the
//! next measurement starts it again, so a real jump (a lane change) costs that long.

// F, Q, H, R, P as in the formulas.
#![allow(non_snake_case)]

use nalgebra::{Matrix2, Vector2};

use super::lines::Line;
use crate::track::ekf::{self, Gaussian, ObservationModel, TransitionModel};
use crate::track::TrackStatus;

/// Random-walk densities: how far a line's slope and crossing may wander per √s. A car changes
/// lanes in ~2 s across ~600 px of crossing at 720p; the slope changes by ~0.5 over a bend's
/// entry. Scaled with the frame height.
const Q_SLOPE: f64 = 0.4;
const Q_X_PER_HEIGHT: f64 = 0.15;
/// Measurement noise: segment averages scatter by a few pixels and about 1° between frames.
const R_SLOPE: f64 = 0.03;
const R_X_PER_HEIGHT: f64 = 0.008;
/// Accepted frames before a new track counts as tracking.
const CONFIRM_FRAMES: u32 = 3;

struct RandomWalk {
    q: Vector2<f64>,
}

impl TransitionModel<2> for RandomWalk {
    fn F(&self, _dt: f64) -> Matrix2<f64> {
        Matrix2::identity()
    }
    fn Q(&self, dt: f64) -> Matrix2<f64> {
        Matrix2::from_diagonal(&self.q.component_mul(&self.q)) * dt
    }
}

struct Direct {
    r: Vector2<f64>,
}

impl ObservationModel<2, 2> for Direct {
    fn h(&self, x: &Vector2<f64>) -> Vector2<f64> {
        *x
    }
    fn H(&self, _x: &Vector2<f64>) -> Matrix2<f64> {
        Matrix2::identity()
    }
    fn R(&self) -> Matrix2<f64> {
        Matrix2::from_diagonal(&self.r.component_mul(&self.r))
    }
}

#[derive(Clone, Copy, Debug)]
struct LineTrack {
    belief: Gaussian<2>,
    last_accepted_s: f64,
}

/// What the tracker says after a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinesOutput {
    pub status: TrackStatus,
    /// Filtered lines (`None` for a line not tracked).
    pub left: Option<Line>,
    pub right: Option<Line>,
    /// At least one measured line was accepted this frame.
    pub accepted: bool,
    /// The larger Mahalanobis distance of this frame's measured lines.
    pub innovation: Option<f64>,
    /// 0..1: how well the crossings are known, `exp(−σ_x / (0.02·height))` averaged over both
    /// lines (0 for a line not tracked). A heuristic for the overlay, not a probability.
    pub confidence: f64,
}

/// The two-line tracker of one video.
#[derive(Clone, Debug)]
pub struct LinesTracker {
    y_ref: f64,
    height: f64,
    gate_chi2: f64,
    coast_timeout_s: f64,
    tracks: [Option<LineTrack>; 2],
    last_s: Option<f64>,
    confirmed: u32,
    /// A track existed and was dropped: `lost` until a new one starts.
    had_track: bool,
}

impl LinesTracker {
    /// Lines compared at frame row `y_ref` of `height`-row frames.
    pub fn new(y_ref: f64, height: usize, gate_chi2: f64, coast_timeout_s: f64) -> Self {
        LinesTracker {
            y_ref,
            height: height as f64,
            gate_chi2,
            coast_timeout_s,
            tracks: [None, None],
            last_s: None,
            confirmed: 0,
            had_track: false,
        }
    }

    /// Advance to `pts_s` and take this frame's measured lines (left, right); `pair_ok` says the
    /// measured pair passed the detector's checks (only such a pair may start a track).
    pub fn step(&mut self, pts_s: f64, measured: [Option<Line>; 2], pair_ok: bool) -> LinesOutput {
        let dt = self
            .last_s
            .map(|t| (pts_s - t).clamp(0.0, 1.0))
            .unwrap_or(0.0);
        self.last_s = Some(pts_s);
        let walk = RandomWalk {
            q: Vector2::new(Q_SLOPE, Q_X_PER_HEIGHT * self.height),
        };
        let obs = Direct {
            r: Vector2::new(R_SLOPE, R_X_PER_HEIGHT * self.height),
        };
        let (mut accepted, mut innovation) = (false, None::<f64>);
        let any_track = self.tracks.iter().any(Option::is_some);
        for (slot, m) in self.tracks.iter_mut().zip(measured) {
            if let Some(t) = slot {
                if pts_s - t.last_accepted_s > self.coast_timeout_s {
                    *slot = None;
                }
            }
            let z = m.map(|l| Vector2::new(l.dxdy, l.x_at(self.y_ref)));
            match (slot.as_mut(), z) {
                (Some(t), z) => {
                    t.belief = ekf::predict(&t.belief, &walk, dt);
                    let Some(z) = z else { continue };
                    let Ok(inn) = ekf::innovation(&t.belief, &obs, &z) else {
                        continue;
                    };
                    let d = inn.d2.sqrt();
                    innovation = Some(innovation.map_or(d, |v: f64| v.max(d)));
                    if inn.d2 <= self.gate_chi2 {
                        if let Ok(post) = ekf::update(&t.belief, &inn) {
                            t.belief = post;
                            t.last_accepted_s = pts_s;
                            accepted = true;
                        }
                    }
                }
                // A new line starts from a checked pair, or beside a line already tracked.
                (None, Some(z)) if pair_ok || any_track => {
                    *slot = Some(LineTrack {
                        belief: Gaussian {
                            x: z,
                            P: obs.R() * 4.0,
                        },
                        last_accepted_s: pts_s,
                    });
                    accepted = true;
                }
                (None, _) => {}
            }
        }
        let tracked = self.tracks.iter().filter(|t| t.is_some()).count();
        self.had_track |= tracked > 0;
        let status = if tracked == 0 {
            self.confirmed = 0;
            if self.had_track {
                TrackStatus::Lost
            } else {
                TrackStatus::Acquiring
            }
        } else if accepted {
            self.confirmed += 1;
            if self.confirmed >= CONFIRM_FRAMES {
                TrackStatus::Tracking
            } else {
                TrackStatus::Acquiring
            }
        } else {
            TrackStatus::Coasting
        };
        let line = |t: &Option<LineTrack>| {
            t.map(|t| Line {
                dxdy: t.belief.x[0],
                x0: t.belief.x[1] - t.belief.x[0] * self.y_ref,
            })
        };
        let conf = |t: &Option<LineTrack>| {
            t.map_or(0.0, |t| {
                (-t.belief.P[(1, 1)].sqrt() / (0.02 * self.height)).exp()
            })
        };
        LinesOutput {
            status,
            left: line(&self.tracks[0]),
            right: line(&self.tracks[1]),
            accepted,
            innovation,
            confidence: (conf(&self.tracks[0]) + conf(&self.tracks[1])) / 2.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(x_ref: f64, dxdy: f64) -> Line {
        Line {
            dxdy,
            x0: x_ref - dxdy * 670.0,
        }
    }

    #[test]
    fn steady_lines_are_tracked_and_a_wild_one_is_gated_out() {
        let mut t = LinesTracker::new(670.0, 720, 13.8, 0.5);
        let mut out = t.step(
            0.0,
            [Some(line(250.0, -1.4)), Some(line(1050.0, 1.5))],
            true,
        );
        for i in 1..10 {
            let noise = if i % 2 == 0 { 2.0 } else { -2.0 };
            out = t.step(
                i as f64 / 25.0,
                [
                    Some(line(250.0 + noise, -1.4)),
                    Some(line(1050.0 - noise, 1.5)),
                ],
                true,
            );
        }
        assert_eq!(out.status, TrackStatus::Tracking);
        let l = out.left.unwrap();
        assert!((l.x_at(670.0) - 250.0).abs() < 2.0 && (l.dxdy + 1.4).abs() < 0.01);
        // A guard rail taken for the left line: far off, rejected; the filtered line stays.
        let out = t.step(0.4, [Some(line(60.0, -3.0)), Some(line(1050.0, 1.5))], true);
        assert!(out.innovation.unwrap() > 10.0);
        assert!((out.left.unwrap().x_at(670.0) - 250.0).abs() < 3.0);
        // Nothing measured for longer than the timeout: the lines are dropped.
        let mut s = 0.44;
        let mut o = out;
        while s < 1.2 {
            o = t.step(s, [None, None], false);
            s += 0.04;
        }
        assert_eq!(o.status, TrackStatus::Lost);
        assert!(o.left.is_none() && o.right.is_none());
    }

    #[test]
    fn an_unchecked_pair_does_not_start_a_track() {
        let mut t = LinesTracker::new(670.0, 720, 13.8, 0.5);
        let o = t.step(0.0, [Some(line(250.0, -1.4)), None], false);
        assert_eq!(o.status, TrackStatus::Acquiring);
        assert!(o.left.is_none());
    }
}
