//! Road geometry in the road frame: a centre line whose curvature is piecewise linear in arc
//! length (a chain of clothoids), the painted lines beside it, and lookups from world points to
//! road coordinates `(s, d)`.
//!
//! Conventions used throughout `synth`:
//! - World: a flat plane with axes `(e, n)`; heading `theta` is the angle of the direction of
//!   travel from `e` towards `n`.
//! - Road frame: station `s` (metres along the reference line) and lateral `d` (metres, positive
//!   to the **right** of the direction of travel). The reference line is the centre of the lane
//!   the vehicle starts in (lane 0 of the one-way layout, the ego lane of the two-way one).
//! - Curvature `kappa` is positive when the road bends **right** (so `theta` decreases with `s`),
//!   matching the right-positive lateral axis and the truth's signed radius.

/// Curvature as a function of station: linear between knots, constant outside them.
#[derive(Clone, Debug, PartialEq)]
pub struct CurvatureProfile {
    /// `(s, kappa)` with strictly increasing `s`; at least one knot.
    knots: Vec<(f64, f64)>,
}

impl CurvatureProfile {
    /// A profile through the knots. Knots must be sorted by station (scenario tables are
    /// literals, so a violation is a programming error and panics in debug builds).
    pub fn new(knots: Vec<(f64, f64)>) -> Self {
        debug_assert!(!knots.is_empty());
        debug_assert!(knots.windows(2).all(|w| w[0].0 < w[1].0));
        CurvatureProfile { knots }
    }

    pub fn constant(kappa: f64) -> Self {
        CurvatureProfile::new(vec![(0.0, kappa)])
    }

    pub fn kappa(&self, s: f64) -> f64 {
        let k = &self.knots;
        if s <= k[0].0 {
            return k[0].1;
        }
        for w in k.windows(2) {
            let ((s0, k0), (s1, k1)) = (w[0], w[1]);
            if s <= s1 {
                return k0 + (k1 - k0) * (s - s0) / (s1 - s0);
            }
        }
        k[k.len() - 1].1
    }
}

/// Station spacing of the tabulated centre line. Linear interpolation between samples is off by
/// the chord sagitta `ds^2 / (8 R)`: 0.2 mm at R = 150 m, far below a pixel.
const TABLE_DS: f64 = 0.5;
/// Integration sub-steps per table step (midpoint rule on the heading).
const SUBSTEPS: usize = 8;

/// The centre line tabulated every 0.5 m over a station range.
#[derive(Clone, Debug)]
pub struct CentreLine {
    s0: f64,
    /// Per sample: position `(e, n)` and unit tangent `(te, tn)`.
    samples: Vec<[f64; 4]>,
    profile: CurvatureProfile,
}

/// A point on the centre line with its frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose2 {
    pub e: f64,
    pub n: f64,
    /// Unit tangent (direction of travel).
    pub te: f64,
    pub tn: f64,
}

impl Pose2 {
    /// Unit normal pointing right of the direction of travel.
    pub fn right(&self) -> (f64, f64) {
        (self.tn, -self.te)
    }

    pub fn theta(&self) -> f64 {
        self.tn.atan2(self.te)
    }
}

impl CentreLine {
    /// Integrate the profile from station `s_min` (at the origin, heading along `e`) to `s_max`.
    pub fn new(profile: CurvatureProfile, s_min: f64, s_max: f64) -> Self {
        let n = ((s_max - s_min) / TABLE_DS).ceil() as usize + 2;
        let mut samples = Vec::with_capacity(n);
        let (mut e, mut nn, mut theta) = (0.0f64, 0.0f64, 0.0f64);
        let h = TABLE_DS / SUBSTEPS as f64;
        for i in 0..n {
            let s = s_min + i as f64 * TABLE_DS;
            samples.push([e, nn, theta.cos(), theta.sin()]);
            for j in 0..SUBSTEPS {
                let sa = s + j as f64 * h;
                // Heading at the sub-step midpoint: exact for the linear curvature inside a step
                // to second order, which is what keeps positions sub-millimetre over kilometres.
                let k_mid = profile.kappa(sa + 0.5 * h);
                let th_mid = theta - 0.5 * h * k_mid;
                e += h * th_mid.cos();
                nn += h * th_mid.sin();
                theta -= h * k_mid;
            }
        }
        CentreLine {
            s0: s_min,
            samples,
            profile,
        }
    }

    pub fn profile(&self) -> &CurvatureProfile {
        &self.profile
    }

    /// Station range covered by the table.
    pub fn range(&self) -> (f64, f64) {
        (
            self.s0,
            self.s0 + (self.samples.len() - 1) as f64 * TABLE_DS,
        )
    }

    /// Pose at station `s` (clamped to the table).
    pub fn pose(&self, s: f64) -> Pose2 {
        let g = ((s - self.s0) * (1.0 / TABLE_DS)).max(0.0);
        let i = (g as usize).min(self.samples.len() - 2);
        let t = (g - i as f64).min(1.0);
        let (a, b) = (&self.samples[i], &self.samples[i + 1]);
        let lerp = |k: usize| a[k] + (b[k] - a[k]) * t;
        Pose2 {
            e: lerp(0),
            n: lerp(1),
            te: lerp(2),
            tn: lerp(3),
        }
    }

    /// World position of road point `(s, d)`.
    pub fn world(&self, s: f64, d: f64) -> (f64, f64) {
        let p = self.pose(s);
        let (re, rn) = p.right();
        (p.e + d * re, p.n + d * rn)
    }

    /// Road coordinates `(s, d)` of a world point, by Newton-like projection onto the centre
    /// line starting from station `s_guess`. Converges in one or two steps when the guess is a
    /// neighbouring pixel's answer; the factor per step is about `kappa * d`.
    pub fn road_coords(&self, e: f64, n: f64, s_guess: f64) -> (f64, f64) {
        let (s, d, _) = self.road_coords_pose(e, n, s_guess, 1e-4);
        (s, d)
    }

    /// [`Self::road_coords`] plus the centre-line pose at the foot point (the renderer needs
    /// its axes, and looking it up again would cost as much as a projection step). Stops once
    /// a step is below `tol` metres: the error left after a step is about `kappa * d` times the
    /// step, so the renderer's 5 cm leaves millimetres along the road and far less across it.
    pub fn road_coords_pose(&self, e: f64, n: f64, s_guess: f64, tol: f64) -> (f64, f64, Pose2) {
        let (lo, hi) = self.range();
        let mut s = s_guess.clamp(lo, hi);
        let mut p = self.pose(s);
        for _ in 0..8 {
            let step = (e - p.e) * p.te + (n - p.n) * p.tn;
            s = (s + step).clamp(lo, hi);
            p = self.pose(s);
            if step.abs() < tol {
                break;
            }
        }
        let (re, rn) = p.right();
        (s, (e - p.e) * re + (n - p.n) * rn, p)
    }
}

/// What a painted line looks like.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Paint {
    SolidYellow,
    SolidWhite,
    /// White dashes of [`DASH_LEN`] with gaps of [`GAP_LEN`].
    DashedWhite,
}

/// Dash and gap lengths of broken lines (US practice: 10 ft dashes, 30 ft gaps).
pub const DASH_LEN: f64 = 3.0;
pub const GAP_LEN: f64 = 9.0;
/// Width of a painted line unless the layout says otherwise.
pub const LINE_WIDTH: f64 = 0.15;
/// Width of every lane.
pub const LANE_WIDTH: f64 = 3.7;

/// One painted lane boundary.
#[derive(Clone, Debug, PartialEq)]
pub struct Marking {
    /// Lateral position of the line's centre (of a double line: of the stripe on the ego side,
    /// the one that bounds the lane to its right).
    pub d: f64,
    pub paint: Paint,
    /// Width of the painted stripe (each stripe of a double line).
    pub width: f64,
    /// A double line: a second stripe of the same paint and width whose centre is this far
    /// (signed, m) from `d`. It is drawn but is not a lane boundary of its own, so the lane
    /// between the two stripes does not exist for `Layout::lane_at`.
    pub twin: Option<f64>,
    /// Station of the start of a dash (dashed lines only).
    pub dash_phase: f64,
    /// Stations `[start, end)` where this line is not painted at all.
    pub dropouts: Vec<(f64, f64)>,
}

impl Marking {
    /// Whether the boundary is painted around station `s`, counting dash gaps as painted: a
    /// broken line is still a visible lane boundary (TuSimple labels run through the gaps).
    pub fn present(&self, s: f64) -> bool {
        !self.dropouts.iter().any(|&(a, b)| s >= a && s < b)
    }

    /// Painted length of `[-inf, s)` up to a constant, along the line: the integral of the dash
    /// indicator, so a box filter over `[s0, s1]` covers `(F(s1) - F(s0)) / (s1 - s0)`.
    pub fn dash_integral(&self, s: f64) -> f64 {
        match self.paint {
            Paint::DashedWhite => {
                let period = DASH_LEN + GAP_LEN;
                let x = s - self.dash_phase;
                let k = (x / period).floor();
                k * DASH_LEN + (x - k * period).min(DASH_LEN)
            }
            _ => s,
        }
    }
}

/// The cross-section: lane boundaries from left to right and the paved extent.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Sorted by `d`; lane `i` lies between `markings[i]` and `markings[i + 1]`.
    pub markings: Vec<Marking>,
    /// Asphalt extends over `[paved.0, paved.1]`; grass beyond.
    pub paved: (f64, f64),
}

impl Layout {
    /// Two lanes of one carriageway: solid yellow on the left of lane 0, dashed white between
    /// lanes 0 and 1, solid white at the right edge of lane 1 (the Udacity project's layout).
    pub fn two_lanes(dash_phase: f64) -> Self {
        let half = LANE_WIDTH / 2.0;
        let m = |d, paint| Marking {
            d,
            paint,
            width: LINE_WIDTH,
            twin: None,
            dash_phase,
            dropouts: Vec::new(),
        };
        Layout {
            markings: vec![
                m(-half, Paint::SolidYellow),
                m(half, Paint::DashedWhite),
                m(half + LANE_WIDTH, Paint::SolidWhite),
            ],
            paved: (-half - 0.8, half + LANE_WIDTH + 1.0),
        }
    }

    /// A two-way road: an oncoming lane on the left with its own white edge line, a double
    /// yellow centre line of two `stripe` m stripes `gap` m apart (edge to edge), the ego lane
    /// and a white edge line on its right, both lanes `lane` m wide between the lines' centres.
    /// The centre line is one marking whose `d` is its right-hand stripe (the ego lane's left
    /// boundary) with the left-hand stripe as its twin: lane 0 is the oncoming lane, lane 1
    /// the ego lane. The reference line `d = 0` is the ego lane's centre.
    pub fn two_way(lane: f64, stripe: f64, gap: f64) -> Self {
        let half = lane / 2.0;
        let m = |d, paint, twin| Marking {
            d,
            paint,
            width: stripe,
            twin,
            dash_phase: 0.0,
            dropouts: Vec::new(),
        };
        let twin = -(stripe + gap);
        Layout {
            markings: vec![
                m(-half + twin - lane, Paint::SolidWhite, None),
                m(-half, Paint::SolidYellow, Some(twin)),
                m(half, Paint::SolidWhite, None),
            ],
            paved: (-half + twin - lane - 0.6, half + 0.6),
        }
    }

    /// Index of the lane containing lateral position `d` (clamped to the outer lanes).
    pub fn lane_at(&self, d: f64) -> usize {
        let lanes = self.markings.len() - 1;
        (0..lanes)
            .find(|&i| d < self.markings[i + 1].d)
            .unwrap_or(lanes - 1)
    }

    pub fn lane_centre(&self, lane: usize) -> f64 {
        0.5 * (self.markings[lane].d + self.markings[lane + 1].d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_interpolates_and_holds_ends() {
        let p = CurvatureProfile::new(vec![(0.0, 0.0), (100.0, 0.01)]);
        assert_eq!(p.kappa(-5.0), 0.0);
        assert!((p.kappa(50.0) - 0.005).abs() < 1e-12);
        assert_eq!(p.kappa(500.0), 0.01);
    }

    #[test]
    fn constant_curvature_traces_a_circle() {
        let r = 150.0;
        let line = CentreLine::new(CurvatureProfile::constant(1.0 / r), 0.0, 400.0);
        // A right bend from the origin heading +e has its centre at (0, -r).
        for s in [10.0, 123.4, 399.0] {
            let p = line.pose(s);
            let dist = (p.e.powi(2) + (p.n + r).powi(2)).sqrt();
            assert!((dist - r).abs() < 1e-3, "s {s}: radius {dist}");
            assert!((p.theta() + s / r).abs() < 1e-6);
        }
    }

    #[test]
    fn road_coords_invert_world() {
        let line = CentreLine::new(
            CurvatureProfile::new(vec![(0.0, 0.0), (60.0, 1.0 / 150.0)]),
            -20.0,
            300.0,
        );
        for (s, d) in [(5.0, -1.85), (80.0, 1.85), (150.0, 12.0), (70.0, -30.0)] {
            let (e, n) = line.world(s, d);
            let (s2, d2) = line.road_coords(e, n, s - 3.0);
            assert!(
                (s2 - s).abs() < 1e-3 && (d2 - d).abs() < 1e-3,
                "{s},{d} -> {s2},{d2}"
            );
        }
    }

    #[test]
    fn dash_integral_counts_painted_length() {
        let m = Marking {
            d: 0.0,
            paint: Paint::DashedWhite,
            width: LINE_WIDTH,
            twin: None,
            dash_phase: 1.0,
            dropouts: vec![(100.0, 200.0)],
        };
        // One full period holds exactly one dash.
        assert!((m.dash_integral(13.0) - m.dash_integral(1.0) - DASH_LEN).abs() < 1e-12);
        // Inside a dash the integral grows 1:1, inside a gap it is flat.
        assert!((m.dash_integral(2.5) - m.dash_integral(1.5) - 1.0).abs() < 1e-12);
        assert!((m.dash_integral(9.0) - m.dash_integral(5.0)).abs() < 1e-12);
        assert!(m.present(99.0) && !m.present(150.0) && m.present(200.0));
    }

    #[test]
    fn lanes_are_found_by_lateral_position() {
        let l = Layout::two_lanes(0.0);
        assert_eq!(l.lane_at(0.3), 0);
        assert_eq!(l.lane_at(2.0), 1);
        assert_eq!(l.lane_at(-5.0), 0);
        assert!((l.lane_centre(1) - LANE_WIDTH).abs() < 1e-12);
    }
}
