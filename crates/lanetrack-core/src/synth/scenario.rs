//! Scenarios: the road, its markings and the vehicle's motion for each named test situation,
//! with the random parts (drift phases, shadow bands, dash phase) drawn from the seed.

use std::fmt;
use std::str::FromStr;

use super::albedo;
use super::error::SynthError;
use super::night::Night;
use super::noise::SplitMix64;
use super::road::Marking;
use super::road::{CentreLine, CurvatureProfile, Layout, LANE_WIDTH};
use super::view::VehiclePose;

/// A named test situation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scenario {
    /// Dead straight road.
    Straight,
    /// A left bend of radius 1 km, easing through a clothoid into a right bend of 1 km.
    Gentle,
    /// A straight approach, a 60 m clothoid, then a right bend of radius 150 m.
    Sharp,
    /// A 800 m right bend crossed by tree shadows.
    Shadows,
    /// Faded markings with missing flakes and broken stretches.
    Worn,
    /// Markings missing altogether for long stretches.
    Dropout,
    /// A change from lane 0 into lane 1 (to the right) on a straight road.
    LaneChange,
    /// No road at all: grey frames of temporal noise.
    Noise,
    /// A road blurred, flattened and noised until no marking is visible.
    Blur,
    /// A road at night, lit by the car's headlights and streetlights, with oncoming traffic.
    Night,
    /// A two-way road: the ego lane beside a double yellow centre line and an oncoming lane.
    DoubleYellow,
    /// Alternating bends of radius 60-200 m joined by clothoids.
    Curvy,
}

impl Scenario {
    pub const ALL: [Scenario; 12] = [
        Scenario::Straight,
        Scenario::Gentle,
        Scenario::Sharp,
        Scenario::Shadows,
        Scenario::Worn,
        Scenario::Dropout,
        Scenario::LaneChange,
        Scenario::Noise,
        Scenario::Blur,
        Scenario::Night,
        Scenario::DoubleYellow,
        Scenario::Curvy,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Scenario::Straight => "straight",
            Scenario::Gentle => "gentle",
            Scenario::Sharp => "sharp",
            Scenario::Shadows => "shadows",
            Scenario::Worn => "worn",
            Scenario::Dropout => "dropout",
            Scenario::LaneChange => "lane-change",
            Scenario::Noise => "noise",
            Scenario::Blur => "blur",
            Scenario::Night => "night",
            Scenario::DoubleYellow => "double-yellow",
            Scenario::Curvy => "curvy",
        }
    }
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Scenario {
    type Err = SynthError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Scenario::ALL
            .into_iter()
            .find(|sc| sc.name() == s)
            .ok_or_else(|| SynthError::UnknownScenario(s.to_string()))
    }
}

/// Shadow bands across the road. A point is shadowed when `s - slant * d` falls in a band, so
/// bands run obliquely like the shadows of roadside trees in a low sun.
#[derive(Clone, Debug, PartialEq)]
pub struct Shadows {
    pub slant: f64,
    /// Sorted, disjoint `[start, end)` intervals of `s - slant * d`.
    pub bands: Vec<(f64, f64)>,
    /// Fraction of light that is left in full shadow.
    pub darkness: f32,
}

/// How the vehicle moves: constant speed along the road, lateral position as smooth sinusoidal
/// drift plus an optional lane change.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub speed_mps: f64,
    /// `(amplitude m, period s, phase rad)` terms of the lateral drift about the reference line
    /// (the centre of the lane the vehicle starts in).
    pub drift: Vec<(f64, f64, f64)>,
    /// `(start s, duration s, lateral shift m)`: a smoothstep in lateral position.
    pub lane_change: Option<(f64, f64, f64)>,
}

impl Motion {
    /// Lateral position (m, right positive) and its rate (m/s) at time `t`.
    pub fn lateral(&self, t: f64) -> (f64, f64) {
        let tau = std::f64::consts::TAU;
        let (mut d, mut rate) = (0.0, 0.0);
        for &(a, period, phase) in &self.drift {
            let w = tau / period;
            d += a * (w * t + phase).sin();
            rate += a * w * (w * t + phase).cos();
        }
        if let Some((t0, dur, shift)) = self.lane_change {
            let x = ((t - t0) / dur).clamp(0.0, 1.0);
            d += shift * x * x * (3.0 - 2.0 * x);
            if x > 0.0 && x < 1.0 {
                rate += shift * 6.0 * x * (1.0 - x) / dur;
            }
        }
        (d, rate)
    }
}

/// How the scene is lit and what the camera makes of it.
#[derive(Clone, Debug, PartialEq)]
pub enum Look {
    /// Daylight, as shaded.
    Day,
    /// Headlights, streetlights and oncoming traffic in the dark. A line is labelled in the
    /// truth only where it is lit well enough to be seen (see `albedo::night_paint_contrast`).
    Night(Night),
    /// No scene: mid-grey frames with temporal noise of `sigma` code values on every plane
    /// (ffmpeg's `noise=alls=S:allf=t` on grey, σ ≈ S / √3). Nothing is labelled.
    Noise { sigma: f32 },
    /// The daylight picture through a Gaussian blur of `sigma_px` pixels per 720 rows, luma
    /// contrast scaled by `contrast` about mid-grey, then noise of `noise_sigma` code values on
    /// every plane (ffmpeg's `gblur`, `eq=contrast` and `noise`). No marking is visible, so
    /// nothing is labelled.
    Blur {
        sigma_px: f64,
        contrast: f32,
        noise_sigma: f32,
    },
}

/// Everything about the scene that does not change from frame to frame.
#[derive(Clone, Debug)]
pub struct World {
    pub scenario: Scenario,
    pub centre: CentreLine,
    pub layout: Layout,
    pub motion: Motion,
    pub shadows: Option<Shadows>,
    /// Worn paint: strength of the surviving paint (1 = fresh).
    pub worn: Option<f32>,
    pub look: Look,
    /// Seed for the texture noise (asphalt grain, grass, paint flakes, treeline).
    pub texture_seed: u64,
}

/// How far beyond the last vehicle station the road is tabulated: the truth looks 250 m ahead
/// and the renderer sees to the horizon, where everything past ~400 m is haze anyway.
const LOOK_AHEAD_M: f64 = 600.0;

impl World {
    /// Build the scenario's world for a video of `duration_s` seconds.
    // Over 120 lines: each scenario's road, markings and looks are set in one match, so what a
    // scenario is reads in one place, from the one random generator the seed starts.
    pub fn new(scenario: Scenario, seed: u64, duration_s: f64) -> World {
        let mut rng = SplitMix64::new(seed ^ 0x5EED_0F1A_4E00);
        let texture_seed = rng.next_u64();
        let mut layout = Layout::two_lanes(rng.range(0.0, 12.0));
        let drift = vec![
            (
                rng.range(0.15, 0.3),
                rng.range(6.0, 9.0),
                rng.range(0.0, 6.3),
            ),
            (
                rng.range(0.04, 0.1),
                rng.range(2.5, 3.5),
                rng.range(0.0, 6.3),
            ),
        ];
        let mut motion = Motion {
            speed_mps: 25.0,
            drift,
            lane_change: None,
        };
        let mut shadows = None;
        let mut worn = None;
        let mut look = Look::Day;
        let profile = match scenario {
            Scenario::Straight => CurvatureProfile::constant(0.0),
            Scenario::Gentle => {
                CurvatureProfile::new(vec![(150.0, -1.0 / 1000.0), (250.0, 1.0 / 1000.0)])
            }
            Scenario::Sharp => {
                motion.speed_mps = 14.0;
                CurvatureProfile::new(vec![(20.0, 0.0), (80.0, 1.0 / 150.0)])
            }
            Scenario::Shadows => {
                motion.speed_mps = 20.0;
                let slant = rng.range(-0.6, 0.6);
                let mut bands = Vec::new();
                let mut u = -60.0;
                let end = motion.speed_mps * duration_s + LOOK_AHEAD_M;
                while u < end {
                    u += rng.range(4.0, 25.0);
                    let w = rng.range(1.5, 9.0);
                    bands.push((u, u + w));
                    u += w;
                }
                shadows = Some(Shadows {
                    slant,
                    bands,
                    darkness: 0.45,
                });
                CurvatureProfile::constant(1.0 / 800.0)
            }
            Scenario::Worn => {
                motion.speed_mps = 22.0;
                worn = Some(0.55);
                CurvatureProfile::constant(1.0 / 2000.0)
            }
            Scenario::Dropout => {
                // Long enough (140 m) that for a few seconds no ego marking is in view at all
                // (the lines are visible from ~5 m to ~80 m ahead); later a right-only gap.
                for m in &mut layout.markings {
                    m.dropouts.push((60.0, 200.0));
                }
                layout.markings[1].dropouts.push((260.0, 300.0));
                CurvatureProfile::constant(1.0 / 1500.0)
            }
            Scenario::LaneChange => {
                motion.lane_change = Some((2.0, 4.0, LANE_WIDTH));
                CurvatureProfile::constant(0.0)
            }
            Scenario::Noise => {
                // No road: the truth's lateral position is 0 by convention, so no drift.
                motion.drift.clear();
                look = Look::Noise {
                    sigma: (rng.range(50.0, 70.0) / 3f64.sqrt()) as f32,
                };
                CurvatureProfile::constant(0.0)
            }
            Scenario::Blur => {
                look = Look::Blur {
                    sigma_px: rng.range(30.0, 40.0),
                    contrast: rng.range(0.45, 0.55) as f32,
                    noise_sigma: (rng.range(35.0, 45.0) / 3f64.sqrt()) as f32,
                };
                CurvatureProfile::constant(signed(&mut rng) / rng.range(500.0, 2000.0))
            }
            Scenario::Night => {
                motion.speed_mps = 20.0;
                // The lights need the tabulated road: set after the match.
                CurvatureProfile::constant(signed(&mut rng) / rng.range(600.0, 1500.0))
            }
            Scenario::DoubleYellow => {
                motion.speed_mps = 22.0;
                layout = Layout::two_way(
                    rng.range(3.3, 3.7),
                    rng.range(0.10, 0.15),
                    rng.range(0.10, 0.20),
                );
                // A straight, then a clothoid into a moderate bend either way.
                let s0 = rng.range(20.0, 60.0);
                let k = signed(&mut rng) / rng.range(300.0, 800.0);
                CurvatureProfile::new(vec![(s0, 0.0), (s0 + 60.0, k)])
            }
            Scenario::Curvy => {
                motion.speed_mps = 14.0;
                let end = motion.speed_mps * duration_s + LOOK_AHEAD_M;
                curvy_profile(&mut rng, end)
            }
        };
        let s_max = motion.speed_mps * duration_s + LOOK_AHEAD_M;
        let centre = CentreLine::new(profile, -50.0, s_max);
        if scenario == Scenario::Night {
            look = Look::Night(Night::new(
                &mut rng,
                &centre,
                &layout,
                motion.speed_mps,
                duration_s,
            ));
        }
        World {
            scenario,
            centre,
            layout,
            motion,
            shadows,
            worn,
            look,
            texture_seed,
        }
    }

    /// Whether marking `m` can be seen at station `s` from vehicle state `veh`, beyond being
    /// painted there: always by day, never through noise or blur, where the headlights or a
    /// streetlamp light it enough at night.
    pub fn marking_lit(&self, veh: &VehicleState, m: &Marking, s: f64) -> bool {
        match &self.look {
            Look::Day => true,
            Look::Noise { .. } | Look::Blur { .. } => false,
            Look::Night(night) => {
                let (e, n) = self.centre.world(s, m.d);
                let (x, z) = veh.pose.local(e, n);
                albedo::night_paint_contrast(night, m, x, z, e, n, s) >= VISIBLE_CONTRAST
            }
        }
    }

    /// The vehicle at time `t`: station, lateral position, heading relative to the road
    /// (rad, positive = pointing right of the direction of travel) and world pose.
    pub fn vehicle(&self, t: f64) -> VehicleState {
        let s = self.motion.speed_mps * t;
        let (d, rate) = self.motion.lateral(t);
        let heading = rate.atan2(self.motion.speed_mps);
        let p = self.centre.pose(s);
        let (e, n) = self.centre.world(s, d);
        VehicleState {
            s,
            d,
            heading_rad: heading,
            pose: VehiclePose {
                e,
                n,
                theta: p.theta() - heading,
            },
        }
    }
}

/// Luma contrast (0..1) between paint and asphalt above which a lit line counts as visible:
/// 8 code values in limited range, five times the sensor grain.
pub const VISIBLE_CONTRAST: f32 = 8.0 / 219.0;

/// +1 or −1, evenly.
fn signed(rng: &mut SplitMix64) -> f64 {
    if rng.next_f64() < 0.5 {
        -1.0
    } else {
        1.0
    }
}

/// Alternating bends for `curvy`: a short straight, then bends of radius 60-200 m, each held
/// for 10-50 m and reached through a 15-35 m clothoid from the previous bend (through
/// curvature 0: an S-bend), until station `end`.
fn curvy_profile(rng: &mut SplitMix64, end: f64) -> CurvatureProfile {
    let mut s = rng.range(5.0, 20.0);
    let mut knots = vec![(s, 0.0)];
    let mut sign = signed(rng);
    while s < end {
        let k = sign / rng.range(60.0, 200.0);
        s += rng.range(15.0, 35.0);
        knots.push((s, k));
        s += rng.range(10.0, 50.0);
        knots.push((s, k));
        sign = -sign;
    }
    CurvatureProfile::new(knots)
}

/// Where the vehicle is at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleState {
    pub s: f64,
    pub d: f64,
    pub heading_rad: f64,
    pub pose: VehiclePose,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario_names_round_trip() {
        for sc in Scenario::ALL {
            assert_eq!(sc.name().parse::<Scenario>().unwrap(), sc);
        }
        let err = "twisty".parse::<Scenario>().unwrap_err().to_string();
        assert!(
            err.contains("twisty") && err.contains("lane-change"),
            "{err}"
        );
    }

    #[test]
    fn lateral_rate_is_the_derivative_of_position() {
        let w = World::new(Scenario::LaneChange, 3, 10.0);
        for t in [0.5, 2.7, 4.0, 5.9, 8.0] {
            let (d0, _) = w.motion.lateral(t - 1e-5);
            let (d1, _) = w.motion.lateral(t + 1e-5);
            let (_, rate) = w.motion.lateral(t);
            assert!(((d1 - d0) / 2e-5 - rate).abs() < 1e-4, "t {t}");
        }
    }

    #[test]
    fn drift_stays_inside_the_lane() {
        let w = World::new(Scenario::Straight, 11, 60.0);
        for i in 0..600 {
            let v = w.vehicle(i as f64 * 0.1);
            assert!(v.d.abs() < 0.5 && v.heading_rad.abs() < 0.02, "{v:?}");
        }
    }
}
