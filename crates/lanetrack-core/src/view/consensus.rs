//! What the sampled frames agree on: each frame's pair of lane lines, the consensus of the
//! pairs (the frames that disagree left out), and the view's vanishing point from the kept
//! frames' lanes at the car ([`super::ridge`]).

use super::ridge::{car_direction, CarDirection};
use super::types::{LumaSample, MIN_FRAMES};
use crate::hough::Line;
use crate::stats::{median, MAD_TO_SIGMA};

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
    let tol = |d: f64| (3.0 * MAD_TO_SIGMA * d).clamp(0.015 * width, 0.06 * width);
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

/// Where the lanes at the car point, over the frames (sample pixels).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct CarVanishingPoint {
    pub vp: (f64, f64),
    /// Median absolute deviations of the frames' columns and horizon rows.
    pub spread: (f64, f64),
    /// Frames it is the mean of.
    pub frames: usize,
    /// Those frames' traced lanes, by sample (`None` for the samples left out): where each
    /// sample's lines really are, bend and weave included (the dashes are read along them).
    pub traces: Vec<Option<CarDirection>>,
}

/// The view's vanishing point from the lanes at the car: where the sampled frames' lanes point
/// there ([`car_direction`], each traced from row `bottom` around that frame's own lines), with
/// the consensus's horizon to start from. The column is the mean of the frames that agree, not
/// their median: a driver weaves about the lane's direction, and over a part of a weave the
/// median is the heading of the longer half, the mean the direction itself (measured on the
/// synthetic drives: a median 3.5 px of 800 off, the mean 0.0-0.6). `None` with fewer than
/// [`MIN_FRAMES`].
///
/// A mean over the weave is only the lane's direction if the frames are not chosen by it, so
/// every frame is traced that shows the consensus's lane, not only those whose two lines the
/// line finder found ([`frame_chords`]). A dashed line seen small (a camera high up, a long
/// lens) is missed by the line finder in many frames, depending on where its dashes fall, and
/// those need not be spread over the weave: on a 5 s synthetic drive (1280x720, 1600 px, 1.8 m
/// up) it found both lines in 15 of 25 samples, and with the cut by column below the mean was
/// 8.9 px left of the car's axis (a 1 km bend tracked as 1.2 km); every sample traced and no cut
/// by column, 1.2 px.
pub(super) fn car_vanishing_point(
    samples: &[&LumaSample],
    pairs: &[Option<Pair>],
    lines: &[[Option<Line>; 2]],
    c: &Consensus,
    bottom: f64,
) -> Option<CarVanishingPoint> {
    let found: Vec<(usize, CarDirection)> = samples
        .iter()
        .enumerate()
        .filter_map(|(i, s)| {
            let own = pairs.get(i).copied().flatten();
            let found = lines.get(i).copied().unwrap_or([None; 2]);
            let chords = frame_chords(own, found, c, bottom, s.width as f64)?;
            let d = car_direction(s, chords, c.vp.1, bottom)?;
            (d.rms_px <= MAX_RMS_PX).then_some((i, d))
        })
        .collect();
    if found.len() < MIN_FRAMES {
        return None;
    }
    let (mx, my) = (
        median(found.iter().map(|(_, d)| d.column)),
        median(found.iter().map(|(_, d)| d.horizon)),
    );
    let (dx, dy) = (
        median(found.iter().map(|(_, d)| (d.column - mx).abs())),
        median(found.iter().map(|(_, d)| (d.horizon - my).abs())),
    );
    let rms = median(found.iter().map(|(_, d)| d.rms_px));
    let lane = |d: &CarDirection| (d.b[0] != 0.0 && d.b[1] != 0.0).then(|| d.b[1] - d.b[0]);
    let lane_b = median(found.iter().filter_map(|(_, d)| lane(d)));
    let width = samples.first().map_or(0.0, |s| s.width as f64);
    // A wrong trace (a line's neighbour followed, a car over it) shows in what is the same in
    // every frame of one camera: the horizon, the lane's width in `B` (the lane's width over the
    // camera's height), and how cleanly the rows fit. Not in the column: that is the weave
    // itself, which on a short drive is not spread evenly about the lane (a 5 s synthetic drive
    // turned up to 28 px right of it for 1.6 s, up to 18 px left for the rest), and a cut at
    // three deviations of the columns left out the right-turned side (6 of 25 samples: the
    // mean 9.8 px left of the lane at 1600 px focal length, 7.8 px of it from the cut).
    let tol = |d: f64| (3.0 * MAD_TO_SIGMA * d).max(1.0);
    let inliers: Vec<&(usize, CarDirection)> = found
        .iter()
        .filter(|(_, d)| {
            (d.horizon - my).abs() <= tol(dy)
                && d.rms_px <= RMS_FACTOR * rms.max(MIN_RMS_PX)
                && lane(d).is_none_or(|l| (l - lane_b).abs() <= LANE_TOLERANCE * lane_b.abs())
                && (d.column - mx).abs() <= NEAR_VP_SHARE * width
        })
        .collect();
    let n = inliers.len();
    if n < MIN_FRAMES {
        return None;
    }
    let mean =
        |f: fn(&CarDirection) -> f64| inliers.iter().map(|(_, d)| f(d)).sum::<f64>() / n as f64;
    let mut traces = vec![None; samples.len()];
    for &&(i, d) in &inliers {
        traces[i] = Some(d);
    }
    Some(CarVanishingPoint {
        vp: (mean(|d| d.column), mean(|d| d.horizon)),
        spread: (dx, dy),
        frames: n,
        traces,
    })
}

/// A frame's trace fits its rows this many times worse (RMS) than the frames' median, or
/// worse: a wrong trace (measured: 1.38 px against a median 0.12 on a clean synthetic drive).
const RMS_FACTOR: f64 = 4.0;
/// The median RMS is taken as at least this (sample pixels): paint's own noise on a clean road.
const MIN_RMS_PX: f64 = 0.1;
/// A frame's lane width `B_right - B_left` differs from the frames' median by more than this
/// share: a neighbour's line followed (one lane more is 100 %). The frames of a synthetic drive
/// agree within 0.3 %; real footage spreads more (challenge_video's, with its lens distortion
/// left in and the car bouncing, ±15 %, and a 5 % limit left out half of its good frames).
const LANE_TOLERANCE: f64 = 0.25;

/// Straight lines `(x0, dxdy)` near one frame's two lane lines to trace them along: its own pair
/// where that is the consensus's lane (not the next one's after a lane change, not a wrong
/// pair) and meets near its vanishing point; else the one line the line finder found that is
/// one of the consensus's (crossing row `bottom` within a quarter lane of it, and the horizon
/// within the pairs' largest tolerance of its column), with the other line through the same
/// point of the horizon, a consensus lane away at `bottom`: a weave turns both lines about the
/// same point of the horizon and moves both alike at the near edge. `None` when neither is.
fn frame_chords(
    own: Option<Pair>,
    found: [Option<Line>; 2],
    c: &Consensus,
    bottom: f64,
    width: f64,
) -> Option<[(f64, f64); 2]> {
    let lane = (c.xr - c.xl).max(1.0);
    let near_vp = |vp: (f64, f64)| {
        (vp.0 - c.vp.0).abs() <= NEAR_VP_SHARE * width
            && (vp.1 - c.vp.1).abs() <= NEAR_VP_SHARE * width
    };
    let through = |top: (f64, f64), xb: f64| {
        let dxdy = (xb - top.0) / (bottom - top.1);
        (top.0 - dxdy * top.1, dxdy)
    };
    if let Some(p) = own {
        let same_lane = (p.xl - c.xl).abs() <= 0.25 * lane && (p.xr - c.xr).abs() <= 0.25 * lane;
        if same_lane && near_vp(p.vp) {
            return Some([through(p.vp, p.xl), through(p.vp, p.xr)]);
        }
    }
    let at_consensus = [c.xl, c.xr];
    let (side, line) = found.iter().enumerate().find_map(|(side, l)| {
        let l = (*l)?;
        let agrees = (l.x_at(bottom) - at_consensus[side]).abs() <= 0.25 * lane
            && near_vp((l.x_at(c.vp.1), c.vp.1));
        agrees.then_some((side, l))
    })?;
    let top = (line.x_at(c.vp.1), c.vp.1);
    let xb = line.x_at(bottom);
    let other = if side == 0 { xb + lane } else { xb - lane };
    let chords = [through(top, xb), through(top, other)];
    Some(if side == 0 {
        chords
    } else {
        [chords[1], chords[0]]
    })
}

/// A frame's lines must meet within this share of the width of the consensus's vanishing point.
const NEAR_VP_SHARE: f64 = 0.06;

/// A frame whose rows lie further than this from the fitted lane (RMS, sample pixels) was not
/// traced cleanly (a clothoid the model does not hold on, a neighbour line in the band).
const MAX_RMS_PX: f64 = 1.5;
