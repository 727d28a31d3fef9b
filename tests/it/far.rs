//! The report's points past the bird's-eye view's far edge, on a winding synthetic road: each
//! line is followed up the picture (`src/lane/far.rs`), not carried on as the parabola the view
//! fitted near the car, which misses the bends ahead.

use std::path::Path;

use crate::common::*;

/// The share of truth points on rows above `edge` that the report has within TuSimple's 20 px.
fn far_accuracy(truth: &[serde_json::Value], report: &[serde_json::Value], edge: f64) -> f64 {
    let (mut ok, mut n) = (0usize, 0usize);
    for (t, r) in truth.iter().zip(report) {
        let rows: Vec<f64> = t["h_samples"].as_array().unwrap().iter().map(num).collect();
        let got_rows: Vec<f64> = r["h_samples"].as_array().unwrap().iter().map(num).collect();
        for (line, got) in t["lanes"].as_array().unwrap().iter().zip(0..) {
            for (x, &row) in line.as_array().unwrap().iter().map(num).zip(&rows) {
                if x < 0.0 || row >= edge {
                    continue;
                }
                n += 1;
                let found = got_rows
                    .iter()
                    .position(|&g| g == row)
                    .and_then(|j| r["lanes"].get(got)?.get(j).map(num));
                if found.is_some_and(|p| p >= 0.0 && (p - x).abs() < 20.0) {
                    ok += 1;
                }
            }
        }
    }
    assert!(n > 100, "only {n} truth points past the view");
    ok as f64 / n as f64
}

/// The picture row of the view's far edge, from the `[warp] src` that `synth` writes.
fn far_edge_row(config: &Path, height: f64) -> f64 {
    let text = std::fs::read_to_string(config).unwrap();
    let src = text
        .lines()
        .find_map(|l| l.strip_prefix("src = "))
        .expect("[warp] src");
    let pts: Vec<[f64; 2]> = serde_json::from_str(src).unwrap();
    pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min) * height
}

#[test]
fn winding_road_lines_are_followed_past_the_view() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path().join("curvy");
    let file = |ext: &str| base.with_extension(ext);
    lanetrack()
        .args([
            "synth",
            "--scenario",
            "curvy",
            "--frames",
            "150",
            "--seed",
            "1",
            "-o",
        ])
        .arg(file("mp4"))
        .assert()
        .success();
    lanetrack()
        .arg("run")
        .arg(file("mp4"))
        .arg("--camera")
        .arg(file("camera.toml"))
        .arg("--config")
        .arg(file("config.toml"))
        .args(["--no-video", "--quiet", "--report"])
        .arg(file("jsonl"))
        .assert()
        .success();
    let eval = eval_json(&file("jsonl"), &file("truth.jsonl"), &file("eval.json"));
    let acc = num(&eval["tusimple"]["accuracy"]);
    // The parabola carried on gave 0.926 here, and half the points past the view.
    assert!(acc >= 0.95, "TuSimple accuracy {acc:.3}");
    let truth = read_jsonl(&file("truth.jsonl"));
    let height = num(&truth[0]["image_height"]);
    let edge = far_edge_row(&file("config.toml"), height);
    let far = far_accuracy(&truth, &read_jsonl(&file("jsonl")), edge);
    assert!(
        far >= 0.7,
        "points past the far edge (row {edge:.0}): {far:.3} right"
    );
}
