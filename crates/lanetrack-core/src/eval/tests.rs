//! Scoring synthetic truth against itself and against known perturbations of it.

use super::records::{ReportRecord, TruthFrame};
use super::*;
use crate::synth::{udacity_camera, Generator, Scenario, SynthConfig, TruthRecord};

fn truth(scenario: Scenario, frames: u32) -> Vec<TruthRecord> {
    let mut cfg = SynthConfig::new(scenario);
    cfg.frames = frames;
    // Truth only: a quarter-size camera keeps the ray table cheap; geometry is unchanged.
    cfg.camera = udacity_camera().scaled_to(320, 180).unwrap().0;
    let g = Generator::new(cfg).unwrap();
    (0..frames).map(|f| g.truth(f)).collect()
}

fn score(report: &[ReportRecord], truth: &[TruthRecord]) -> EvalSummary {
    let t: Vec<TruthFrame> = truth.iter().map(TruthFrame::from).collect();
    evaluate(report, &t)
}

/// The report a perfect pipeline would write for this truth.
fn perfect(truth: &[TruthRecord]) -> Vec<ReportRecord> {
    truth
        .iter()
        .map(|t| ReportRecord {
            frame: t.frame,
            pts_s: Some(t.pts_s),
            detected: true,
            radius_m: t.radius_m,
            offset_m: Some(t.offset_m),
            lane_width_m: Some(t.lane_width_m),
            h_samples: t.h_samples.clone(),
            lanes: t.lanes.clone(),
            status: None,
            confidence: None,
        })
        .collect()
}

#[test]
fn truth_against_itself_is_perfect() {
    let t = truth(Scenario::Sharp, 250);
    let s = score(&perfect(&t), &t);
    assert_eq!(s.detection_rate, 1.0);
    assert_eq!(s.offset_rms_m, Some(0.0));
    assert_eq!(s.offset_p95_m, Some(0.0));
    assert_eq!(s.curvature_rms_per_m, Some(0.0));
    assert_eq!(s.radius_rel_err_median, Some(0.0));
    assert!(s.radius_frames > 100);
    assert_eq!(
        (s.tusimple.accuracy, s.tusimple.fp, s.tusimple.fn_rate),
        (1.0, 0.0, 0.0)
    );
    assert!(s.tusimple.counts.truth_points > 1000);
    let p = s.pixel;
    assert_eq!(
        (p.precision, p.recall, p.f1, p.iou, p.dice),
        (1.0, 1.0, 1.0, 1.0, 1.0)
    );
    assert!(s.pixel_counts.truth > 10_000);
    assert!(s.missing_in_report.is_empty() && s.extra_in_report.is_empty());
}

#[test]
fn offset_shift_shows_as_that_error() {
    let t = truth(Scenario::Gentle, 60);
    let mut r = perfect(&t);
    for x in &mut r {
        x.offset_m = x.offset_m.map(|o| o + 0.1);
    }
    let s = score(&r, &t);
    assert!((s.offset_rms_m.unwrap() - 0.1).abs() < 1e-9);
    assert!((s.offset_p95_m.unwrap() - 0.1).abs() < 1e-9);
    assert!((s.offset_mean_m.unwrap() - 0.1).abs() < 1e-9);
    assert_eq!(s.curvature_rms_per_m, Some(0.0));
}

#[test]
fn radius_and_curvature_errors() {
    let t = truth(Scenario::Gentle, 60);
    let mut r = perfect(&t);
    for x in &mut r {
        x.radius_m = x.radius_m.map(|v| 2.0 * v);
    }
    let s = score(&r, &t);
    // |2r - r| / |r| = 1; curvature halves: error 0.5 / 1000 m.
    assert!((s.radius_rel_err_median.unwrap() - 1.0).abs() < 1e-9);
    assert!((s.curvature_rms_per_m.unwrap() - 0.0005).abs() < 1e-6);
    // A straight report on a 1 km bend: the radius error is unbounded, the curvature error 1/1000.
    for x in &mut r {
        x.radius_m = None;
    }
    let s = score(&r, &t);
    assert_eq!(s.radius_rel_err_median, None);
    assert!((s.curvature_rms_per_m.unwrap() - 0.001).abs() < 1e-6);
}

#[test]
fn lane_points_shifted_30_px_score_zero() {
    let t = truth(Scenario::Straight, 30);
    let mut r = perfect(&t);
    // Each line moves 30 px outwards. (Moving both the same way would let the shifted left line
    // match the true right line near the horizon, where the lane is under 50 px wide: TuSimple
    // matches any predicted line to any true one.)
    for x in &mut r {
        for (lane, dir) in x.lanes.iter_mut().zip([-1.0, 1.0]) {
            for p in lane.iter_mut().filter(|p| **p >= 0.0) {
                *p += 30.0 * dir;
            }
        }
    }
    let s = score(&r, &t);
    assert_eq!(s.tusimple.accuracy, 0.0);
    assert_eq!((s.tusimple.fp, s.tusimple.fn_rate), (1.0, 1.0));
    // The claimed area contains the true one and is 60 px wider per row.
    let p = s.pixel;
    assert_eq!(p.recall, 1.0);
    assert!(
        p.precision > 0.3 && p.precision < 0.9,
        "precision {}",
        p.precision
    );
    assert_eq!(p.iou, p.precision);
    // Offset is untouched by lane points.
    assert_eq!(s.offset_rms_m, Some(0.0));
}

#[test]
fn lane_points_shifted_10_px_still_match() {
    let t = truth(Scenario::Straight, 30);
    let mut r = perfect(&t);
    for x in &mut r {
        for p in x.lanes[0].iter_mut().filter(|p| **p >= 0.0) {
            *p -= 10.0;
        }
    }
    let s = score(&r, &t);
    assert_eq!(
        (s.tusimple.accuracy, s.tusimple.fp, s.tusimple.fn_rate),
        (1.0, 0.0, 0.0)
    );
    // The left edge moved out by 10 px: everything true is found, some extra area claimed.
    assert_eq!(s.pixel.recall, 1.0);
    assert!(s.pixel.precision < 1.0);
}

#[test]
fn missing_undetected_and_extra_frames_are_misses_not_crashes() {
    let t = truth(Scenario::Straight, 20);
    let mut r = perfect(&t);
    // Frames 0..5 undetected, 5..10 absent, plus a frame the truth does not have.
    for x in &mut r[..5] {
        x.detected = false;
    }
    r.drain(5..10);
    r.push(ReportRecord {
        frame: 99,
        detected: true,
        ..Default::default()
    });
    let s = score(&r, &t);
    assert_eq!(s.detection_rate, 0.5);
    assert_eq!(s.missing_in_report, vec![5, 6, 7, 8, 9]);
    assert_eq!(s.extra_in_report, vec![99]);
    assert_eq!(s.frames_measured, 10);
    assert!((s.tusimple.accuracy - 0.5).abs() < 0.05);
    assert!((s.tusimple.fn_rate - 0.5).abs() < 1e-9);
    assert_eq!(s.tusimple.fp, 0.0);
    assert!((s.pixel.recall - 0.5).abs() < 0.05 && s.pixel.precision == 1.0);
}

#[test]
fn summary_json_has_the_documented_keys() {
    let t = truth(Scenario::Straight, 3);
    let v = serde_json::to_value(score(&perfect(&t), &t)).unwrap();
    for key in [
        "detection_rate",
        "offset_rms_m",
        "offset_p95_m",
        "curvature_rms_per_m",
        "radius_rel_err_median",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in ["accuracy", "fp", "fn"] {
        assert!(v["tusimple"].get(key).is_some(), "missing tusimple.{key}");
    }
    for key in ["precision", "recall", "f1", "iou", "dice"] {
        assert!(v["pixel"].get(key).is_some(), "missing pixel.{key}");
    }
    // Straight road: no radius to score.
    assert_eq!(v["radius_rel_err_median"], serde_json::Value::Null);
}

#[test]
fn truth_jsonl_round_trips_through_the_reader() {
    let t = truth(Scenario::Dropout, 5);
    let dir = tempfile::tempdir().unwrap();
    let (tp, rp) = (dir.path().join("t.jsonl"), dir.path().join("r.jsonl"));
    let lines = |v: Vec<String>| v.join("\n") + "\n";
    std::fs::write(
        &tp,
        lines(
            t.iter()
                .map(|x| serde_json::to_string(x).unwrap())
                .collect(),
        ),
    )
    .unwrap();
    std::fs::write(
        &rp,
        lines(
            perfect(&t)
                .iter()
                .map(|x| serde_json::to_string(x).unwrap())
                .collect(),
        ),
    )
    .unwrap();
    let s = evaluate_files(&rp, &tp).unwrap();
    assert_eq!(s.tusimple.accuracy, 1.0);
    let empty = dir.path().join("empty.jsonl");
    std::fs::write(&empty, "").unwrap();
    let e = evaluate_files(&rp, &empty).unwrap_err().to_string();
    assert!(e.contains("empty.jsonl") && e.contains("no frames"), "{e}");
}

#[test]
fn full_resolution_lanes_shifted_30_px_the_same_way_score_zero() {
    // At 1280x720 the lane is at least 56 px wide at the first sample row, so a 30 px shift of
    // both lines cannot land within 20 px of the other line.
    let mut cfg = SynthConfig::new(Scenario::Gentle);
    cfg.frames = 10;
    let g = Generator::new(cfg).unwrap();
    let t: Vec<TruthRecord> = (0..10).map(|f| g.truth(f)).collect();
    let mut r = perfect(&t);
    for x in &mut r {
        for p in x.lanes.iter_mut().flatten().filter(|p| **p >= 0.0) {
            *p += 30.0;
        }
    }
    let s = score(&r, &t);
    assert_eq!(s.tusimple.accuracy, 0.0);
    assert_eq!((s.tusimple.fp, s.tusimple.fn_rate), (1.0, 1.0));
    assert!(s.pixel.iou > 0.5 && s.pixel.iou < 1.0);
}
