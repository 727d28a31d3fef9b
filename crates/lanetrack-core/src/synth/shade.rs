//! Per-pixel shading of one frame from the tabulated rays: asphalt, grass, paint, shadows, sky,
//! treeline and bonnet, written straight into a caller-owned [`Yuv420`].
//!
//! Antialiasing is analytic rather than supersampled: each pixel's footprint on the road (from
//! the ray table) is turned into a box filter across and along every line, and the coverage of
//! the painted interval is integrated exactly. This costs one ray per pixel instead of four and
//! has no staircase at any distance.

use crate::color::ColorInfo;
use crate::frame::Yuv420;

use super::albedo::{paint_albedo, Rgb, ASPHALT, PAINT_OPACITY};
use super::night::Sprite;
use super::noise::{Grain, ValueNoise};
use super::road::Marking;
use super::scenario::{Look, VehicleState, World};
use super::view::{GroundRay, PixelRay, ViewTable};

const GRASS: Rgb = [0.30, 0.40, 0.18];
const SKY_TOP: Rgb = [0.45, 0.62, 0.86];
const HAZE: Rgb = [0.78, 0.82, 0.86];
const TREES: Rgb = [0.16, 0.24, 0.13];
const HOOD: Rgb = [0.07, 0.07, 0.08];
/// Shadows are lit by the blue sky only.
const SHADOW_TINT: Rgb = [0.92, 0.97, 1.08];
/// Night: the haze far away, the sky at the horizon (glow of distant towns) and at the top,
/// the treeline's silhouette and the unlit bonnet.
const NIGHT_HAZE: Rgb = [0.020, 0.020, 0.026];
const NIGHT_SKY_LOW: Rgb = [0.030, 0.028, 0.032];
const NIGHT_SKY_TOP: Rgb = [0.004, 0.006, 0.014];
const NIGHT_TREES: Rgb = [0.006, 0.008, 0.006];
const NIGHT_HOOD: Rgb = [0.012, 0.012, 0.014];

/// Textures, keyed by the world's texture seed.
struct Textures {
    asphalt: [ValueNoise; 3],
    grass: [ValueNoise; 2],
    paint: ValueNoise,
    flakes: ValueNoise,
    treeline: ValueNoise,
}

impl Textures {
    fn new(seed: u64) -> Self {
        Textures {
            // Patches, aggregate and grain.
            asphalt: [
                ValueNoise::new(seed, 2.5),
                ValueNoise::new(seed + 1, 0.35),
                ValueNoise::new(seed + 2, 0.06),
            ],
            grass: [
                ValueNoise::new(seed + 3, 3.0),
                ValueNoise::new(seed + 4, 0.3),
            ],
            paint: ValueNoise::new(seed + 5, 0.2),
            // Elongated along the line (cells in s, d are scaled below) for broken stretches.
            flakes: ValueNoise::new(seed + 6, 0.5),
            treeline: ValueNoise::new(seed + 7, 0.01),
        }
    }
}

/// Fast RGB → YUV for one colour space (the same maths as [`ColorInfo::yuv_from_rgb`], on
/// floats, so it can run per pixel).
#[derive(Clone, Copy)]
struct ToYuv {
    kr: f32,
    kg: f32,
    kb: f32,
    off: f32,
    ys: f32,
    cs: f32,
}

impl ToYuv {
    fn new(c: ColorInfo) -> Self {
        let (kr, kb) = c.matrix.kr_kb();
        let (off, ys, cs) = if c.full_range {
            (0.0, 255.0, 255.0)
        } else {
            (16.0, 219.0, 224.0)
        };
        ToYuv {
            kr,
            kg: 1.0 - kr - kb,
            kb,
            off,
            ys,
            cs,
        }
    }

    fn luma(&self, c: Rgb) -> f32 {
        self.kr * c[0] + self.kg * c[1] + self.kb * c[2]
    }

    /// Luma with sensor grain (in code values) added before rounding.
    fn y_with_grain(&self, c: Rgb, grain: f32) -> u8 {
        to_u8(self.off + self.ys * self.luma(c) + grain)
    }

    fn uv(&self, c: Rgb) -> (u8, u8) {
        let y = self.luma(c);
        let pb = (c[2] - y) / (2.0 * (1.0 - self.kb));
        let pr = (c[0] - y) / (2.0 * (1.0 - self.kr));
        (to_u8(128.0 + self.cs * pb), to_u8(128.0 + self.cs * pr))
    }
}

fn to_u8(x: f32) -> u8 {
    x.round().clamp(0.0, 255.0) as u8
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

fn scale(a: Rgb, k: f32) -> Rgb {
    [a[0] * k, a[1] * k, a[2] * k]
}

/// Fraction of `[x - r, x + r]` covered by `[a, b]`.
fn box_cover(x: f64, r: f64, a: f64, b: f64) -> f64 {
    ((x + r).min(b) - (x - r).max(a)).max(0.0) / (2.0 * r)
}

/// Convergence tolerance of the per-pixel projection onto the centre line (see
/// `CentreLine::road_coords_pose`): one step from the neighbouring pixel's answer usually does.
const PROJECTION_TOL_M: f64 = 0.05;

/// Highest treeline elevation (rad): the sum of the amplitudes in [`Scene::sky`].
const TREETOP_MAX: f32 = 0.014 + 0.008 + 0.003;

/// Sky colour by elevation only: a gradient keyed to the treeline would streak the sky.
fn sky_gradient(elevation: f32) -> Rgb {
    let t = (elevation / 0.3).clamp(0.0, 1.0);
    mix(HAZE, SKY_TOP, t.sqrt())
}

/// The per-frame part of the scene: world, vehicle and textures.
struct Scene<'a> {
    world: &'a World,
    veh: VehicleState,
    tex: Textures,
    /// Vehicle axes in the world: forward and right unit vectors.
    fwd: (f64, f64),
    right: (f64, f64),
}

impl Scene<'_> {
    /// Colour of one ground pixel; `s_guess` is updated with this pixel's station so the next
    /// pixel's projection onto the centre line starts close.
    fn ground(&self, g: &GroundRay, s_guess: &mut f64) -> Rgb {
        let GroundRay { x, z, du, dv, haze } = *g;
        let (e, n) = self.veh.pose.world(x as f64, z as f64);
        let (s, d, p) = self
            .world
            .centre
            .road_coords_pose(e, n, *s_guess, PROJECTION_TOL_M);
        *s_guess = s;
        let (t, nr) = ((p.te, p.tn), p.right());
        // Pixel steps in world axes, then in road axes.
        let to_world = |g: [f32; 2]| {
            let (gx, gz) = (g[0] as f64, g[1] as f64);
            (
                gx * self.right.0 + gz * self.fwd.0,
                gx * self.right.1 + gz * self.fwd.1,
            )
        };
        let (pu, pv) = (to_world(du), to_world(dv));
        let dot = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 + a.1 * b.1).abs();
        // Half-extent of the pixel's footprint along and across the road.
        let fs = (0.5 * (dot(pu, t) + dot(pv, t))).max(1e-4);
        let fd = (0.5 * (dot(pu, nr) + dot(pv, nr))).max(1e-4);
        let foot = (2.0 * fs.max(fd)) as f32;

        let tex = &self.tex;
        let layout = &self.world.layout;
        let paved = box_cover(d, fd, layout.paved.0, layout.paved.1) as f32;
        // Only the surfaces under the pixel are textured: most pixels see one of the two.
        let asphalt = || {
            let a = &tex.asphalt;
            let grain = 1.0
                + 0.07 * a[0].filtered(s, d, foot)
                + 0.06 * a[1].filtered(s, d, foot)
                + 0.10 * a[2].filtered(s, d, foot);
            scale(ASPHALT, grain)
        };
        let grass = || {
            let g = &tex.grass;
            let lush = g[0].filtered(s, d, foot);
            scale(
                mix(GRASS, [0.42, 0.42, 0.22], 0.5 + 0.5 * lush),
                1.0 + 0.2 * g[1].filtered(s, d, foot),
            )
        };
        let mut c = if paved >= 1.0 {
            asphalt()
        } else if paved <= 0.0 {
            grass()
        } else {
            mix(grass(), asphalt(), paved)
        };

        for m in &layout.markings {
            let alpha = self.paint_cover(m, s, d, fs, fd, foot);
            if alpha > 0.0 {
                let base = paint_albedo(m.paint);
                let paint = scale(base, 1.0 + 0.04 * tex.paint.filtered(s, d, foot));
                c = mix(c, paint, alpha);
            }
        }

        if let Some(sh) = &self.world.shadows {
            let u = s - sh.slant * d;
            // Soft penumbra of 0.4 m, widened to the footprint so far bands do not alias.
            let r = 0.2 + fs;
            let i = sh.bands.partition_point(|&(_, end)| end < u - r);
            let cover: f64 = sh.bands[i..]
                .iter()
                .take_while(|&&(start, _)| start <= u + r)
                .map(|&(a0, b0)| box_cover(u, r, a0, b0))
                .sum();
            let k = 1.0 - (1.0 - sh.darkness) * cover.min(1.0) as f32;
            let tint = mix([1.0; 3], SHADOW_TINT, 1.0 - k);
            c = [c[0] * k * tint[0], c[1] * k * tint[1], c[2] * k * tint[2]];
        }

        match &self.world.look {
            Look::Night(night) => {
                let light = night.irradiance(x as f64, z as f64, e, n, s);
                let lit = std::array::from_fn(|i| c[i] * light[i]);
                mix(lit, NIGHT_HAZE, haze)
            }
            _ => mix(c, HAZE, haze),
        }
    }

    /// Opacity of a marking's paint over the pixel: coverage across the line × coverage along
    /// it (dashes) × wear.
    fn paint_cover(&self, m: &Marking, s: f64, d: f64, fs: f64, fd: f64, foot: f32) -> f32 {
        let half = m.width / 2.0;
        let mut across = box_cover(d, fd, m.d - half, m.d + half);
        if let Some(t) = m.twin {
            // The two stripes of a double line are disjoint, so their covers add.
            across += box_cover(d, fd, m.d + t - half, m.d + t + half);
        }
        if across == 0.0 || !m.present(s) {
            return 0.0;
        }
        let along = (m.dash_integral(s + fs) - m.dash_integral(s - fs)) / (2.0 * fs);
        let mut alpha = (across * along) as f32;
        if let Some(strength) = self.world.worn {
            // Stretched noise: broken patches a few metres long, flaking inside them.
            let broken = self.tex.flakes.at(s / 6.0, m.d);
            let flake = self.tex.flakes.filtered(s * 2.0, d * 4.0, foot * 4.0);
            let keep = ((broken + 0.35) * 4.0).clamp(0.0, 1.0);
            alpha *= strength * keep * (0.75 + 0.25 * flake);
        }
        alpha * PAINT_OPACITY
    }

    fn night(&self) -> bool {
        matches!(self.world.look, Look::Night(_))
    }

    fn sky(&self, elevation: f32, azimuth: f32) -> Rgb {
        // The treeline follows the world, so it slides past as the vehicle turns.
        let world_az = self.veh.pose.theta - azimuth as f64;
        // Above the highest treetop the sky needs no noise: most of the sky's pixels.
        let gradient = |el: f32| {
            if self.night() {
                let t = (el / 0.2).clamp(0.0, 1.0);
                mix(NIGHT_SKY_LOW, NIGHT_SKY_TOP, t.sqrt())
            } else {
                sky_gradient(el)
            }
        };
        if elevation > TREETOP_MAX {
            return gradient(elevation);
        }
        let tl = &self.tex.treeline;
        let top = 0.014 + 0.008 * tl.at(world_az * 0.2, 0.0) + 0.003 * tl.at(world_az, 1.0);
        if elevation < top {
            let shade = 1.0 + 0.25 * tl.at(world_az * 7.0, elevation as f64 * 60.0);
            if self.night() {
                scale(NIGHT_TREES, shade)
            } else {
                mix(scale(TREES, shade), HAZE, 0.35)
            }
        } else {
            gradient(elevation)
        }
    }

    fn hood(&self, v: usize, height: usize) -> Rgb {
        // A faint reflection of the sky that fades down the bonnet.
        let t = (height - v) as f32 / (0.06 * height as f32);
        if self.night() {
            return NIGHT_HOOD;
        }
        mix(HOOD, [0.2, 0.22, 0.26], 0.3 * t.clamp(0.0, 1.0))
    }

    fn pixel(&self, ray: &PixelRay, v: usize, height: usize, s_guess: &mut f64) -> Rgb {
        match *ray {
            PixelRay::Ground(ref g) => self.ground(g, s_guess),
            PixelRay::Sky { elevation, azimuth } => self.sky(elevation, azimuth),
            PixelRay::Hood => self.hood(v, height),
        }
    }

    /// Glare of the lights in view on top of the scene at pixel `(u, v)`; `near` are the
    /// sprites that reach this row.
    fn glare(near: &[&Sprite], u: usize, v: usize, c: Rgb) -> Rgb {
        let (u, v) = (u as f32, v as f32);
        near.iter().fold(c, |c, sp| {
            let k = sp.light(u, v);
            std::array::from_fn(|i| c[i] + k * sp.colour[i])
        })
    }
}

/// Render the frame of vehicle state `veh` into `out` (reshaped to the table's size), with
/// the glare of `sprites` on top and `grain` added to luma (chroma grain is invisible after
/// 4:2:0 averaging and the encoder).
// Over 7 parameters: the world, the vehicle, the view table, the colour and the looks (grain,
// glare) are kept apart by the generator, which changes each on its own schedule.
#[allow(clippy::too_many_arguments)]
pub(super) fn render(
    world: &World,
    veh: &VehicleState,
    table: &ViewTable,
    color: ColorInfo,
    grain: Grain,
    sprites: &[Sprite],
    threads: usize,
    out: &mut Yuv420,
) {
    let (w, h) = (table.width, table.height);
    out.reshape(w, h);
    out.color = color;
    let conv = ToYuv::new(color);
    let scene = Scene {
        world,
        veh: *veh,
        tex: Textures::new(world.texture_seed),
        fwd: veh.pose.forward(),
        right: veh.pose.right(),
    };
    let cw = out.chroma_width();
    // Work in pairs of rows: one chroma row is the average of a 2x2 block of shaded pixels.
    let pairs = h.div_ceil(2);
    let per_thread = pairs.div_ceil(threads.max(1));
    let Yuv420 { y, u, v, .. } = out;
    let bands = y
        .chunks_mut(2 * w * per_thread)
        .zip(u.chunks_mut(cw * per_thread))
        .zip(v.chunks_mut(cw * per_thread));
    std::thread::scope(|scope| {
        for (band, ((yb, ub), vb)) in bands.enumerate() {
            let scene = &scene;
            scope.spawn(move || {
                // Two rows of shaded colour; allocated per band per frame, which is a few KB and
                // negligible next to the shading.
                let mut rgb = vec![[0.0f32; 3]; 2 * w];
                let first_pair = band * per_thread;
                for (k, ((yrows, urow), vrow)) in yb
                    .chunks_mut(2 * w)
                    .zip(ub.chunks_mut(cw))
                    .zip(vb.chunks_mut(cw))
                    .enumerate()
                {
                    let v0 = 2 * (first_pair + k);
                    let nrows = yrows.len() / w;
                    for r in 0..nrows {
                        let row = v0 + r;
                        let rays = &table.rays[row * w..(row + 1) * w];
                        let near: Vec<&Sprite> = sprites
                            .iter()
                            .filter(|sp| {
                                let (lo, hi) = sp.rows();
                                lo <= row as f32 && row as f32 <= hi
                            })
                            .collect();
                        let mut s_guess = f64::NAN;
                        for (col, ray) in rays.iter().enumerate() {
                            if s_guess.is_nan() {
                                s_guess = match *ray {
                                    PixelRay::Ground(g) => scene.veh.s + g.z as f64,
                                    _ => f64::NAN,
                                };
                            }
                            let mut c = scene.pixel(ray, row, h, &mut s_guess);
                            if !near.is_empty() {
                                c = Scene::glare(&near, col, row, c);
                            }
                            rgb[r * w + col] = c;
                            let n = grain.at(row * w + col);
                            yrows[r * w + col] = conv.y_with_grain(c, n);
                        }
                    }
                    for (cx, (uo, vo)) in urow.iter_mut().zip(vrow.iter_mut()).enumerate() {
                        let mut acc = [0.0f32; 3];
                        let mut count = 0.0;
                        for r in 0..nrows {
                            for col in (2 * cx)..(2 * cx + 2).min(w) {
                                let c = rgb[r * w + col];
                                acc = [acc[0] + c[0], acc[1] + c[1], acc[2] + c[2]];
                                count += 1.0;
                            }
                        }
                        let (cu, cv) = conv.uv(scale(acc, 1.0 / count));
                        *uo = cu;
                        *vo = cv;
                    }
                }
            });
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_cover_integrates_overlap() {
        assert_eq!(box_cover(0.0, 1.0, -5.0, 5.0), 1.0);
        assert_eq!(box_cover(0.0, 1.0, 0.0, 5.0), 0.5);
        assert_eq!(box_cover(0.0, 1.0, 2.0, 5.0), 0.0);
        assert!((box_cover(0.0, 1.0, -0.25, 0.25) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn float_conversion_matches_the_colour_module() {
        use crate::color::{Matrix, Rgb as Rgb8};
        for full_range in [false, true] {
            let info = ColorInfo {
                matrix: Matrix::Bt709,
                full_range,
            };
            let conv = ToYuv::new(info);
            for c in [[230u8, 190, 40], [20, 200, 90], [128, 128, 128]] {
                let f = [
                    c[0] as f32 / 255.0,
                    c[1] as f32 / 255.0,
                    c[2] as f32 / 255.0,
                ];
                let want = info.yuv_from_rgb(Rgb8(c[0], c[1], c[2]));
                let (u, v) = conv.uv(f);
                assert!((conv.y_with_grain(f, 0.0) as i32 - want.y as i32).abs() <= 1);
                assert!((u as i32 - want.u as i32).abs() <= 1);
                assert!((v as i32 - want.v as i32).abs() <= 1);
            }
        }
    }
}
