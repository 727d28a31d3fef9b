//! The bonnet's top edge in a camera's frames: the bonnet moves with the camera and the road
//! does not, so the bonnet's rows change much less from one sampled frame to the next.

use super::types::LumaSample;
use crate::stats::median;

/// How much a row of the samples changes from one sample to the next (mean absolute
/// difference, levels), per row.
fn row_activity(samples: &[&LumaSample], sw: usize, sh: usize) -> Vec<f64> {
    let mut act = vec![0.0; sh];
    if samples.len() < 2 {
        return act;
    }
    for pair in samples.windows(2) {
        for (r, a) in act.iter_mut().enumerate() {
            let (p, q) = (
                &pair[0].y[r * sw..(r + 1) * sw],
                &pair[1].y[r * sw..(r + 1) * sw],
            );
            let d: u64 = p
                .iter()
                .zip(q)
                .map(|(&x, &y)| u64::from(x.abs_diff(y)))
                .sum();
            *a += d as f64 / sw as f64;
        }
    }
    let n = (samples.len() - 1) as f64;
    act.iter_mut().for_each(|a| *a /= n);
    act
}

/// A bonnet row changes this much less than the road above it.
const BONNET_ACTIVITY: f64 = 0.35;
/// The bonnet is looked for in the bottom share of the frame only.
const BONNET_MAX_SHARE: f64 = 0.35;

/// The bonnet's top edge, sample rows: the lowest rows, up from the bottom, that change much
/// less between samples than the road does (the bonnet moves with the camera, the road does
/// not). `sh` when the bottom rows change like the road (no bonnet in view), or the samples
/// are too few to tell.
pub(super) fn bonnet_row(samples: &[&LumaSample], sw: usize, sh: usize) -> f64 {
    if samples.len() < 3 {
        return sh as f64;
    }
    let act = row_activity(samples, sw, sh);
    // The road's level: rows between 55 % and 80 % of the height (road in most mounts).
    let road = median(act[sh * 55 / 100..sh * 80 / 100].iter().copied());
    if road.is_nan() || road <= 0.0 {
        return sh as f64;
    }
    let quiet = |r: usize| act[r] < BONNET_ACTIVITY * road;
    let lowest = ((1.0 - BONNET_MAX_SHARE) * sh as f64) as usize;
    let mut r = sh;
    // Up from the bottom while the rows are quiet; a bonnet is at least a few rows tall.
    while r > lowest && quiet(r - 1) {
        r -= 1;
    }
    if sh - r < (sh / 100).max(2) {
        sh as f64
    } else {
        r as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_static_bottom_band_is_the_bonnet() {
        let (w, h) = (64, 100);
        let samples: Vec<LumaSample> = (0..6u8)
            .map(|i| {
                let mut y = vec![0u8; w * h];
                for r in 0..h {
                    for c in 0..w {
                        // Road texture that changes from sample to sample; a still bonnet below
                        // row 88.
                        y[r * w + c] = if r >= 88 {
                            40
                        } else {
                            ((c * 7 + r * 13 + i as usize * 29) % 90) as u8 + 50
                        };
                    }
                }
                LumaSample {
                    y,
                    width: w,
                    height: h,
                    scale: 1.0,
                    pts_s: f64::from(i),
                }
            })
            .collect();
        let refs: Vec<&LumaSample> = samples.iter().collect();
        assert_eq!(bonnet_row(&refs, w, h), 88.0);
        // Without the bonnet: the frame height.
        let no_bonnet: Vec<LumaSample> = samples
            .iter()
            .enumerate()
            .map(|(i, s)| LumaSample {
                y: s.y
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| {
                        if k >= 88 * w {
                            ((k + i * 31) % 90) as u8 + 50
                        } else {
                            v
                        }
                    })
                    .collect(),
                ..s.clone()
            })
            .collect();
        let refs: Vec<&LumaSample> = no_bonnet.iter().collect();
        assert_eq!(bonnet_row(&refs, w, h), h as f64);
    }
}
