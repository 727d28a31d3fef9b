//! One sampled frame's luma at about the line finder's working resolution: what the view's
//! estimate reads, whether the frame came from a video (the video crate's sampler) or a still.

use crate::frame::Planes;
#[cfg(test)]
use crate::frame::Yuv420;

use super::types::LumaSample;

/// The luma of `f` (a [`Yuv420`](crate::frame::Yuv420), or a decoded frame's [`Planes`] read in place) at 640-1279 px
/// wide: means of 2x2 pixels for frames 1280-2559 wide, 4x4 from 2560 (4K: 960x540, as a
/// 1080p frame gives; its 1920x1080 half cost the estimate's line search 4x as much for no
/// better view, docs/benchmarks.md), and so on; narrower frames as they are.
pub fn reduce<'a>(f: impl Into<Planes<'a>>, pts_s: f64) -> LumaSample {
    let f = f.into();
    let (w, h) = (f.width(), f.height());
    let (luma, stride) = f.y();
    let row = |r: usize| &luma[r * stride..][..w];
    let mut k = 1usize;
    while w / (2 * k) >= 640 && h / (2 * k) > 0 {
        k *= 2;
    }
    if k == 1 {
        let mut y = Vec::with_capacity(w * h);
        for r in 0..h {
            y.extend_from_slice(row(r));
        }
        return LumaSample {
            y,
            width: w,
            height: h,
            scale: 1.0,
            pts_s,
        };
    }
    let (rw, rh) = (w / k, h / k);
    let mut y = vec![0u8; rw * rh];
    let mut sums = vec![0u32; rw];
    let (area, half) = ((k * k) as u32, (k * k / 2) as u32);
    for (r, out) in y.chunks_exact_mut(rw).enumerate() {
        sums.fill(0);
        for src in (k * r..k * (r + 1)).map(row) {
            for (sum, px) in sums.iter_mut().zip(src.chunks_exact(k)) {
                *sum += px.iter().map(|&p| u32::from(p)).sum::<u32>();
            }
        }
        for (o, &sum) in out.iter_mut().zip(&sums) {
            *o = ((sum + half) / area) as u8;
        }
    }
    LumaSample {
        y,
        width: rw,
        height: rh,
        scale: k as f64,
        pts_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::ColorInfo;

    /// A frame whose luma at (x, y) is `x % 7 * 30 + y % 5`.
    fn frame(w: usize, h: usize) -> Yuv420 {
        let mut f = Yuv420::new(w, h, ColorInfo::default());
        for (i, p) in f.y.iter_mut().enumerate() {
            *p = ((i % w) % 7 * 30 + (i / w) % 5) as u8;
        }
        f
    }

    /// The rounded mean of the `k x k` block at block (bx, by).
    fn block_mean(f: &Yuv420, k: usize, bx: usize, by: usize) -> u8 {
        let sum: u32 = (0..k * k)
            .map(|i| u32::from(f.y[(by * k + i / k) * f.width + bx * k + i % k]))
            .sum();
        ((sum + (k * k / 2) as u32) / (k * k) as u32) as u8
    }

    #[test]
    fn samples_are_640_to_1279_wide_in_means_of_whole_blocks() {
        for (w, k) in [
            (960, 1),
            (1279, 1),
            (1280, 2),
            (1920, 2),
            (2560, 4),
            (3840, 4),
        ] {
            let f = frame(w, 24);
            let s = reduce(&f, 0.0);
            assert_eq!(
                (s.width, s.height, s.scale),
                (w / k, 24 / k, k as f64),
                "{w}"
            );
            for (i, &v) in s.y.iter().enumerate() {
                let (bx, by) = (i % s.width, i / s.width);
                assert_eq!(v, block_mean(&f, k, bx, by), "{w} wide, at ({bx}, {by})");
            }
        }
    }
}
