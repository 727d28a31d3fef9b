//! `lanetrack eval` end to end: synthetic truth scored against a perturbed, incomplete report.

use assert_cmd::Command;
use lanetrack::eval::records::ReportRecord;
use lanetrack::synth::{udacity_camera, Generator, Scenario, SynthConfig};
use predicates::str::contains;

fn write_jsonl<T: serde::Serialize>(path: &std::path::Path, recs: &[T]) {
    let text: String = recs
        .iter()
        .map(|r| serde_json::to_string(r).unwrap() + "\n")
        .collect();
    std::fs::write(path, text).unwrap();
}

#[test]
fn eval_scores_a_report_and_writes_json() {
    let mut cfg = SynthConfig::new(Scenario::Gentle);
    cfg.frames = 20;
    cfg.camera = udacity_camera().scaled_to(320, 180).unwrap().0;
    let g = Generator::new(cfg).unwrap();
    let truth: Vec<_> = (0..20).map(|f| g.truth(f)).collect();
    // The report a perfect pipeline would write, then perturbed.
    let mut report: Vec<ReportRecord> = truth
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
        .collect();
    for r in &mut report {
        r.offset_m = r.offset_m.map(|o| o - 0.25);
    }
    report.truncate(18);

    let dir = tempfile::tempdir().unwrap();
    let (tp, rp, jp) = (
        dir.path().join("truth.jsonl"),
        dir.path().join("report.jsonl"),
        dir.path().join("scores.json"),
    );
    write_jsonl(&tp, &truth);
    write_jsonl(&rp, &report);
    Command::cargo_bin("lanetrack")
        .unwrap()
        .args(["eval", "--report"])
        .arg(&rp)
        .arg("--truth")
        .arg(&tp)
        .arg("--json")
        .arg(&jp)
        .assert()
        .success()
        .stdout(contains("missing in report: 18, 19"))
        .stdout(contains("detection rate:   0.900"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&jp).unwrap()).unwrap();
    assert!((v["offset_rms_m"].as_f64().unwrap() - 0.25).abs() < 1e-9);
    assert!((v["tusimple"]["fn"].as_f64().unwrap() - 0.1).abs() < 1e-9);
    assert_eq!(v["pixel"]["precision"].as_f64(), Some(1.0));
}

#[test]
fn eval_names_the_unreadable_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.jsonl");
    Command::cargo_bin("lanetrack")
        .unwrap()
        .args(["eval", "--report"])
        .arg(&missing)
        .arg("--truth")
        .arg(&missing)
        .assert()
        .code(1)
        .stderr(contains("nope.jsonl"));
}
