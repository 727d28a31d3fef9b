//! Issue 30: ordinary roads through cameras nobody tuned, with no flags. Each test renders a
//! scenario with `synth` through the untuned camera of the issue (1024x576, f 700 px, principal
//! point (500, 300), k1 −0.05, 1.55 m up, pitched 0.06 rad down, turned 0.025 rad right), runs
//! it with no camera and no config, and scores the report against the truth.

use std::path::Path;

use lanetrack::camera::{CameraFile, CameraModel};

/// The `scenario` drive (184 frames, `seed`) through the untuned camera, run with no flags:
/// `lanetrack eval`'s figures, and the frames shown tracking at confidence ≥ 0.5 whose offset or
/// lane width is more than 0.5 m from the truth (a confident wrong lane).
fn untuned(dir: &Path, scenario: &str, seed: u64) -> (serde_json::Value, usize) {
    let cam = dir.join("untuned.toml");
    let mut model = CameraModel::pinhole(700.0, 700.0, 500.0, 300.0, 1024, 576);
    model.k1 = -0.05;
    CameraFile::from_model(model).save(&cam).unwrap();
    let base = dir.join(format!("{scenario}-{seed}"));
    let file = |ext: &str| base.with_extension(ext);
    crate::common::lanetrack()
        .args(["synth", "--scenario", scenario, "--frames", "184"])
        .args(["--seed", &seed.to_string(), "--camera"])
        .arg(&cam)
        .args(["--camera-height", "1.55", "--camera-pitch", "0.06"])
        .args(["--camera-yaw", "0.025", "-o"])
        .arg(file("mp4"))
        .assert()
        .success();
    crate::common::lanetrack()
        .arg("run")
        .arg(file("mp4"))
        .args(["--no-video", "--quiet", "--report"])
        .arg(file("jsonl"))
        .assert()
        .success();
    let e = crate::common::eval_json(&file("jsonl"), &file("truth.jsonl"), &file("eval.json"));
    let report = crate::common::read_jsonl(&file("jsonl"));
    let truth = crate::common::read_jsonl(&file("truth.jsonl"));
    let off = |r: &serde_json::Value, t: &serde_json::Value, k: &str| match r[k].as_f64() {
        Some(v) => (v - t[k].as_f64().unwrap()).abs() > 0.5,
        None => true,
    };
    let confidently_wrong = report
        .iter()
        .zip(&truth)
        .filter(|(r, _)| r["status"] == "tracking" && r["confidence"].as_f64().unwrap() >= 0.5)
        .filter(|(r, t)| off(r, t, "offset_m") || off(r, t, "lane_width_m"))
        .count();
    (e, confidently_wrong)
}

/// A two-way road's double yellow centre line: the lane's left boundary is the stripe beside
/// the lane. Before, the fit stayed between the two stripes wherever the view's stripes were
/// not quite parallel to it (their profiles smeared into one run of bins): TuSimple 0.661 on
/// seed 7, the width 0.34 m RMS off, no frame at confidence ≥ 0.97 right.
#[test]
fn a_double_yellow_line_through_an_untuned_camera_is_measured_at_its_inner_stripe() {
    let dir = tempfile::tempdir().unwrap();
    for seed in [7, 8] {
        let (e, wrong) = untuned(dir.path(), "double-yellow", seed);
        let accuracy = e["tusimple"]["accuracy"].as_f64().unwrap();
        assert!(accuracy >= 0.95, "seed {seed}: {e}");
        assert!(
            e["detection_rate"].as_f64().unwrap() >= 0.95,
            "seed {seed}: {e}"
        );
        assert_eq!(wrong, 0, "seed {seed}: confidently wrong frames; {e}");
    }
}
