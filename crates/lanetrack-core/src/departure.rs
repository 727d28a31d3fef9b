//! Lane departure warning: time to line crossing (TLC) from the tracker's filtered offset, with
//! hysteresis so the warning neither flickers nor lingers.
//!
//! The vehicle is a box `vehicle_width_m` wide centred on the camera. With the filtered offset `o`
//! from the lane centre (positive = right) and the lane width `w`, its edges are
//!
//! ```text
//!   d_right = w/2 − vehicle_width/2 − o      d_left = w/2 − vehicle_width/2 + o
//! ```
//!
//! metres from the lines. The lateral rate `ȯ` and acceleration `ö` come from a least-squares
//! parabola through the offsets of the last [`DepartureConfig::fit_window_s`], evaluated at the
//! newest frame (the offset is already Kalman-filtered, but the difference of two frames 33 ms
//! apart still jitters by tenths of a m/s; a fit over a window averages that out with a known
//! delay). Moving right at `ȯ > min_rate_mps`, the time to crossing solves
//! `d_right = ȯ·t + ö·t²/2`:
//!
//! ```text
//!   TLC = 2·d / (ȯ + √(ȯ² + 2·ö·d))      (0 when the edge is already over the line)
//! ```
//!
//! and there is none when the vehicle is slowing so that it stops short of the line
//! (`ȯ² + 2·ö·d < 0`): that is how a lane change ends, easing into the new lane's centre, and
//! a constant-speed TLC would raise a false alarm there. Only a deceleration (`ö` away from the
//! line) enters the formula; an acceleration towards it is taken as zero. Extrapolating a
//! twice-differentiated offset forward a whole second amplifies its noise and misses the
//! driver's next correction: measured on the synthetic `straight` clip, the full second-order
//! TLC fell to 1.37 s (constant speed: 1.65 s), and on `lane-change` it raised a false left
//! warning as the car swung back after settling. Left likewise. Only the side the vehicle
//! moves towards counts: a car straddling a line and moving back into its lane is not departing.
//!
//! The warning turns on when `TLC < warn_tlc_s`, and off only when `TLC > clear_tlc_s` (or the
//! vehicle stops moving towards that line) *and* it has been on for `min_hold_s`: two thresholds
//! stop it flickering at the boundary, the hold time keeps a brief warning visible long enough to
//! be seen. It only runs while the track is trusted (confidence at least `min_confidence`, a
//! measurement accepted within `max_since_accepted_s`); any other frame clears it at once. A lane-change relabelling (the offset jumps by a lane width)
//! restarts the window instead of reading the jump as a lateral speed.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::range::{Expected, RangeError, Section};

/// Which line the vehicle is about to cross.
pub use crate::track::Side;

/// The `[departure]` section of the config file. Ranges in [`DepartureConfig::validate`] and
/// `docs/config.md`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepartureConfig {
    /// Compute and show the warning. Default `true`.
    pub enabled: bool,
    /// Vehicle width, m, centred on the camera. Default `1.8` (a mid-size car).
    pub vehicle_width_m: f64,
    /// Warn when the time to line crossing falls below this, s. Default `1.0`.
    pub warn_tlc_s: f64,
    /// Clear the warning only when the time to line crossing rises above this, s. Default `1.5`.
    pub clear_tlc_s: f64,
    /// Keep a warning on for at least this long, s. Default `0.5`.
    pub min_hold_s: f64,
    /// The lateral rate and acceleration come from a parabola fitted to this much of the recent
    /// offset, s. Default `0.5`: long enough to average out frame-to-frame jitter, short enough
    /// that the warning lags the motion by about a quarter of it.
    pub fit_window_s: f64,
    /// Lateral speeds below this are not a departure (riding close to a line is not crossing
    /// it), m/s. Default `0.1`.
    pub min_rate_mps: f64,
    /// Warn only while the track's confidence is at least this. Default `0.7`.
    pub min_confidence: f64,
    /// Warn only while the tracker accepted a measurement at most this long ago, s. Default
    /// `0.5`: a warning must rest on what the camera sees, not on a prediction.
    pub max_since_accepted_s: f64,
}

impl Default for DepartureConfig {
    fn default() -> Self {
        DepartureConfig {
            enabled: true,
            vehicle_width_m: 1.8,
            warn_tlc_s: 1.0,
            clear_tlc_s: 1.5,
            min_hold_s: 0.5,
            fit_window_s: 0.5,
            min_rate_mps: 0.1,
            min_confidence: 0.7,
            max_since_accepted_s: 0.5,
        }
    }
}

impl DepartureConfig {
    /// # Errors
    /// [`RangeError`] naming `[departure]`, the first key out of its range, the value and the
    /// range.
    pub fn validate(&self) -> Result<(), RangeError> {
        let d = Section("departure");
        let checks: [(&'static str, f64, f64, f64); 8] = [
            ("vehicle_width_m", self.vehicle_width_m, 0.5, 4.0),
            ("warn_tlc_s", self.warn_tlc_s, 0.05, 10.0),
            ("clear_tlc_s", self.clear_tlc_s, 0.05, 20.0),
            ("min_hold_s", self.min_hold_s, 0.0, 10.0),
            ("fit_window_s", self.fit_window_s, 0.1, 5.0),
            ("min_rate_mps", self.min_rate_mps, 0.0, 5.0),
            ("min_confidence", self.min_confidence, 0.0, 1.0),
            ("max_since_accepted_s", self.max_since_accepted_s, 0.0, 60.0),
        ];
        for (key, value, min, max) in checks {
            d.check(key, value, Expected::closed(min, max))?;
        }
        // A clear threshold below the warn threshold would clear the warning the moment it is
        // raised.
        d.check(
            "clear_tlc_s",
            self.clear_tlc_s,
            Expected::closed(self.warn_tlc_s, 20.0).low_from("warn_tlc_s"),
        )?;
        Ok(())
    }
}

/// One frame's lane position, as the tracker estimated it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LanePosition {
    pub pts_s: f64,
    /// The track may warn ([`DepartureMonitor::trusts`]): its offset means something.
    pub trusted: bool,
    /// Vehicle offset from the lane centre, m, positive = right.
    pub offset_m: Option<f64>,
    pub lane_width_m: Option<f64>,
    /// The tracker moved onto a neighbouring lane this frame (the offset jumped by a width).
    pub relabelled: bool,
}

/// What the monitor says about one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DepartureStatus {
    /// The warning, after hysteresis.
    pub warning: Option<Side>,
    /// Time to crossing the line the vehicle moves towards, s; `None` when it is not moving
    /// towards either (slower than `min_rate_mps`) or the track is not trusted.
    pub tlc_s: Option<f64>,
    /// Lateral rate, m/s, positive = moving right (`None` until two frames are in the window).
    pub rate_mps: Option<f64>,
    /// Lateral acceleration, m/s², positive = to the right.
    pub accel_mps2: Option<f64>,
}

/// Offsets kept for the fit at most; at very high frame rates the window holds fewer seconds.
const MAX_WINDOW_FRAMES: usize = 256;

/// Frame-to-frame state of the warning; feed it every frame in order.
#[derive(Clone, Debug)]
pub struct DepartureMonitor {
    config: DepartureConfig,
    /// Recent trusted `(pts_s, offset_m)`, oldest first, spanning at most `fit_window_s`.
    window: VecDeque<(f64, f64)>,
    /// The warning on now and when it came on.
    on: Option<(Side, f64)>,
}

impl DepartureMonitor {
    pub fn new(config: DepartureConfig) -> Self {
        DepartureMonitor {
            config,
            window: VecDeque::with_capacity(MAX_WINDOW_FRAMES),
            on: None,
        }
    }

    /// Advance by one frame.
    /// Whether a track this confident, whose last accepted measurement is `since_accepted_s`
    /// old (`None`: never), may raise or hold a warning.
    pub fn trusts(&self, confidence: f64, since_accepted_s: Option<f64>) -> bool {
        confidence >= self.config.min_confidence
            && since_accepted_s.is_some_and(|s| s <= self.config.max_since_accepted_s)
    }

    pub fn step(&mut self, p: &LanePosition) -> DepartureStatus {
        let c = self.config;
        let (Some(offset), Some(width), true, true) =
            (p.offset_m, p.lane_width_m, p.trusted, c.enabled)
        else {
            self.window.clear();
            self.on = None;
            return DepartureStatus::default();
        };
        // A relabelling, or any jump by more than half a lane, is a change of reference, not
        // motion: start the window again from here.
        let jumped = self
            .window
            .back()
            .is_some_and(|&(_, o)| (offset - o).abs() > width / 2.0);
        if p.relabelled || jumped {
            self.window.clear();
        }
        // Timestamps must increase for the fit; a repeated one replaces its frame.
        while self.window.back().is_some_and(|&(t, _)| t >= p.pts_s) {
            self.window.pop_back();
        }
        self.window.push_back((p.pts_s, offset));
        while self.window.len() > MAX_WINDOW_FRAMES
            || self
                .window
                .front()
                .is_some_and(|&(t, _)| p.pts_s - t > c.fit_window_s)
        {
            self.window.pop_front();
        }
        let (rate, accel) = match derivatives(&self.window) {
            Some((r, a)) => (Some(r), Some(a)),
            None => (None, None),
        };

        let margin = (width - c.vehicle_width_m) / 2.0;
        // Only a deceleration is used (see the module doc): `min(ö, 0)` towards the line.
        let towards = rate.zip(accel).and_then(|(r, a)| {
            if r > c.min_rate_mps {
                tlc(margin - offset, r, a.min(0.0)).map(|t| (Side::Right, t))
            } else if r < -c.min_rate_mps {
                tlc(margin + offset, -r, (-a).min(0.0)).map(|t| (Side::Left, t))
            } else {
                None
            }
        });
        self.on = latch(self.on, towards, p.pts_s, &c);
        DepartureStatus {
            warning: self.on.map(|(s, _)| s),
            tlc_s: towards.map(|(_, t)| t),
            rate_mps: rate,
            accel_mps2: accel,
        }
    }
}

/// Time to cover `d` metres starting at speed `v > 0` towards the line with acceleration `a`
/// (towards the line positive); `None` when the vehicle stops short of it. The form
/// `2d / (v + √(v² + 2ad))` is the quadratic's root without dividing by `a`, so it holds for
/// `a = 0` too.
fn tlc(d: f64, v: f64, a: f64) -> Option<f64> {
    if d <= 0.0 {
        return Some(0.0);
    }
    let disc = v * v + 2.0 * a * d;
    (disc >= 0.0).then(|| 2.0 * d / (v + disc.sqrt()))
}

/// Rate and acceleration at the newest sample of a least-squares parabola through `w`
/// (`None` for fewer than two samples; with two, a straight line and no acceleration).
fn derivatives(w: &VecDeque<(f64, f64)>) -> Option<(f64, f64)> {
    let &(t_end, _) = w.back()?;
    if w.len() < 2 {
        return None;
    }
    // Times relative to the newest sample keep the normal equations well conditioned, and make
    // the rate at the newest sample simply the linear coefficient.
    let (mut s1, mut s2, mut s3, mut s4) = (0.0, 0.0, 0.0, 0.0);
    let (mut y0, mut y1, mut y2) = (0.0, 0.0, 0.0);
    let n = w.len() as f64;
    for &(t, o) in w {
        let x = t - t_end;
        s1 += x;
        s2 += x * x;
        s3 += x * x * x;
        s4 += x * x * x * x;
        y0 += o;
        y1 += o * x;
        y2 += o * x * x;
    }
    if w.len() == 2 {
        let det = n * s2 - s1 * s1;
        return (det.abs() > 1e-18).then(|| ((n * y1 - s1 * y0) / det, 0.0));
    }
    // o ≈ c0 + c1·x + c2·x², so rate = c1 and acceleration = 2·c2 at x = 0.
    let m = nalgebra::Matrix3::new(
        n, s1, s2, //
        s1, s2, s3, //
        s2, s3, s4,
    );
    let c = m.lu().solve(&nalgebra::Vector3::new(y0, y1, y2))?;
    Some((c[1], 2.0 * c[2]))
}

/// The hysteresis: the warning on after this frame, from the one before (`on`: side and since
/// when), the line the vehicle moves towards with its TLC, and the time now.
fn latch(
    on: Option<(Side, f64)>,
    towards: Option<(Side, f64)>,
    now: f64,
    c: &DepartureConfig,
) -> Option<(Side, f64)> {
    match (on, towards) {
        // Raise, or move to the other side at once: the newest danger is the one to show.
        (on, Some((side, tlc))) if tlc < c.warn_tlc_s && on.is_none_or(|(s, _)| s != side) => {
            Some((side, now))
        }
        (Some((side, since)), t) => {
            let still = matches!(t, Some((s, tlc)) if s == side && tlc <= c.clear_tlc_s);
            let held = now - since < c.min_hold_s;
            (still || held).then_some((side, since))
        }
        (None, _) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FPS: f64 = 30.0;

    /// Run the monitor over offsets sampled at 30 fps from `offset(t)`.
    fn run(
        config: DepartureConfig,
        secs: f64,
        offset: impl Fn(f64) -> f64,
    ) -> Vec<DepartureStatus> {
        let mut m = DepartureMonitor::new(config);
        (0..(secs * FPS) as usize)
            .map(|i| {
                let t = i as f64 / FPS;
                m.step(&LanePosition {
                    pts_s: t,
                    trusted: true,
                    offset_m: Some(offset(t)),
                    lane_width_m: Some(3.7),
                    relabelled: false,
                })
            })
            .collect()
    }

    fn first_warning(s: &[DepartureStatus]) -> Option<(usize, Side)> {
        s.iter()
            .enumerate()
            .find_map(|(i, d)| d.warning.map(|w| (i, w)))
    }

    #[test]
    fn steady_drift_warns_at_the_threshold_on_the_right_side() {
        // 0.5 m/s to the right from the centre: the edge (0.95 m away) is reached at 1.9 s, so
        // TLC = 1 s at 0.9 s (the fit of a straight line is exact from the second frame).
        let s = run(DepartureConfig::default(), 3.0, |t| 0.5 * t);
        let (i, side) = first_warning(&s).unwrap();
        assert_eq!(side, Side::Right);
        let t = i as f64 / FPS;
        assert!((0.85..1.2).contains(&t), "warned at {t} s");
        let tlc = s[i].tlc_s.unwrap();
        assert!(tlc < 1.0 && tlc > 0.8, "tlc {tlc}");
        // Moving left mirrors it.
        let s = run(DepartureConfig::default(), 3.0, |t| -0.5 * t);
        assert_eq!(first_warning(&s).unwrap().1, Side::Left);
    }

    #[test]
    fn centred_or_slow_driving_never_warns() {
        assert!(first_warning(&run(DepartureConfig::default(), 10.0, |_| 0.0)).is_none());
        // Close to the right line (0.9 of the 0.95 m margin) but creeping at 0.05 m/s.
        let s = run(DepartureConfig::default(), 1.0, |t| 0.9 + 0.05 * t);
        assert!(first_warning(&s).is_none());
        // Weaving ±0.2 m every 8 s: at most 0.16 m/s, TLC never near 1 s.
        let s = run(DepartureConfig::default(), 20.0, |t| {
            0.2 * (std::f64::consts::TAU * t / 8.0).sin()
        });
        assert!(first_warning(&s).is_none());
    }

    #[test]
    fn parabola_fit_gives_rate_and_acceleration_at_the_newest_frame() {
        // o = 0.3 + 0.5·t + 0.2·t²: at t = 1, rate 0.9 m/s and acceleration 0.4 m/s².
        let w: VecDeque<(f64, f64)> = (0..=15)
            .map(|i| {
                let t = 0.5 + i as f64 / 30.0;
                (t, 0.3 + 0.5 * t + 0.2 * t * t)
            })
            .collect();
        let (r, a) = derivatives(&w).unwrap();
        assert!((r - 0.9).abs() < 1e-9 && (a - 0.4).abs() < 1e-9, "{r} {a}");
        assert_eq!(derivatives(&VecDeque::from([(0.0, 1.0)])), None);
        assert_eq!(tlc(1.0, 1.0, 0.0), Some(1.0));
        assert_eq!(tlc(-0.1, 1.0, 0.0), Some(0.0));
        // 2 m at 1 m/s accelerating at 1 m/s²: t²/2 + t = 2.
        assert!((tlc(2.0, 1.0, 1.0).unwrap() - (5f64.sqrt() - 1.0)).abs() < 1e-12);
        // Decelerating at 0.5 m/s² from 1 m/s stops after 1 m, short of a line 1.5 m away.
        assert_eq!(tlc(1.5, 1.0, -0.5), None);
    }

    #[test]
    fn easing_to_a_stop_short_of_the_line_does_not_warn() {
        // The end of a lane change: moving right at 1 m/s at t = 0, slowing evenly to stop at
        // 0.75 m at t = 1.5 s, 0.2 m short of the edge's 0.95 m. Constant speed would give a TLC
        // of 0.95 s at t = 0 and warn; the vehicle never crosses.
        let o = |t: f64| {
            let u = (1.0 - t / 1.5).max(0.0);
            0.75 - 0.75 * u * u
        };
        assert!(tlc(0.95 - o(0.0), 1.0, 0.0).unwrap() < 1.0);
        let s = run(DepartureConfig::default(), 3.0, |t| o(t - 1.0));
        assert!(first_warning(&s).is_none(), "{:?}", first_warning(&s));
    }

    /// The warning after each `(time, TLC towards the right)` in turn.
    fn latched(c: &DepartureConfig, tlcs: &[(f64, Option<f64>)]) -> Vec<bool> {
        let mut on = None;
        tlcs.iter()
            .map(|&(t, tlc)| {
                on = latch(on, tlc.map(|v| (Side::Right, v)), t, c);
                on.is_some()
            })
            .collect()
    }

    #[test]
    fn hysteresis_holds_the_warning_between_the_thresholds() {
        let c = DepartureConfig {
            min_hold_s: 0.0,
            ..DepartureConfig::default()
        };
        // TLC 2.0 → 0.9 (below warn 1.0: on) → 1.2 and 1.4 (between the thresholds: stays on)
        // → 1.6 (above clear 1.5: off) → 1.2 (not below warn: stays off).
        let seq = [
            (0.0, Some(2.0)),
            (0.1, Some(0.9)),
            (0.2, Some(1.2)),
            (0.3, Some(1.4)),
            (0.4, Some(1.6)),
            (0.5, Some(1.2)),
        ];
        assert_eq!(latched(&c, &seq), [false, true, true, true, false, false]);
        // One threshold (clear = warn) would have flickered off at 1.2.
        let single = DepartureConfig {
            clear_tlc_s: c.warn_tlc_s,
            ..c
        };
        assert_eq!(
            latched(&single, &seq),
            [false, true, false, false, false, false]
        );
        // Moving away from the line (no TLC) clears it too.
        assert_eq!(latched(&c, &[(0.0, Some(0.5)), (0.1, None)]), [true, false]);
    }

    #[test]
    fn minimum_hold_keeps_a_brief_warning_visible() {
        let c = DepartureConfig::default(); // min_hold_s 0.5
        let seq = [
            (0.0, Some(0.9)),
            (0.2, None),
            (0.45, Some(3.0)),
            (0.55, Some(3.0)),
        ];
        assert_eq!(latched(&c, &seq), [true, true, true, false]);
    }

    #[test]
    fn untrusted_track_or_lane_change_resets() {
        let mut m = DepartureMonitor::new(DepartureConfig::default());
        let pos = |t: f64, o: f64, trusted, relabelled| LanePosition {
            pts_s: t,
            trusted,
            offset_m: Some(o),
            lane_width_m: Some(3.7),
            relabelled,
        };
        for i in 0..30 {
            let t = i as f64 / FPS;
            m.step(&pos(t, 0.3 + 1.0 * t, true, false));
        }
        assert_eq!(
            m.step(&pos(1.0, 1.3, true, false)).warning,
            Some(Side::Right)
        );
        // The tracker moves onto the right-hand lane: the offset jumps from +1.35 to −2.35 but
        // the vehicle keeps moving right (towards its new lane's centre): no left warning and no
        // absurd rate from the jump.
        let s = m.step(&pos(1.05, -2.35, true, true));
        assert_ne!(s.warning, Some(Side::Left));
        assert!(s.rate_mps.is_none());
        for i in 1..10 {
            let t = 1.05 + i as f64 / FPS;
            let s = m.step(&pos(t, -2.35 + 1.0 * (t - 1.05), true, false));
            assert_ne!(s.warning, Some(Side::Left), "at {t}");
        }
        // A lost track says nothing.
        let s = m.step(&pos(1.5, 0.9, false, false));
        assert_eq!(s, DepartureStatus::default());
    }

    #[test]
    fn every_key_is_documented_in_config_md() {
        let doc = include_str!("../../../docs/config.md");
        let keys = toml::Table::try_from(DepartureConfig::default()).unwrap();
        for key in keys.keys() {
            let row = format!("| `[departure]` | `{key}` |");
            assert!(doc.contains(&row), "docs/config.md lacks {row}");
        }
    }

    #[test]
    fn config_ranges_are_checked() {
        DepartureConfig::default().validate().unwrap();
        let c = DepartureConfig {
            warn_tlc_s: 2.0,
            clear_tlc_s: 1.0,
            ..DepartureConfig::default()
        };
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "[departure] clear_tlc_s = 1 is out of range (expected warn_tlc_s (2) <= x <= 20)"
        );
        let c = DepartureConfig {
            vehicle_width_m: f64::NAN,
            ..DepartureConfig::default()
        };
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("[departure] vehicle_width_m = NaN"), "{e}");
    }
}
