//! Scenario tests: synthetic drives with known truth through the whole tracker.
//!
//! Run with `--nocapture` to see the measured figures.
//!
//! Over 600 lines: one scenario per test, each a few dozen lines of set-up and assertions that
//! read best side by side.

use proptest::prelude::*;

use super::model::{CENTRE, N};
use super::sim::{generate, Scenario, SimFrame};
use super::*;
use crate::rng::SplitMix64;

fn tracker() -> Tracker {
    Tracker::new(TrackerConfig::default(), BirdsEyeScale::UDACITY).unwrap()
}

fn run(frames: &[SimFrame]) -> (Tracker, Vec<TrackOutput>) {
    let mut t = tracker();
    let out = frames.iter().map(|f| t.step(f.pts_s, &f.obs)).collect();
    (t, out)
}

fn rms(errors: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = errors.fold((0.0, 0usize), |(s, n), e| (s + e * e, n + 1));
    assert!(n > 0, "no samples");
    (sum / n as f64).sqrt()
}

/// Raw and filtered RMS errors of offset and curvature over frames where both exist, after
/// `warmup` frames.
struct Errors {
    raw_offset: f64,
    filtered_offset: f64,
    raw_curvature: f64,
    filtered_curvature: f64,
}

fn errors(frames: &[SimFrame], out: &[TrackOutput], warmup: usize) -> Errors {
    let scale = BirdsEyeScale::UDACITY;
    let pairs: Vec<_> = frames
        .iter()
        .zip(out)
        .skip(warmup)
        .filter_map(|(f, o)| {
            let (l, r) = (f.obs.left?, f.obs.right?);
            let raw = RawGeometry::from_pair(&l.fit, &r.fit, &scale);
            Some((f.truth, raw, o.offset_m?, o.curvature_per_m?))
        })
        .collect();
    Errors {
        raw_offset: rms(pairs.iter().map(|(t, r, _, _)| r.offset_m() - t.offset_m)),
        filtered_offset: rms(pairs.iter().map(|(t, _, o, _)| o - t.offset_m)),
        raw_curvature: rms(pairs
            .iter()
            .map(|(t, r, _, _)| r.curvature_per_m() - t.curvature_per_m)),
        filtered_curvature: rms(pairs.iter().map(|(t, _, _, k)| k - t.curvature_per_m)),
    }
}

#[test]
fn filtered_offset_and_curvature_beat_raw_measurements_by_two() {
    let frames = generate(&Scenario::default(), &BirdsEyeScale::UDACITY);
    let (_, out) = run(&frames);
    let e = errors(&frames, &out, 25);
    eprintln!(
        "offset RMS raw {:.4} m filtered {:.4} m ({:.1}x); curvature RMS raw {:.2e} filtered {:.2e} /m ({:.1}x)",
        e.raw_offset,
        e.filtered_offset,
        e.raw_offset / e.filtered_offset,
        e.raw_curvature,
        e.filtered_curvature,
        e.raw_curvature / e.filtered_curvature
    );
    assert!(e.filtered_offset * 2.0 <= e.raw_offset);
    assert!(e.filtered_curvature * 2.0 <= e.raw_curvature);
    let tracking = out
        .iter()
        .filter(|o| o.status == TrackStatus::Tracking)
        .count();
    assert!(
        tracking > frames.len() - 30,
        "tracking on {tracking} frames"
    );
}

#[test]
fn several_seeds_all_beat_raw() {
    for seed in 2..7 {
        let frames = generate(
            &Scenario {
                seed,
                ..Scenario::default()
            },
            &BirdsEyeScale::UDACITY,
        );
        let (_, out) = run(&frames);
        let e = errors(&frames, &out, 25);
        assert!(e.filtered_offset * 2.0 <= e.raw_offset, "seed {seed}");
        assert!(e.filtered_curvature * 2.0 <= e.raw_curvature, "seed {seed}");
    }
}

#[test]
fn udacity_highway_radius_and_offset_are_realistic() {
    // A steady 1 km bend with the car drifting ±0.3 m: the filtered radius should sit near 1 km
    // and the offset within a few centimetres, as on the Udacity project video.
    let sc = Scenario {
        mean_curvature: 1e-3,
        ..Scenario::default()
    };
    let frames = generate(&sc, &BirdsEyeScale::UDACITY);
    let (_, out) = run(&frames);
    for (f, o) in frames.iter().zip(&out).skip(50) {
        let radius = o.radius_m.unwrap();
        let true_radius = 1.0 / f.truth.curvature_per_m;
        assert!(
            (radius - true_radius).abs() < 0.35 * true_radius,
            "frame {}: radius {radius} vs {true_radius}",
            f.index
        );
        assert!((o.offset_m.unwrap() - f.truth.offset_m).abs() < 0.1);
        assert!((o.lane_width_m.unwrap() - f.truth.state[model::WIDTH]).abs() < 0.15);
    }
}

#[test]
fn outlier_burst_is_rejected_not_averaged_in() {
    let burst = 300..315;
    let frames = generate(
        &Scenario {
            outliers: vec![burst.clone()],
            single_line_loss: 0.0,
            ..Scenario::default()
        },
        &BirdsEyeScale::UDACITY,
    );
    let (_, out) = run(&frames);
    let mut rejected_lines = 0;
    let mut worst = 0.0f64;
    for (f, o) in frames.iter().zip(&out).skip(burst.start).take(burst.len()) {
        for line in [o.left, o.right] {
            assert_ne!(line.verdict, LineVerdict::Accepted, "frame {}", f.index);
            rejected_lines += usize::from(line.verdict == LineVerdict::Rejected);
        }
        assert!(!o.measurement_accepted);
        assert_eq!(o.status, TrackStatus::Coasting);
        worst = worst.max((o.offset_m.unwrap() - f.truth.offset_m).abs());
    }
    eprintln!("outlier burst: {rejected_lines} lines rejected by the gate, worst offset error {worst:.3} m");
    assert!(rejected_lines > burst.len());
    assert!(worst < 0.2);
    // Back to tracking right after.
    assert!(out[burst.end + 1..burst.end + 10]
        .iter()
        .all(|o| o.status == TrackStatus::Tracking));
}

#[test]
fn one_bad_line_does_not_take_the_good_one_with_it() {
    let mut frames = generate(&Scenario::default(), &BirdsEyeScale::UDACITY);
    for f in &mut frames[200..260] {
        if let Some(l) = &mut f.obs.left {
            l.fit[2] += 150.0; // a kerb or a crack ~1 m off the real line
        }
    }
    let (_, out) = run(&frames);
    for (f, o) in frames.iter().zip(&out).skip(200).take(60) {
        if f.obs.left.is_some() {
            assert_eq!(o.left.verdict, LineVerdict::Rejected, "frame {}", f.index);
        }
        if f.obs.right.is_some() {
            assert_eq!(o.right.verdict, LineVerdict::Accepted, "frame {}", f.index);
            assert_eq!(o.status, TrackStatus::Tracking);
        }
        assert!((o.offset_m.unwrap() - f.truth.offset_m).abs() < 0.15);
    }
}

#[test]
fn coasting_through_a_one_second_dropout_stays_within_twenty_centimetres() {
    // The same 1 s gap (25 frames at 25 fps) placed at many points of the drive, so that it
    // falls on straight and curved road, on the car drifting out and turning back.
    let mut worst_all = 0.0f64;
    for start in (100..700).step_by(37) {
        let gap = start..start + 25;
        let frames = generate(
            &Scenario {
                dropouts: vec![gap.clone()],
                ..Scenario::default()
            },
            &BirdsEyeScale::UDACITY,
        );
        let (_, out) = run(&frames);
        let mut worst = 0.0f64;
        for (f, o) in frames.iter().zip(&out).skip(gap.start).take(gap.len()) {
            assert_eq!(o.status, TrackStatus::Coasting, "frame {}", f.index);
            assert!(o.innovation.is_none());
            worst = worst.max((o.offset_m.unwrap() - f.truth.offset_m).abs());
        }
        assert!(worst <= 0.2, "gap {gap:?}: worst offset error {worst}");
        worst_all = worst_all.max(worst);
        // Confidence falls while coasting and recovers after.
        assert!(out[gap.end - 1].confidence < 0.5 * out[gap.start - 1].confidence);
        assert_eq!(out[gap.end].status, TrackStatus::Tracking);
        assert!(
            out[gap.end + 25].confidence > 0.8,
            "{}",
            out[gap.end + 25].confidence
        );
    }
    eprintln!("1 s dropouts at 17 places: worst coasting offset error {worst_all:.3} m");
}

#[test]
fn dropouts_of_five_to_thirty_frames_never_lose_the_track() {
    let gaps = vec![100..105, 200..215, 300..330, 450..470, 600..608];
    let frames = generate(
        &Scenario {
            dropouts: gaps.clone(),
            ..Scenario::default()
        },
        &BirdsEyeScale::UDACITY,
    );
    let (_, out) = run(&frames);
    assert!(out[10..].iter().all(|o| o.status != TrackStatus::Lost));
    for g in gaps {
        let worst = out[g.clone()]
            .iter()
            .zip(&frames[g.clone()])
            .map(|(o, f)| (o.offset_m.unwrap() - f.truth.offset_m).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.25, "gap {g:?}: {worst}");
    }
}

#[test]
fn long_dropout_goes_lost_then_reacquires() {
    let gap = 200..300; // 4 s, beyond the 2 s coast timeout
    let frames = generate(
        &Scenario {
            dropouts: vec![gap.clone()],
            single_line_loss: 0.0,
            ..Scenario::default()
        },
        &BirdsEyeScale::UDACITY,
    );
    let mut t = tracker();
    let mut statuses = Vec::new();
    for f in &frames {
        let o = t.step(f.pts_s, &f.obs);
        if o.status == TrackStatus::Lost {
            assert!(o.offset_m.is_none() && o.fit.is_none() && o.radius_m.is_none());
            assert_eq!(o.confidence, 0.0);
            assert!(t.wants_full_search());
            assert!(t.search_seed(f.pts_s + 0.04).is_none());
        }
        statuses.push(o.status);
    }
    let lost_at = statuses
        .iter()
        .position(|s| *s == TrackStatus::Lost)
        .unwrap();
    // Lost once 2 s have passed without an accepted line (50 frames into the gap).
    assert!(
        (gap.start + 49..=gap.start + 52).contains(&lost_at),
        "lost at {lost_at}"
    );
    assert!(statuses[gap.start..lost_at]
        .iter()
        .all(|s| *s == TrackStatus::Coasting));
    // The first frame after the gap starts a new track, confirmed after `confirm_frames`.
    assert_eq!(statuses[gap.end], TrackStatus::Acquiring);
    assert_eq!(statuses[gap.end + 1], TrackStatus::Acquiring);
    assert_eq!(statuses[gap.end + 2], TrackStatus::Tracking);
    assert!(!t.wants_full_search());
    assert!(t.search_seed(frames.last().unwrap().pts_s + 0.04).is_some());
}

#[test]
fn lane_change_is_relabelled_not_lost() {
    for (lanes, expected) in [(1.0, LaneChange::Right), (-1.0, LaneChange::Left)] {
        let frames = generate(
            &Scenario {
                lane_change: Some((8.0, 4.0, lanes)),
                single_line_loss: 0.0,
                ..Scenario::default()
            },
            &BirdsEyeScale::UDACITY,
        );
        let (_, out) = run(&frames);
        let changes: Vec<_> = out
            .iter()
            .enumerate()
            .filter_map(|(i, o)| o.lane_change.map(|c| (i, c)))
            .collect();
        let crossing = frames
            .windows(2)
            .position(|w| w[1].truth.lane != w[0].truth.lane)
            .unwrap()
            + 1;
        eprintln!("lane change at frame {crossing}, tracker reported {changes:?}");
        assert_eq!(changes.len(), 1);
        assert_eq!(changes[0].1, expected);
        assert!(changes[0].0.abs_diff(crossing) <= 1);
        let mut worst = 0.0f64;
        for (f, o) in frames.iter().zip(&out).skip(50) {
            assert!(o.status == TrackStatus::Tracking || o.status == TrackStatus::Coasting);
            let err = (o.offset_m.unwrap() - f.truth.offset_m).abs();
            assert!(
                err < 0.2,
                "frame {}: {:?} vs {}",
                f.index,
                o.offset_m,
                f.truth.offset_m
            );
            worst = worst.max(err);
        }
        eprintln!("lane change {expected:?}: worst offset error {worst:.3} m");
    }
}

#[test]
fn first_frames_acquire_then_track() {
    let frames = generate(
        &Scenario {
            single_line_loss: 0.0,
            ..Scenario::default()
        },
        &BirdsEyeScale::UDACITY,
    );
    let (_, out) = run(&frames[..5]);
    let s: Vec<_> = out.iter().map(|o| o.status).collect();
    use TrackStatus::*;
    assert_eq!(s, [Acquiring, Acquiring, Tracking, Tracking, Tracking]);
    assert!(out[0].offset_m.is_some());
    assert!(out[0].confidence < out[4].confidence);
}

#[test]
fn a_single_line_cannot_start_a_track() {
    let frames = generate(&Scenario::default(), &BirdsEyeScale::UDACITY);
    let mut t = tracker();
    let obs = LaneObservation {
        left: frames[0].obs.left,
        right: None,
    };
    let o = t.step(0.0, &obs);
    assert_eq!(o.status, TrackStatus::Acquiring);
    assert_eq!(o.left.verdict, LineVerdict::Unused);
    assert!(o.offset_m.is_none());
    assert!(t.wants_full_search());
}

#[test]
fn timestamps_that_repeat_go_back_or_jump_are_handled() {
    let frames = generate(&Scenario::default(), &BirdsEyeScale::UDACITY);
    let mut t = tracker();
    for f in &frames[..50] {
        t.step(f.pts_s, &f.obs);
    }
    let before = *t.belief().unwrap();
    // Same timestamp again and one from the past: no prediction, still a sane update.
    for pts in [frames[49].pts_s, 0.5, f64::NAN] {
        let o = t.step(pts, &frames[49].obs);
        assert_eq!(o.status, TrackStatus::Tracking, "pts {pts}");
        let b = t.belief().unwrap();
        assert!((b.x[CENTRE] - before.x[CENTRE]).abs() < 0.05);
    }
    // A ten-second gap: lost at once, not predicted across; the same frame restarts a track.
    let o = t.step(frames[49].pts_s + 10.0, &frames[50].obs);
    assert_eq!(o.status, TrackStatus::Acquiring);
    let o = t.step(frames[49].pts_s + 30.0, &LaneObservation::default());
    assert_eq!(o.status, TrackStatus::Lost);
}

#[test]
fn output_serialises_with_lowercase_status() {
    let frames = generate(&Scenario::default(), &BirdsEyeScale::UDACITY);
    let (_, out) = run(&frames[..3]);
    let json = serde_json::to_string(&out[2]).unwrap();
    assert!(json.contains("\"status\":\"tracking\""), "{json}");
    assert!(json.contains("\"verdict\":\"accepted\""), "{json}");
    let lost = tracker().step(0.0, &LaneObservation::default());
    let json = serde_json::to_value(&lost).unwrap();
    assert_eq!(json["offset_m"], serde_json::Value::Null);
    assert_eq!(json["status"], "acquiring");
}

/// Symmetric and positive definite, with a relative tolerance on the symmetry.
#[allow(non_snake_case)] // P as in the filter.
fn assert_spd(P: &nalgebra::SMatrix<f64, N, N>, step: usize) {
    let scale = P.amax();
    assert!(P.iter().all(|v| v.is_finite()), "step {step}: {P}");
    assert!(
        (P - P.transpose()).amax() <= 1e-12 * scale,
        "step {step}: not symmetric {P}"
    );
    assert!(
        P.cholesky().is_some(),
        "step {step}: not positive definite {P}"
    );
    let min_eig = P.symmetric_eigenvalues().min();
    assert!(min_eig > 0.0, "step {step}: eigenvalue {min_eig}");
}

/// A random observation: mostly near the truth, sometimes garbage, missing, or absurd.
fn random_line(rng: &mut SplitMix64, truth: &[f64; 3]) -> Option<LineObservation> {
    let p = rng.next_f64();
    let mut fit = *truth;
    if p < 0.1 {
        return None;
    } else if p < 0.75 {
        fit[2] += 5.0 * rng.normal();
        fit[1] += 0.01 * rng.normal();
        fit[0] += 1e-5 * rng.normal();
    } else if p < 0.9 {
        fit = [1e-3 * rng.normal(), rng.normal(), 640.0 * rng.next_f64()];
    } else {
        let magnitude = 10f64.powf(rng.next_f64() * 40.0 - 20.0);
        fit[(rng.next_u64() % 3) as usize] = magnitude * rng.normal();
    }
    Some(LineObservation {
        fit,
        pixels: (rng.next_u64() % 10_000) as usize,
        residual_px: 10.0 * rng.next_f64(),
    })
}

#[test]
fn covariance_stays_symmetric_positive_definite_over_100k_random_steps() {
    let frames = generate(&Scenario::default(), &BirdsEyeScale::UDACITY);
    let mut rng = SplitMix64::new(42);
    let mut t = tracker();
    let mut pts = 0.0;
    let mut with_belief = 0;
    for step in 0..100_000 {
        let f = &frames[step % frames.len()];
        // Mostly 25 fps, sometimes repeated, backwards, or long gaps.
        pts += match rng.next_u64() % 50 {
            0 => 0.0,
            1 => -0.2,
            2 => 0.5 + 3.0 * rng.next_f64(),
            _ => 0.02 + 0.04 * rng.next_f64(),
        };
        let obs = LaneObservation {
            left: random_line(&mut rng, &f.truth.fits.0),
            right: random_line(&mut rng, &f.truth.fits.1),
        };
        let o = t.step(pts, &obs);
        assert!((0.0..=1.0).contains(&o.confidence));
        if let Some(b) = t.belief() {
            with_belief += 1;
            assert_spd(&b.P, step);
        }
    }
    eprintln!("100k random steps: a track existed on {with_belief}");
    assert!(with_belief > 50_000);
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::num::f64::ANY,
        -1e3..1e3f64,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e300),
        Just(-1e300),
        Just(1e-300),
    ]
}

fn any_line() -> impl Strategy<Value = Option<LineObservation>> {
    prop::option::of(
        ([any_f64(), any_f64(), any_f64()], any::<usize>(), any_f64()).prop_map(
            |(fit, pixels, residual_px)| LineObservation {
                fit,
                pixels,
                residual_px,
            },
        ),
    )
}

fn all_finite(o: &TrackOutput) -> bool {
    let opt = |v: Option<f64>| v.is_none_or(f64::is_finite);
    let fit = |v: Option<[f64; 3]>| v.is_none_or(|f| f.iter().all(|c| c.is_finite()));
    o.confidence.is_finite()
        && opt(o.innovation)
        && opt(o.left.innovation)
        && opt(o.right.innovation)
        && fit(o.fit.map(|f| f.left))
        && fit(o.fit.map(|f| f.right))
        && opt(o.radius_m)
        && opt(o.curvature_per_m)
        && opt(o.offset_m)
        && opt(o.lane_width_m)
        && opt(o.offset_sigma_m)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Whatever arrives, and from whatever state, the tracker answers with finite numbers.
    #[test]
    fn never_produces_nan_or_infinity(
        warmup in 0usize..40,
        steps in prop::collection::vec((any_f64(), any_line(), any_line()), 1..30),
    ) {
        let frames = generate(&Scenario { frames: 40, ..Scenario::default() }, &BirdsEyeScale::UDACITY);
        let mut t = tracker();
        for f in &frames[..warmup] {
            t.step(f.pts_s, &f.obs);
        }
        let mut pts = warmup as f64 * 0.04;
        for (dt, left, right) in steps {
            pts += dt;
            let o = t.step(pts, &LaneObservation { left, right });
            prop_assert!(all_finite(&o), "{o:?}");
            if let Some(b) = t.belief() {
                prop_assert!(b.x.iter().chain(b.P.iter()).all(|v| v.is_finite()));
                prop_assert!(b.P.cholesky().is_some());
            }
        }
    }

    /// Non-finite lines are classed invalid before they reach the filter.
    #[test]
    fn non_finite_lines_are_invalid(bad in 0usize..4, value in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]) {
        let frames = generate(&Scenario { frames: 20, single_line_loss: 0.0, ..Scenario::default() }, &BirdsEyeScale::UDACITY);
        let mut t = tracker();
        for f in &frames[..19] {
            t.step(f.pts_s, &f.obs);
        }
        let mut obs = frames[19].obs;
        let left = obs.left.as_mut().unwrap();
        if bad < 3 { left.fit[bad] = value } else { left.residual_px = value }
        let o = t.step(frames[19].pts_s, &obs);
        prop_assert_eq!(o.left.verdict, LineVerdict::Invalid);
        prop_assert_eq!(o.right.verdict, LineVerdict::Accepted);
    }
}

#[test]
#[ignore = "tuning aid: prints worst coasting errors for a range of slope time constants"]
fn scan_coasting_error() {
    for tau in [0.5, 1.0, 2.0, 4.0, 1000.0] {
        let mut worst_all = 0.0f64;
        let mut sum = 0.0;
        let mut n = 0;
        let mut offset_ratio = f64::INFINITY;
        for seed in 1..4 {
            for start in (100..700).step_by(37) {
                let gap = start..start + 25;
                let frames = generate(
                    &Scenario {
                        seed,
                        dropouts: vec![gap],
                        ..Scenario::default()
                    },
                    &BirdsEyeScale::UDACITY,
                );
                let mut config = TrackerConfig::default();
                config.process.slope_time_constant_s = tau;
                let mut t = Tracker::new(config, BirdsEyeScale::UDACITY).unwrap();
                let out: Vec<_> = frames.iter().map(|f| t.step(f.pts_s, &f.obs)).collect();
                let worst = (start..start + 25)
                    .map(|i| (out[i].offset_m.unwrap() - frames[i].truth.offset_m).abs())
                    .fold(0.0, f64::max);
                worst_all = worst_all.max(worst);
                sum += worst;
                n += 1;
                let e = errors(&frames, &out, 25);
                offset_ratio = offset_ratio.min(e.raw_offset / e.filtered_offset);
            }
        }
        eprintln!(
            "tau {tau}: worst {worst_all:.3} mean worst {:.3} min offset ratio {offset_ratio:.2}",
            sum / n as f64
        );
    }
}

#[test]
fn an_unconfirmed_track_that_is_contradicted_restarts_from_the_new_pair() {
    let frames = generate(
        &Scenario {
            single_line_loss: 0.0,
            ..Scenario::default()
        },
        &BirdsEyeScale::UDACITY,
    );
    let mut t = tracker();
    // A first pair 1.5 m off to the left: plausible on its own, contradicted by what follows.
    let mut first = frames[0].obs;
    for line in [&mut first.left, &mut first.right] {
        line.as_mut().unwrap().fit[2] -= 1.5 / BirdsEyeScale::UDACITY.xm_per_px;
    }
    let o = t.step(0.0, &first);
    assert_eq!(o.status, TrackStatus::Acquiring);
    let o = t.step(frames[1].pts_s, &frames[1].obs);
    assert_eq!(o.status, TrackStatus::Acquiring);
    // Outside the gate of the first track, yet used: to start the second.
    let gate = TrackerConfig::default().gate_chi2.sqrt();
    assert!(o.left.innovation.unwrap() > gate && o.right.innovation.unwrap() > gate);
    assert!(o.measurement_accepted);
    assert_eq!(o.left.verdict, LineVerdict::Accepted);
    assert!((o.offset_m.unwrap() - frames[1].truth.offset_m).abs() < 0.05);
    let out: Vec<_> = frames[2..6]
        .iter()
        .map(|f| t.step(f.pts_s, &f.obs))
        .collect();
    assert_eq!(out[1].status, TrackStatus::Tracking);
}

#[test]
fn variable_frame_rate_still_filters() {
    // Drop frames at random so intervals vary from 40 ms to a few hundred: dt comes from pts.
    let frames = generate(&Scenario::default(), &BirdsEyeScale::UDACITY);
    let mut rng = SplitMix64::new(7);
    let kept: Vec<SimFrame> = frames
        .into_iter()
        .filter(|_| rng.next_f64() > 0.4)
        .collect();
    let (_, out) = run(&kept);
    let e = errors(&kept, &out, 25);
    eprintln!(
        "VFR: offset RMS raw {:.4} filtered {:.4}; curvature raw {:.2e} filtered {:.2e}",
        e.raw_offset, e.filtered_offset, e.raw_curvature, e.filtered_curvature
    );
    assert!(e.filtered_offset * 1.5 <= e.raw_offset);
    assert!(e.filtered_curvature * 2.0 <= e.raw_curvature);
}

#[test]
fn a_wrong_speed_assumption_costs_little() {
    // The tracker assumes 25 m/s; the car does 33 m/s (120 km/h).
    let frames = generate(
        &Scenario {
            speed_mps: 33.0,
            ..Scenario::default()
        },
        &BirdsEyeScale::UDACITY,
    );
    let (_, out) = run(&frames);
    let e = errors(&frames, &out, 25);
    assert!(e.filtered_offset * 2.0 <= e.raw_offset);
    assert!(e.filtered_curvature * 2.0 <= e.raw_curvature);
}

/// A drive whose first `wrong` frames show the lane shifted sideways by `shift_m` (a lock on
/// the wrong pair of lines: not a lane width away, so no lane change explains it), then the
/// true lane.
fn wrong_lock_then_truth(wrong: usize, shift_m: f64) -> Vec<SimFrame> {
    let scale = BirdsEyeScale::UDACITY;
    let shift_px = shift_m / scale.xm_per_px;
    let scenario = Scenario {
        single_line_loss: 0.0,
        ..Scenario::default()
    };
    let mut frames = generate(&scenario, &scale);
    for f in frames.iter_mut().take(wrong) {
        for line in [&mut f.obs.left, &mut f.obs.right].into_iter().flatten() {
            line.fit[2] -= shift_px;
        }
    }
    frames
}

/// First frame at or after `from` from which the filtered offset stays within `tol_m` of the
/// truth for the next 10 frames.
fn settled_at(frames: &[SimFrame], out: &[TrackOutput], from: usize, tol_m: f64) -> Option<usize> {
    (from..frames.len().saturating_sub(10)).find(|&i| {
        (i..i + 10).all(|j| {
            out[j]
                .offset_m
                .is_some_and(|o| (o - frames[j].truth.offset_m).abs() < tol_m)
        })
    })
}

#[test]
fn a_wrong_lock_is_given_up_within_a_second() {
    let wrong = 75; // three seconds locked 1.3 m to the left
    let frames = wrong_lock_then_truth(wrong, 1.3);
    let (_, out) = run(&frames);
    assert!(
        out[wrong - 1].status == TrackStatus::Tracking,
        "the wrong lane is tracked first"
    );
    let settled = settled_at(&frames, &out, wrong, 0.2).expect("never recovered");
    let restarted = out[wrong..]
        .iter()
        .position(|o| o.restarted)
        .map(|i| i + wrong);
    eprintln!("wrong lock ends at frame {wrong}; restarted at {restarted:?}, settled at {settled}");
    assert!(
        settled - wrong <= 25,
        "took {} frames (> 1 s at 25 fps) to leave the wrong lock",
        settled - wrong
    );
    assert!(restarted.is_some_and(|r| r < settled + 1));

    // Without the second hypothesis the same drive stays on the wrong lane for over a second:
    // the gate refuses the true lane, and coasting carries the wrong one on.
    let mut t = Tracker::new(
        TrackerConfig {
            switch_frames: 0,
            contradicted_after_s: 60.0,
            ..TrackerConfig::default()
        },
        BirdsEyeScale::UDACITY,
    )
    .unwrap();
    let out0: Vec<_> = frames.iter().map(|f| t.step(f.pts_s, &f.obs)).collect();
    let settled0 = settled_at(&frames, &out0, wrong, 0.2).unwrap_or(frames.len());
    assert!(
        settled0 - wrong > 25,
        "without switching it settled in {} frames: the test would not tell",
        settled0 - wrong
    );
}

#[test]
fn a_steady_true_lane_is_never_switched_away_from() {
    let frames = generate(&Scenario::default(), &BirdsEyeScale::UDACITY);
    let (_, out) = run(&frames);
    assert!(out.iter().all(|o| !o.restarted));
}

/// The wrong lock of the test above, then the true lane measured with a jitter of ±0.45 m from
/// frame to frame: too unsteady to win as a second hypothesis, but checked, and refused by the
/// wrong prediction every time. The track gives up within a second all the same, and is not
/// drawn again until the new start is confirmed.
#[test]
fn a_prediction_that_unsteady_checked_lanes_keep_refusing_is_given_up_within_a_second() {
    let wrong = 75;
    let mut frames = wrong_lock_then_truth(wrong, 1.3);
    let jitter_px = 0.45 / BirdsEyeScale::UDACITY.xm_per_px;
    for f in frames.iter_mut().skip(wrong) {
        let sign = if f.index % 2 == 0 { 1.0 } else { -1.0 };
        for line in [&mut f.obs.left, &mut f.obs.right].into_iter().flatten() {
            line.fit[2] += sign * jitter_px;
        }
    }
    let drive = |config: TrackerConfig| {
        let mut t = Tracker::new(config, BirdsEyeScale::UDACITY).unwrap();
        frames
            .iter()
            .map(|f| t.step(f.pts_s, &f.obs))
            .collect::<Vec<_>>()
    };
    let out = drive(TrackerConfig::default());
    assert_eq!(out[wrong - 1].status, TrackStatus::Tracking);
    let restart = out[wrong..]
        .iter()
        .position(|o| o.restarted)
        .expect("the refused prediction was never given up");
    eprintln!("restarted {restart} frames after the true lane came back");
    assert!(restart <= 25, "gave up after {restart} frames (> 1 s)");
    assert_eq!(
        out[wrong + restart].status,
        TrackStatus::Acquiring,
        "a new start is not drawn before it is confirmed"
    );

    // The second hypothesis alone does not do it: the jitter keeps it from agreeing with itself.
    let out = drive(TrackerConfig {
        contradicted_after_s: 60.0,
        ..TrackerConfig::default()
    });
    let restart = out[wrong..].iter().position(|o| o.restarted);
    assert!(
        restart.is_none_or(|r| r > 25),
        "restarted after {restart:?} frames without the rule: the test would not tell"
    );
}

#[test]
fn a_road_over_hills_keeps_its_width_and_offset() {
    // The view's pitch error swinging ±0.015 /m (a ±1.3° grade seen from 1.5 m): the lines
    // spread apart and close up by a third at the far edge. Tracked with the pitch, width and
    // offset stay true; without it (the pitch held at zero) the width follows the spread.
    let frames = generate(
        &Scenario {
            view_pitch_per_m: 0.015,
            single_line_loss: 0.0,
            ..Scenario::default()
        },
        &BirdsEyeScale::UDACITY,
    );
    let width_rms = |config: TrackerConfig| {
        let mut t = Tracker::new(config, BirdsEyeScale::UDACITY).unwrap();
        let out: Vec<_> = frames.iter().map(|f| t.step(f.pts_s, &f.obs)).collect();
        let width = rms(frames
            .iter()
            .zip(&out)
            .skip(50)
            .map(|(f, o)| o.lane_width_m.unwrap() - f.truth.state[model::WIDTH]));
        let offset = rms(frames
            .iter()
            .zip(&out)
            .skip(50)
            .map(|(f, o)| o.offset_m.unwrap() - f.truth.offset_m));
        (width, offset)
    };
    let with = width_rms(TrackerConfig::default());
    let mut flat = TrackerConfig::default();
    flat.process.pitch_psd = 1e-20;
    flat.initial.pitch_per_m = 1e-8;
    let without = width_rms(flat);
    assert!(with.0 < 0.05, "width RMS {} m with the pitch", with.0);
    assert!(with.1 < 0.05, "offset RMS {} m with the pitch", with.1);
    assert!(
        without.0 > 3.0 * with.0,
        "width RMS {without:?} without, {with:?} with"
    );
}

#[test]
fn a_lane_change_finished_in_a_dropout_is_not_coasted_as_the_cars_lane() {
    // The car moves one lane to the right over 12.2-13.4 s; the lines vanish half-way (less
    // than the coast timeout): the prediction carries the car across the old lane's line.
    let gap = 318..358;
    let frames = generate(
        &Scenario {
            dropouts: vec![gap.clone()],
            lane_change: Some((12.2, 1.2, 1.0)),
            ..Scenario::default()
        },
        &BirdsEyeScale::UDACITY,
    );
    let (_, out) = run(&frames);
    // Once across, a coasted lane is the one the car has left: metres from the truth. (On the
    // line itself, within 0.3 m of it, either lane is the car's.)
    let half = 0.5 * 3.7;
    let shown_wrong: Vec<usize> = frames[gap.clone()]
        .iter()
        .zip(&out[gap.clone()])
        .filter(|(f, o)| {
            o.status == TrackStatus::Coasting
                && f.truth.offset_m.abs() < half - 0.3
                && (o.offset_m.unwrap() - f.truth.offset_m).abs() > 1.0
        })
        .map(|(f, _)| f.index)
        .collect();
    assert!(
        shown_wrong.is_empty(),
        "coasted the old lane on {shown_wrong:?}"
    );
    assert!(out[gap.clone()]
        .iter()
        .any(|o| o.status == TrackStatus::Lost));
    // After the gap the new lane is acquired.
    assert!(out[gap.end + 25..]
        .iter()
        .all(|o| o.status == TrackStatus::Tracking));
}
