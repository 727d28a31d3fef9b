//! Deterministic randomness for the generator: the crate's one seeded generator
//! ([`crate::rng::SplitMix64`]: scenario parameters, chessboard views) and hashed value noise for
//! textures.
//!
//! Written here rather than taken from `rand`: the video must be byte-identical for a seed across
//! platforms and dependency upgrades, and texture lookups need a stateless hash of a lattice
//! point, which a sequential generator does not give.

use crate::rng::mix64;
pub use crate::rng::SplitMix64;

/// Per-pixel sensor grain: a triangular distribution (sum of two uniforms, close enough to
/// Gaussian for the eye) with standard deviation `sigma`, keyed by frame and pixel so every frame
/// gets fresh grain and the same seed gets the same grain.
#[derive(Clone, Copy, Debug)]
pub struct Grain {
    key: u64,
    /// Half-width of the triangle: `sigma * sqrt(6)`.
    half_width: f32,
}

impl Grain {
    pub fn new(seed: u64, frame: u32, sigma: f32) -> Self {
        Grain {
            key: mix64(seed ^ mix64(0x6A41_4E00 ^ frame as u64)),
            half_width: sigma * 6f32.sqrt(),
        }
    }

    pub fn at(&self, pixel: usize) -> f32 {
        if self.half_width == 0.0 {
            return 0.0;
        }
        let h = mix64(self.key ^ (pixel as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let a = (h & 0xFFFF) as f32 / 65535.0;
        let b = ((h >> 16) & 0xFFFF) as f32 / 65535.0;
        (a + b - 1.0) * self.half_width
    }
}

/// Per-pixel temporal noise of one picture plane, close to Gaussian with standard deviation
/// `sigma` (sum of four uniforms from one hash: Irwin–Hall, tails cut at ±3.46 σ), keyed by
/// seed, frame and plane. Heavier than [`Grain`]: it stands in for ffmpeg's `noise` filter,
/// whose default (non-uniform) noise has σ ≈ strength / √3.
#[derive(Clone, Copy, Debug)]
pub struct Speckle {
    key: u64,
    scale: f32,
}

impl Speckle {
    pub fn new(seed: u64, frame: u32, plane: u32, sigma: f32) -> Self {
        Speckle {
            key: mix64(seed ^ mix64(0x5E_C1E0 ^ ((plane as u64) << 32 | frame as u64))),
            // The sum of four U(0, 1) has variance 1/3.
            scale: sigma * 3f32.sqrt(),
        }
    }

    pub fn at(&self, pixel: usize) -> f32 {
        let h = mix64(self.key ^ (pixel as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let sum: f32 = (0..4)
            .map(|i| ((h >> (16 * i)) & 0xFFFF) as f32 / 65535.0)
            .sum();
        (sum - 2.0) * self.scale
    }
}

/// Hash of a 2-D lattice point under a key, as a value in `[-1, 1]`.
fn lattice(key: u64, ix: i64, iy: i64) -> f32 {
    // One avalanche over a linear combination with odd multipliers: distinct lattice points of
    // any practical range map to distinct inputs, and one mix is half the cost of nesting.
    let h = mix64(
        key ^ (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    );
    // Top 24 bits: exact in f32.
    (h >> 40) as f32 * (2.0 / (1u32 << 24) as f32) - 1.0
}

/// Smoothly interpolated lattice noise in `[-1, 1]`, one feature per `cell` metres.
///
/// Coordinates stay `f64` until the lattice split: stations reach kilometres, and `f32` would
/// quantise a 5 cm cell there.
#[derive(Clone, Copy, Debug)]
pub struct ValueNoise {
    key: u64,
    inv_cell: f64,
}

impl ValueNoise {
    pub fn new(key: u64, cell: f64) -> Self {
        ValueNoise {
            key: mix64(key),
            inv_cell: 1.0 / cell,
        }
    }

    pub fn cell(&self) -> f64 {
        1.0 / self.inv_cell
    }

    pub fn at(&self, x: f64, y: f64) -> f32 {
        let (gx, gy) = (x * self.inv_cell, y * self.inv_cell);
        let (fx, fy) = (gx.floor(), gy.floor());
        let (ix, iy) = (fx as i64, fy as i64);
        let (tx, ty) = (smooth((gx - fx) as f32), smooth((gy - fy) as f32));
        let a = lattice(self.key, ix, iy);
        let b = lattice(self.key, ix + 1, iy);
        let c = lattice(self.key, ix, iy + 1);
        let d = lattice(self.key, ix + 1, iy + 1);
        let top = a + (b - a) * tx;
        let bottom = c + (d - c) * tx;
        top + (bottom - top) * ty
    }

    /// Noise box-filtered over a footprint of `footprint` metres: features much smaller than a
    /// pixel fade to their mean (0) instead of aliasing into shimmering speckle.
    pub fn filtered(&self, x: f64, y: f64, footprint: f32) -> f32 {
        let ratio = footprint * self.inv_cell as f32;
        // Full contrast up to half a cell per pixel, gone at two cells per pixel.
        let keep = ((2.0 - ratio) / 1.5).clamp(0.0, 1.0);
        if keep == 0.0 {
            0.0
        } else {
            keep * self.at(x, y)
        }
    }
}

fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_is_reproducible_and_seed_dependent() {
        let a: Vec<u64> = (0..4)
            .scan(SplitMix64::new(7), |r, _| Some(r.next_u64()))
            .collect();
        let b: Vec<u64> = (0..4)
            .scan(SplitMix64::new(7), |r, _| Some(r.next_u64()))
            .collect();
        let c: Vec<u64> = (0..4)
            .scan(SplitMix64::new(8), |r, _| Some(r.next_u64()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn uniform_values_stay_in_range_and_spread() {
        let mut r = SplitMix64::new(0);
        let xs: Vec<f64> = (0..1000).map(|_| r.range(2.0, 3.0)).collect();
        assert!(xs.iter().all(|&x| (2.0..3.0).contains(&x)));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 2.5).abs() < 0.05, "mean {mean}");
    }

    #[test]
    fn value_noise_is_bounded_continuous_and_keyed() {
        let n = ValueNoise::new(1, 0.5);
        let m = ValueNoise::new(2, 0.5);
        let mut differs = false;
        for i in 0..500 {
            let x = i as f64 * 0.013 + 1000.0;
            let v = n.at(x, -3.0);
            assert!((-1.0..=1.0).contains(&v));
            // Continuity: a millimetre step moves the value by far less than its range.
            assert!((n.at(x + 0.001, -3.0) - v).abs() < 0.05);
            differs |= (m.at(x, -3.0) - v).abs() > 0.01;
        }
        assert!(differs);
    }

    #[test]
    fn grain_has_the_asked_spread_and_changes_per_frame() {
        let g = Grain::new(1, 0, 2.0);
        let xs: Vec<f32> = (0..20_000).map(|i| g.at(i)).collect();
        let var = xs.iter().map(|x| x * x).sum::<f32>() / xs.len() as f32;
        assert!((var.sqrt() - 2.0).abs() < 0.1, "sigma {}", var.sqrt());
        let h = Grain::new(1, 1, 2.0);
        assert!((0..100).filter(|&i| g.at(i) != h.at(i)).count() > 90);
        assert_eq!(Grain::new(1, 0, 0.0).at(5), 0.0);
    }

    #[test]
    fn speckle_has_the_asked_spread_per_frame_and_plane() {
        let s = Speckle::new(3, 0, 0, 20.0);
        let xs: Vec<f32> = (0..40_000).map(|i| s.at(i)).collect();
        let mean = xs.iter().sum::<f32>() / xs.len() as f32;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / xs.len() as f32).sqrt();
        assert!(
            mean.abs() < 0.5 && (sd - 20.0).abs() < 0.5,
            "mean {mean} sd {sd}"
        );
        // Near-Gaussian: about 4.6 % beyond 2 σ (a uniform would have none).
        let tail = xs.iter().filter(|x| x.abs() > 40.0).count() as f32 / xs.len() as f32;
        assert!((0.03..0.06).contains(&tail), "tail {tail}");
        let other_frame = Speckle::new(3, 1, 0, 20.0);
        let other_plane = Speckle::new(3, 0, 1, 20.0);
        assert!((0..100).filter(|&i| s.at(i) != other_frame.at(i)).count() > 90);
        assert!((0..100).filter(|&i| s.at(i) != other_plane.at(i)).count() > 90);
    }

    #[test]
    fn filtered_noise_fades_when_cells_are_subpixel() {
        let n = ValueNoise::new(3, 0.05);
        assert_eq!(n.filtered(1.3, 2.7, 1.0), 0.0);
        assert_eq!(n.filtered(1.3, 2.7, 0.01), n.at(1.3, 2.7));
    }
}
