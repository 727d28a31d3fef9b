//! Night: what lights the road (the car's own headlights, streetlights) and what shines into
//! the camera (oncoming headlamps and the streetlamps themselves, each with lens glare).
//!
//! Light is an irradiance multiplying the daylight albedos of `shade` (1 = the daylight the
//! day scenarios are shaded in). The headlights fall off with the square of the distance ahead
//! (softened near the car, where the beam meets the road) and across the beam; a streetlamp
//! lights a pool by the cosine law, `P · h³ / r³` for a lamp `h` high at distance `r`. Lights
//! seen by the camera are drawn in the picture as a sharp core with a wide glare halo; they
//! light nothing themselves (the oncoming headlamps point away from our road's surface).

use super::noise::SplitMix64;
use super::road::{CentreLine, Layout};
use super::view::{Projector, VehiclePose};

/// Linear-ish RGB, as in `shade`.
pub type Rgb = [f32; 3];

/// Light left when nothing shines on the road: sky glow.
const AMBIENT: Rgb = [0.010, 0.011, 0.016];
/// Colour of halogen headlights.
const HEADLAMP: Rgb = [1.0, 0.96, 0.86];
/// Distance (m) at which the headlight's inverse-square fall-off is softened: nearer than this
/// the beam is aimed down past the road, so the light there does not keep growing.
const BEAM_NEAR_M: f64 = 8.0;
/// Angular half-width (1 σ, rad) of the headlight beam across the road.
const BEAM_SPREAD_RAD: f64 = 0.45;
/// Streetlamps further along the road than this light a point by under 0.1 % of their pool's
/// centre: left out of the sum.
const LAMP_REACH_M: f64 = 70.0;
/// Height of an oncoming car's headlamps, and half the spacing between them.
const ONCOMING_LAMP_HEIGHT_M: f64 = 0.65;
const ONCOMING_LAMP_HALF_TRACK_M: f64 = 0.75;

/// One streetlamp on its pole.
#[derive(Clone, Debug, PartialEq)]
pub struct Lamp {
    /// Station along the road (lamps are sorted by it).
    pub s: f64,
    /// Lateral position (m, right positive) and world position of the pole's foot.
    pub d: f64,
    pub e: f64,
    pub n: f64,
    pub height_m: f64,
}

/// An oncoming car on the far carriageway, driving towards the camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Oncoming {
    /// Station at t = 0; it decreases at `speed_mps`.
    pub s0: f64,
    pub speed_mps: f64,
    /// Lateral position of the car's centre.
    pub d: f64,
}

/// Everything about the lighting of a night scenario, drawn from the seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Night {
    /// Headlight irradiance at `BEAM_NEAR_M` ahead is half of this.
    pub headlight: f32,
    pub lamps: Vec<Lamp>,
    /// Irradiance straight below a lamp, and its colour.
    pub lamp_power: f32,
    pub lamp_colour: Rgb,
    pub oncoming: Vec<Oncoming>,
}

impl Night {
    /// Streetlamps along the right verge from `s_min` to `s_max`, and oncoming cars that pass
    /// the camera during a drive of `duration_s` at `speed_mps`.
    pub fn new(
        rng: &mut SplitMix64,
        centre: &CentreLine,
        layout: &Layout,
        speed_mps: f64,
        duration_s: f64,
    ) -> Night {
        let (s_min, s_max) = centre.range();
        let headlight = rng.range(1.15, 1.45) as f32;
        let lamp_d = layout.paved.1 + rng.range(0.8, 1.5);
        let height_m = rng.range(7.5, 9.5);
        let spacing = rng.range(35.0, 55.0);
        let mut lamps = Vec::new();
        let mut s = s_min + rng.range(0.0, spacing);
        while s < s_max {
            let (e, n) = centre.world(s, lamp_d);
            lamps.push(Lamp {
                s,
                d: lamp_d,
                e,
                n,
                height_m,
            });
            // Poles are not surveyed to the centimetre.
            s += spacing * rng.range(0.9, 1.1);
        }
        let lamp_power = rng.range(0.25, 0.4) as f32;
        // Low-pressure sodium or white LED.
        let lamp_colour = if rng.next_f64() < 0.5 {
            [1.0, 0.70, 0.35]
        } else {
            [0.95, 0.97, 1.0]
        };
        // Beyond the left-most line, past a dark median.
        let car_d = layout.markings[0].d - rng.range(3.5, 6.0);
        let mut oncoming = Vec::new();
        let last = speed_mps * duration_s + 30.0 * duration_s + 300.0;
        let mut s0 = rng.range(40.0, 120.0);
        while s0 < last {
            oncoming.push(Oncoming {
                s0,
                speed_mps: rng.range(18.0, 28.0),
                d: car_d,
            });
            s0 += rng.range(70.0, 220.0);
        }
        Night {
            headlight,
            lamps,
            lamp_power,
            lamp_colour,
            oncoming,
        }
    }

    /// Irradiance (per channel) at the road point `(s, ·)` that lies `x` right and `z` ahead of
    /// the camera's ground point, world position `(e, n)`.
    pub fn irradiance(&self, x: f64, z: f64, e: f64, n: f64, s: f64) -> Rgb {
        let mut out = AMBIENT;
        if z > 0.0 {
            let fall = BEAM_NEAR_M * BEAM_NEAR_M / (z * z + BEAM_NEAR_M * BEAM_NEAR_M);
            let angle = x.atan2(z) / BEAM_SPREAD_RAD;
            let k = self.headlight * (fall * (-0.5 * angle * angle).exp()) as f32;
            for (o, c) in out.iter_mut().zip(HEADLAMP) {
                *o += k * c;
            }
        }
        let first = self.lamps.partition_point(|l| l.s < s - LAMP_REACH_M);
        for lamp in self.lamps[first..]
            .iter()
            .take_while(|l| l.s <= s + LAMP_REACH_M)
        {
            let h2 = lamp.height_m * lamp.height_m;
            let r2 = (e - lamp.e).powi(2) + (n - lamp.n).powi(2) + h2;
            let k = self.lamp_power * (h2 * lamp.height_m / (r2 * r2.sqrt())) as f32;
            for (o, c) in out.iter_mut().zip(self.lamp_colour) {
                *o += k * c;
            }
        }
        out
    }

    /// The lights in view at time `t` from `pose` (vehicle at station `s_veh`), as glare
    /// sprites in the distorted picture `height` rows high.
    pub fn sprites(
        &self,
        centre: &CentreLine,
        pose: &VehiclePose,
        s_veh: f64,
        t: f64,
        proj: &Projector,
        height: usize,
    ) -> Vec<Sprite> {
        let mut out = Vec::new();
        let scale = height as f32 / 720.0;
        let mut add = |x: f64, up: f64, z: f64, size_m: f64, glare: f32, colour: Rgb| {
            let dist = x.hypot(z).hypot(up);
            let (Some((u, v)), Some((u2, _))) = (
                proj.point_to_pixel(x, up, z),
                proj.point_to_pixel(x + size_m, up, z),
            ) else {
                return;
            };
            let core_r = ((u2 - u).abs() as f32).max(1.0);
            let halo = glare * (25.0 / dist as f32).clamp(0.12, 1.0);
            let halo_r = 9.0 * scale * (1.0 + 15.0 / dist as f32);
            out.push(Sprite::new(
                u as f32, v as f32, core_r, halo, halo_r, colour,
            ));
        };
        for car in &self.oncoming {
            let s = car.s0 - car.speed_mps * t;
            if s < s_veh + 2.0 || s > s_veh + 400.0 {
                continue;
            }
            for side in [-1.0, 1.0] {
                let (e, n) = centre.world(s, car.d + side * ONCOMING_LAMP_HALF_TRACK_M);
                let (x, z) = pose.local(e, n);
                add(x, ONCOMING_LAMP_HEIGHT_M, z, 0.09, 0.9, HEADLAMP);
            }
        }
        let first = self.lamps.partition_point(|l| l.s < s_veh);
        for lamp in self.lamps[first..]
            .iter()
            .take_while(|l| l.s < s_veh + 400.0)
        {
            let (x, z) = pose.local(lamp.e, lamp.n);
            add(x, lamp.height_m, z, 0.25, 0.6, self.lamp_colour);
        }
        out
    }
}

/// One light as the camera sees it: a Gaussian core that saturates the sensor and a glare halo
/// falling off as `1 / (1 + (r / halo_r)²)`, cut where it is under a quarter of a code value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sprite {
    pub u: f32,
    pub v: f32,
    core_r: f32,
    halo: f32,
    halo_r: f32,
    reach2: f32,
    pub colour: Rgb,
}

/// Peak of the core: several times white, so it clips to a flat bright disc like a real lamp.
const CORE_PEAK: f32 = 4.0;
/// Light below which a sprite is not computed (about a quarter of a code value).
const SPRITE_FLOOR: f32 = 1.0 / 1000.0;

impl Sprite {
    fn new(u: f32, v: f32, core_r: f32, halo: f32, halo_r: f32, colour: Rgb) -> Self {
        let reach_halo = halo_r * halo_r * (halo / SPRITE_FLOOR - 1.0).max(0.0);
        let reach_core = 2.0 * core_r * core_r * (CORE_PEAK / SPRITE_FLOOR).ln();
        Sprite {
            u,
            v,
            core_r,
            halo,
            halo_r,
            reach2: reach_halo.max(reach_core),
            colour,
        }
    }

    /// Light the sprite adds at pixel `(u, v)` (times its colour).
    pub fn light(&self, u: f32, v: f32) -> f32 {
        let r2 = (u - self.u).powi(2) + (v - self.v).powi(2);
        if r2 > self.reach2 {
            return 0.0;
        }
        let core = CORE_PEAK * (-0.5 * r2 / (self.core_r * self.core_r)).exp();
        core + self.halo / (1.0 + r2 / (self.halo_r * self.halo_r))
    }

    /// Row range the sprite reaches.
    pub fn rows(&self) -> (f32, f32) {
        let r = self.reach2.sqrt();
        (self.v - r, self.v + r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::road::CurvatureProfile;
    use crate::synth::udacity_camera;
    use crate::synth::view::Mount;

    fn night() -> (Night, CentreLine) {
        let centre = CentreLine::new(CurvatureProfile::constant(0.0), -50.0, 800.0);
        let layout = Layout::two_lanes(0.0);
        let n = Night::new(&mut SplitMix64::new(4), &centre, &layout, 20.0, 5.0);
        (n, centre)
    }

    #[test]
    fn headlights_fall_off_with_distance_and_across_the_beam() {
        let (mut n, _) = night();
        n.lamps.clear();
        let e = |x: f64, z: f64| n.irradiance(x, z, 0.0, 0.0, 0.0)[1];
        assert!(e(0.0, 5.0) > e(0.0, 15.0) && e(0.0, 15.0) > e(0.0, 30.0));
        // Far away, inverse square: doubling the distance quarters the light (above ambient).
        let amb = AMBIENT[1];
        let ratio = (e(0.0, 60.0) - amb) / (e(0.0, 120.0) - amb);
        assert!((ratio - 4.0).abs() < 0.1, "ratio {ratio}");
        assert!(e(6.0, 10.0) < 0.5 * e(0.0, 10.0));
        assert_eq!(e(0.0, -3.0), amb);
    }

    #[test]
    fn a_streetlamp_lights_a_pool_below_it() {
        let (mut n, _) = night();
        n.headlight = 0.0;
        let lamp = n.lamps[3].clone();
        let at = |de: f64| n.irradiance(0.0, -1.0, lamp.e + de, lamp.n, lamp.s + de)[0];
        let below = at(0.0) - AMBIENT[0];
        assert!((below - n.lamp_power * n.lamp_colour[0]).abs() < 1e-3 + 0.05 * below);
        assert!(at(5.0) < at(0.0) && at(20.0) < 0.2 * at(0.0));
    }

    #[test]
    fn oncoming_lamps_and_streetlamps_are_in_view_as_sprites() {
        let (n, centre) = night();
        let cam = udacity_camera();
        let proj = Projector::new(&cam, &Mount::default());
        let pose = VehiclePose {
            e: 0.0,
            n: 0.0,
            theta: 0.0,
        };
        let horizon = proj.ground_to_pixel(0.0, 5000.0).unwrap().1 as f32;
        let sprites = n.sprites(&centre, &pose, 0.0, 1.0, &proj, 720);
        // Streetlamps stand higher than the camera: above the horizon, right of centre.
        let lamps: Vec<_> = sprites
            .iter()
            .filter(|s| s.v < horizon && s.u > 640.0)
            .collect();
        assert!(lamps.len() >= 3, "{} streetlamp sprites", lamps.len());
        // Headlamps sit below the camera: under the horizon, left of the road.
        assert!(sprites.iter().any(|s| s.v > horizon && s.u < 640.0));
        let s = sprites[0];
        assert!(s.light(s.u, s.v) > 1.0 && s.light(s.u + 1e4, s.v) == 0.0);
    }
}
