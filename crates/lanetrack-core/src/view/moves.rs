//! Whether the camera moved for good during a file (knocked, remounted, or the next file of a
//! concatenation from another car): from the samples' own vanishing points in time order, the
//! places where the vanishing point jumps and then stays at its new place.
//!
//! One camera's vanishing point wanders with bends, hills, braking and wrong pairs of lines, but
//! around one place; a camera that moved has a second place. A split of the samples into a
//! before and an after is a move when the two sides' medians lie far apart (further than any
//! mount's wander: [`MOVE_SHARE`] of the width, and [`SPREAD_FACTOR`] times either side's own
//! spread), when more than three quarters of each side lie nearer its own median than the
//! other's (so it is two places, not one smear), and when each side has [`MIN_RUN`] samples over
//! at least [`MIN_STAY_S`] (a lane change or a long bend comes back; a move stays). Binary
//! segmentation finds more than one move: each side of an accepted split is searched again. A
//! split is only accepted when both sides are tight, so of two moves in one file both are found
//! only when the first split leaves each side tight (one move much larger, or far apart in time);
//! otherwise neither is, and the file keeps one view, as it did before this check.

use crate::stats::{median, MAD_TO_SIGMA};

/// The least distance between the two sides' median vanishing points, as a share of the frame
/// width: 5 % is 64 px at 1280 (3.3° of yaw with the Udacity camera's 1156 px focal length).
/// On footage from one mount the best split's medians lie 6-29 px apart (project_video, the
/// sample, challenge, `solidWhiteRight`); winding roads reach 95-182 px (harder_challenge, the
/// synthetic `curvy`), and are stopped by [`SPREAD_FACTOR`] and the three-quarters rule instead
/// (numbers in docs/accuracy.md).
pub const MOVE_SHARE: f64 = 0.05;
/// The distance must also be this many times either side's own spread (1.4826 · median absolute
/// deviation, x and y together): a wandering mount with a wide spread needs a larger jump.
pub const SPREAD_FACTOR: f64 = 4.0;
/// Samples with a vanishing point on each side of a move, at least.
pub const MIN_RUN: usize = 4;
/// Seconds from the first to the last of those samples on each side, at least.
pub const MIN_STAY_S: f64 = 1.5;
/// Share of each side's samples nearer its own median than the other side's: more than this.
const STAY_SHARE: f64 = 0.75;

/// One move: where the samples split, and how far the vanishing point went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Move {
    /// The first sample after the move (an index into the samples given).
    pub at: usize,
    /// The sample times between which it happened: the last sample with a vanishing point
    /// before it and the first after it.
    pub between_s: (f64, f64),
    /// The after side's median vanishing point minus the before side's, frame pixels.
    pub shift_px: (f64, f64),
}

/// The moves among `vps` (each sample's vanishing point, frame pixels, `None` where it showed no
/// lane), taken at `times` (seconds, increasing), for frames `width` pixels wide; in order.
pub fn find_moves(vps: &[Option<(f64, f64)>], times: &[f64], width: usize) -> Vec<Move> {
    let mut found = Vec::new();
    split(
        vps,
        times,
        width as f64,
        0,
        vps.len().min(times.len()),
        &mut found,
    );
    found.sort_by_key(|m| m.at);
    found
}

/// The best move inside `a..b`, if there is one, then the moves on either side of it.
fn split(
    vps: &[Option<(f64, f64)>],
    times: &[f64],
    width: f64,
    a: usize,
    b: usize,
    found: &mut Vec<Move>,
) {
    let seen: Vec<(usize, (f64, f64))> = (a..b).filter_map(|i| vps[i].map(|v| (i, v))).collect();
    if seen.len() < 2 * MIN_RUN {
        return;
    }
    // Split before the k-th sample with a vanishing point, where the two sides fit their own
    // medians best (least total distance to them). The distance between the medians alone is
    // nearly flat near the true split (a few samples of the other mount move a median little),
    // so it would place the move a few samples off.
    let cost = |k: usize| {
        let (before, after) = seen.split_at(k);
        let (cb, ca) = (centre(before), centre(after));
        before.iter().map(|(_, v)| distance(*v, cb)).sum::<f64>()
            + after.iter().map(|(_, v)| distance(*v, ca)).sum::<f64>()
    };
    let Some(k) = (MIN_RUN..=seen.len() - MIN_RUN).min_by(|&i, &j| cost(i).total_cmp(&cost(j)))
    else {
        return;
    };
    let (before, after) = seen.split_at(k);
    let (cb, ca) = (centre(before), centre(after));
    let d = distance(cb, ca);
    let floor = (MOVE_SHARE * width)
        .max(SPREAD_FACTOR * spread(before, cb))
        .max(SPREAD_FACTOR * spread(after, ca));
    let span = |s: &[(usize, (f64, f64))]| times[s[s.len() - 1].0] - times[s[0].0];
    let stays = |s: &[(usize, (f64, f64))], own: (f64, f64), other: (f64, f64)| {
        let near = s
            .iter()
            .filter(|(_, v)| distance(*v, own) < distance(*v, other))
            .count();
        near as f64 > STAY_SHARE * s.len() as f64
    };
    let moved = d >= floor
        && span(before) >= MIN_STAY_S
        && span(after) >= MIN_STAY_S
        && stays(before, cb, ca)
        && stays(after, ca, cb);
    if !moved {
        return;
    }
    let (last, first) = (before[before.len() - 1].0, after[0].0);
    found.push(Move {
        at: first,
        between_s: (times[last], times[first]),
        shift_px: (ca.0 - cb.0, ca.1 - cb.1),
    });
    split(vps, times, width, a, first, found);
    split(vps, times, width, first, b, found);
}

/// The median vanishing point of `s`.
fn centre(s: &[(usize, (f64, f64))]) -> (f64, f64) {
    (
        median(s.iter().map(|(_, v)| v.0)),
        median(s.iter().map(|(_, v)| v.1)),
    )
}

/// How widely `s` spreads about `c`: 1.4826 · median absolute deviation (a standard deviation
/// for normal scatter), x and y together.
fn spread(s: &[(usize, (f64, f64))], c: (f64, f64)) -> f64 {
    let dx = median(s.iter().map(|(_, v)| (v.0 - c.0).abs()));
    let dy = median(s.iter().map(|(_, v)| (v.1 - c.1).abs()));
    MAD_TO_SIGMA * dx.hypot(dy)
}

fn distance(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` samples a second apart around `at`, wobbling by a few pixels, some without a lane.
    fn run(at: (f64, f64), n: usize, wobble: f64) -> Vec<Option<(f64, f64)>> {
        (0..n)
            .map(|i| {
                let w = wobble * [0.0, 1.0, -1.0, 0.5, -0.5][i % 5];
                (i % 7 != 6).then_some((at.0 + w, at.1 - w))
            })
            .collect()
    }

    fn times(n: usize) -> Vec<f64> {
        (0..n).map(|i| i as f64).collect()
    }

    #[test]
    fn a_steady_camera_has_not_moved() {
        let vps = run((640.0, 420.0), 24, 20.0);
        assert!(find_moves(&vps, &times(24), 1280).is_empty());
    }

    #[test]
    fn a_knocked_camera_moved_once_between_the_right_samples() {
        let mut vps = run((640.0, 420.0), 12, 8.0);
        vps.extend(run((780.0, 380.0), 12, 8.0));
        let m = find_moves(&vps, &times(24), 1280);
        assert_eq!(m.len(), 1, "{m:?}");
        assert_eq!(m[0].at, 12);
        assert_eq!(m[0].between_s, (11.0, 12.0));
        assert!((m[0].shift_px.0 - 140.0).abs() < 10.0, "{m:?}");
        assert!((m[0].shift_px.1 + 40.0).abs() < 10.0, "{m:?}");
    }

    #[test]
    fn two_moves_far_apart_in_time_are_two() {
        // Binary segmentation: the first split must be clean on both sides (see the module's
        // header), so the later move here is small beside the first and the stretches long.
        let mut vps = run((640.0, 420.0), 12, 3.0);
        vps.extend(run((900.0, 420.0), 24, 3.0));
        vps.extend(run((990.0, 420.0), 12, 3.0));
        let at: Vec<usize> = find_moves(&vps, &times(48), 1280)
            .iter()
            .map(|m| m.at)
            .collect();
        assert_eq!(at, [12, 36]);
    }

    #[test]
    fn an_excursion_that_comes_back_is_no_move() {
        // A long bend or a lane change: five samples away, then back.
        let mut vps = run((640.0, 420.0), 10, 5.0);
        vps.extend(run((760.0, 420.0), 5, 5.0));
        vps.extend(run((640.0, 420.0), 10, 5.0));
        assert!(find_moves(&vps, &times(25), 1280).is_empty());
    }

    #[test]
    fn a_jump_smaller_than_the_threshold_is_no_move() {
        let mut vps = run((640.0, 420.0), 12, 2.0);
        vps.extend(run((640.0 + 0.9 * MOVE_SHARE * 1280.0, 420.0), 12, 2.0));
        assert!(find_moves(&vps, &times(24), 1280).is_empty());
    }

    #[test]
    fn the_last_few_samples_are_not_enough_to_call_a_move() {
        let mut vps = run((640.0, 420.0), 21, 5.0);
        vps.extend([Some((900.0, 420.0)); MIN_RUN - 1]);
        assert!(find_moves(&vps, &times(24), 1280).is_empty());
    }
}
