//! What the sampled frames agree on: each frame's pair of lane lines, the consensus of the
//! pairs (the frames that disagree left out), and the view's vanishing point from the kept
//! frames' lanes at the car ([`super::ridge`]).

use super::auto::{LumaSample, MIN_FRAMES};
use super::ridge::car_direction;

/// One frame's pair of lines: the vanishing point and where each crosses row `bottom`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Pair {
    pub vp: (f64, f64),
    pub xl: f64,
    pub xr: f64,
    /// How far right a bend has moved `vp` (sample pixels; `None`: not measurable).
    pub bend_bias: Option<f64>,
}

/// The consensus of the frames' pairs.
#[derive(Clone, Debug)]
pub(super) struct Consensus {
    pub vp: (f64, f64),
    /// Median absolute deviations of the kept vanishing points.
    pub spread: (f64, f64),
    pub xl: f64,
    pub xr: f64,
    pub kept: usize,
}

/// Medians over the pairs whose vanishing point lies near the median one (bends and wrong
/// pairs move it away), and whose bottom crossings agree with the others' (a lane change).
pub(super) fn consensus(pairs: &[Option<Pair>], width: f64) -> Option<Consensus> {
    let all: Vec<Pair> = pairs.iter().flatten().copied().collect();
    if all.is_empty() {
        return None;
    }
    let (mx, my) = (
        median(all.iter().map(|p| p.vp.0)),
        median(all.iter().map(|p| p.vp.1)),
    );
    let (dx, dy) = (
        median(all.iter().map(|p| (p.vp.0 - mx).abs())),
        median(all.iter().map(|p| (p.vp.1 - my).abs())),
    );
    // Three deviations, but never tighter than a small share of the width (a steady camera on
    // a straight road agrees to a pixel or two) and never looser than a large one.
    let tol = |d: f64| (3.0 * 1.4826 * d).clamp(0.015 * width, 0.06 * width);
    let (tx, ty) = (tol(dx), tol(dy));
    let (ml, mr) = (
        median(all.iter().map(|p| p.xl)),
        median(all.iter().map(|p| p.xr)),
    );
    let lane = (mr - ml).max(1.0);
    let kept: Vec<Pair> = all
        .iter()
        .filter(|p| {
            (p.vp.0 - mx).abs() <= tx
                && (p.vp.1 - my).abs() <= ty
                && (p.xl - ml).abs() <= 0.25 * lane
                && (p.xr - mr).abs() <= 0.25 * lane
        })
        .copied()
        .collect();
    if kept.is_empty() {
        return None;
    }
    // The bends the frames were on moved their vanishing points sideways: taken back by the
    // median of the biases measured (bends come in stretches, so the frames whose pieces
    // could not be measured were most likely on the same bends).
    let biases: Vec<f64> = kept.iter().filter_map(|p| p.bend_bias).collect();
    let bias = if biases.len() >= MIN_FRAMES {
        median(biases.iter().copied())
    } else {
        0.0
    };
    let vp = (
        median(kept.iter().map(|p| p.vp.0)) - bias,
        median(kept.iter().map(|p| p.vp.1)),
    );
    let mid_x = vp.0 + bias;
    Some(Consensus {
        vp,
        spread: (
            median(kept.iter().map(|p| (p.vp.0 - mid_x).abs())),
            median(kept.iter().map(|p| (p.vp.1 - vp.1).abs())),
        ),
        xl: median(kept.iter().map(|p| p.xl)),
        xr: median(kept.iter().map(|p| p.xr)),
        kept: kept.len(),
    })
}

/// The median (mean of the middle two for an even count); NaN for none.
pub(super) fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Where the lanes at the car point, over the frames (sample pixels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CarVanishingPoint {
    pub vp: (f64, f64),
    /// Median absolute deviations of the frames' columns and horizon rows.
    pub spread: (f64, f64),
    /// Frames it is the mean of.
    pub frames: usize,
}

/// The view's vanishing point from the lanes at the car: where the kept frames' lanes point
/// there ([`car_direction`], each traced from row `bottom` around that frame's own pair of
/// lines), with the consensus's horizon to start from. The column is the mean of the frames
/// that agree, not their median: a driver weaves about the lane's direction, and over a part of
/// a weave the median is the heading of the longer half, the mean the direction itself
/// (measured on the synthetic drives: a median 3.5 px of 800 off, the mean 0.0-0.6). `None`
/// with fewer than [`MIN_FRAMES`].
pub(super) fn car_vanishing_point(
    samples: &[&LumaSample],
    pairs: &[Option<Pair>],
    c: &Consensus,
    bottom: f64,
) -> Option<CarVanishingPoint> {
    // Every frame whose pair is the consensus's lane (not the next one's after a lane change,
    // not a wrong pair) and meets near its vanishing point: the consensus's own tolerance
    // (three deviations of the pairs' vanishing points) leaves out the frames a bend or a weave
    // moved furthest, and with them one side of the weave.
    let lane = (c.xr - c.xl).max(1.0);
    let width = samples.first().map_or(0.0, |s| s.width as f64);
    let found: Vec<(f64, f64)> = pairs
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let p = (*p)?;
            let same_lane =
                (p.xl - c.xl).abs() <= 0.25 * lane && (p.xr - c.xr).abs() <= 0.25 * lane;
            let near_vp =
                (p.vp.0 - c.vp.0).abs() <= 0.06 * width && (p.vp.1 - c.vp.1).abs() <= 0.06 * width;
            if !(same_lane && near_vp) {
                return None;
            }
            let chord = |xb: f64| {
                let dxdy = (xb - p.vp.0) / (bottom - p.vp.1);
                (p.vp.0 - dxdy * p.vp.1, dxdy)
            };
            let d = car_direction(samples[i], [chord(p.xl), chord(p.xr)], c.vp.1, bottom)?;
            (d.rms_px <= MAX_RMS_PX).then_some((d.column, d.horizon))
        })
        .collect();
    if found.len() < MIN_FRAMES {
        return None;
    }
    let (mx, my) = (
        median(found.iter().map(|p| p.0)),
        median(found.iter().map(|p| p.1)),
    );
    let (dx, dy) = (
        median(found.iter().map(|p| (p.0 - mx).abs())),
        median(found.iter().map(|p| (p.1 - my).abs())),
    );
    // A weave spreads the columns evenly over its width; a frame far outside it is a wrong
    // trace (a line's neighbour followed, a car over it).
    let tol = |d: f64| (3.0 * 1.4826 * d).max(1.0);
    let inliers: Vec<(f64, f64)> = found
        .iter()
        .filter(|p| (p.0 - mx).abs() <= tol(dx) && (p.1 - my).abs() <= tol(dy))
        .copied()
        .collect();
    let n = inliers.len();
    if n < MIN_FRAMES {
        return None;
    }
    let mean = |f: fn(&(f64, f64)) -> f64| inliers.iter().map(f).sum::<f64>() / n as f64;
    Some(CarVanishingPoint {
        vp: (mean(|p| p.0), mean(|p| p.1)),
        spread: (dx, dy),
        frames: n,
    })
}

/// A frame whose rows lie further than this from the fitted lane (RMS, sample pixels) was not
/// traced cleanly (a clothoid the model does not hold on, a neighbour line in the band).
const MAX_RMS_PX: f64 = 1.5;
