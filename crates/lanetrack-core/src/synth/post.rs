//! What happens to a picture after the scene is shaded, for the scenarios that degrade it as a
//! bad camera or an ffmpeg filter chain would: Gaussian blur (`gblur`), a contrast cut around
//! mid-grey (`eq=contrast`), temporal noise on every plane (`noise=alls:allf=t`), and a plain
//! grey picture to put that noise on.
//!
//! The blur is three running-sum box passes per axis, whose widths are chosen so their combined
//! variance equals the Gaussian's: O(1) per pixel whatever the sigma (35 px at 720p would be a
//! 211-tap kernel), within a few per cent of the true Gaussian's shape.

use crate::color::ColorInfo;
use crate::frame::Yuv420;

use super::noise::Speckle;

/// Reusable buffers of the blur (one line of the plane and its intermediate passes), so the
/// per-frame passes do not allocate.
#[derive(Clone, Debug, Default)]
pub struct BlurScratch {
    line: Vec<f32>,
    tmp: Vec<f32>,
}

/// Widths (odd) of three box filters whose convolution has variance `sigma²`: `m` of them of
/// width `lo` and the rest `lo + 2`, with `m` chosen to make the variances add up (a box of
/// width `w` has variance `(w² − 1) / 12`).
fn box_widths(sigma: f64) -> [usize; 3] {
    let n = 3.0;
    let ideal = (12.0 * sigma * sigma / n + 1.0).sqrt();
    let mut lo = ideal.floor() as i64;
    if lo % 2 == 0 {
        lo -= 1;
    }
    let lo = lo.max(1);
    let l = lo as f64;
    // Solve m (w_lo² − 1) + (n − m) ((w_lo + 2)² − 1) = 12 σ² for m.
    let m = ((12.0 * sigma * sigma - n * (l + 2.0).powi(2) + n) / (l * l - (l + 2.0).powi(2)))
        .round()
        .clamp(0.0, n) as usize;
    let lo = lo as usize;
    std::array::from_fn(|i| if i < m { lo } else { lo + 2 })
}

/// One box pass of odd width `width` over `src` into `dst`, edges replicated.
fn box_pass(src: &[f32], dst: &mut [f32], width: usize) {
    let n = src.len();
    let r = (width / 2) as isize;
    let at = |i: isize| src[i.clamp(0, n as isize - 1) as usize];
    let mut sum: f32 = (-r..=r).map(at).sum();
    let inv = 1.0 / width as f32;
    for (i, d) in dst.iter_mut().enumerate() {
        *d = sum * inv;
        let i = i as isize;
        sum += at(i + r + 1) - at(i - r);
    }
}

/// Blur one line in place with the three boxes.
fn blur_line(line: &mut [f32], tmp: &mut [f32], widths: &[usize; 3]) {
    box_pass(line, tmp, widths[0]);
    box_pass(tmp, line, widths[1]);
    box_pass(line, tmp, widths[2]);
    line.copy_from_slice(tmp);
}

/// Gaussian blur (approximately) of a `width`×`height` plane with standard deviation `sigma`
/// pixels, in place.
pub fn blur_plane(
    plane: &mut [u8],
    width: usize,
    height: usize,
    sigma: f64,
    scratch: &mut BlurScratch,
) {
    if sigma <= 0.0 || width == 0 || height == 0 {
        return;
    }
    let widths = box_widths(sigma);
    let BlurScratch { line, tmp } = scratch;
    // Rows first, then columns. The horizontal result is rounded back to bytes: half a code
    // value of error, far below the noise these scenarios add afterwards.
    line.resize(width, 0.0);
    tmp.resize(width, 0.0);
    for row in plane.chunks_exact_mut(width) {
        for (l, &p) in line.iter_mut().zip(row.iter()) {
            *l = p as f32;
        }
        blur_line(line, tmp, &widths);
        for (p, &l) in row.iter_mut().zip(line.iter()) {
            *p = l.round().clamp(0.0, 255.0) as u8;
        }
    }
    line.resize(height, 0.0);
    tmp.resize(height, 0.0);
    for x in 0..width {
        for (y, l) in line.iter_mut().enumerate() {
            *l = plane[y * width + x] as f32;
        }
        blur_line(line, tmp, &widths);
        for (y, &l) in line.iter().enumerate() {
            plane[y * width + x] = l.round().clamp(0.0, 255.0) as u8;
        }
    }
}

/// Blur all three planes of a frame: `sigma` in luma pixels, half that on the half-size chroma.
pub fn blur_frame(frame: &mut Yuv420, sigma: f64, scratch: &mut BlurScratch) {
    let (w, h) = (frame.width, frame.height);
    let (cw, ch) = (frame.chroma_width(), frame.chroma_height());
    blur_plane(&mut frame.y, w, h, sigma, scratch);
    blur_plane(&mut frame.u, cw, ch, sigma / 2.0, scratch);
    blur_plane(&mut frame.v, cw, ch, sigma / 2.0, scratch);
}

/// Scale luma about mid-grey (128) by `contrast`, as ffmpeg's `eq=contrast` does.
pub fn scale_contrast(luma: &mut [u8], contrast: f32) {
    for p in luma {
        *p = (128.0 + (*p as f32 - 128.0) * contrast)
            .round()
            .clamp(0.0, 255.0) as u8;
    }
}

/// Add fresh noise of standard deviation `sigma` code values to every plane of frame `frame`.
pub fn add_noise(frame: &mut Yuv420, seed: u64, index: u32, sigma: f32) {
    for (plane, data) in [&mut frame.y, &mut frame.u, &mut frame.v]
        .into_iter()
        .enumerate()
    {
        let speckle = Speckle::new(seed, index, plane as u32, sigma);
        for (i, p) in data.iter_mut().enumerate() {
            *p = (*p as f32 + speckle.at(i)).round().clamp(0.0, 255.0) as u8;
        }
    }
}

/// A `width`×`height` picture of flat mid-grey (RGB 0.5, no chroma) in `color`'s range.
pub fn fill_grey(frame: &mut Yuv420, width: usize, height: usize, color: ColorInfo) {
    frame.reshape(width, height);
    frame.color = color;
    let grey = if color.full_range {
        128
    } else {
        // 16 + 219 / 2: limited-range mid-grey.
        126
    };
    frame.y.fill(grey);
    frame.u.fill(128);
    frame.v.fill(128);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_widths_add_up_to_the_gaussian_variance() {
        for sigma in [0.8, 3.0, 17.5, 35.0] {
            let w = box_widths(sigma);
            let var: f64 = w.iter().map(|&w| ((w * w) as f64 - 1.0) / 12.0).sum();
            assert!(w.iter().all(|w| w % 2 == 1), "{w:?}");
            // One step of m changes the variance by (8 lo + 8) / 12: that is the resolution.
            let step = (8.0 * w[0] as f64 + 8.0) / 12.0;
            assert!(
                (var - sigma * sigma).abs() <= step / 2.0 + 1e-9,
                "{sigma}: {var}"
            );
        }
    }

    #[test]
    fn blur_spreads_a_bar_like_a_gaussian_and_keeps_the_mean() {
        let (w, h) = (201, 201);
        let mut plane = vec![0u8; w * h];
        // A bright bar 5 px wide down the middle: enough energy that the byte rounding of the
        // tails hardly matters, and every row's profile is the 1-D response.
        for y in 0..h {
            for x in 98..103 {
                plane[y * w + x] = 255;
            }
        }
        let before: u64 = plane.iter().map(|&p| p as u64).sum();
        blur_plane(&mut plane, w, h, 10.0, &mut BlurScratch::default());
        let after: u64 = plane.iter().map(|&p| p as u64).sum();
        // Rounding each pass to bytes loses or gains a little; the light stays put.
        assert!(
            (after as f64 / before as f64 - 1.0).abs() < 0.1,
            "{before} -> {after}"
        );
        // Spread along a row: the variance of the profile is σ² plus the bar's own
        // (5² − 1) / 12.
        let row: Vec<f64> = (0..w).map(|x| plane[100 * w + x] as f64).collect();
        let total: f64 = row.iter().sum();
        let var: f64 = row
            .iter()
            .enumerate()
            .map(|(x, v)| v * (x as f64 - 100.0).powi(2))
            .sum::<f64>()
            / total;
        let want = 100.0 + 2.0;
        assert!(
            (var - want).abs() < 0.1 * want,
            "variance {var}, want {want}"
        );
        // Peak of a 5 px bar under σ = 10: 255 · 5 / (√(2π) · 10) ≈ 51.
        let peak = plane[100 * w + 100];
        assert!((45..=57).contains(&peak), "peak {peak}");
    }

    #[test]
    fn contrast_pulls_towards_mid_grey() {
        let mut l = vec![0u8, 128, 255, 200];
        scale_contrast(&mut l, 0.5);
        assert_eq!(l, vec![64, 128, 192, 164]);
    }
}
