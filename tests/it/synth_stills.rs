//! `lanetrack synth --tusimple` / `eval --tusimple` round trip, and `synth --chessboards`
//! feeding `lanetrack calibrate` (driving the real binary).

use crate::common;

use std::path::Path;

use lanetrack::eval::stills::TusimpleLabel;
use serde_json::Value;

fn labels(dir: &Path) -> Vec<TusimpleLabel> {
    std::fs::read_to_string(dir.join("label_data.json"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn write_labels(path: &Path, labels: &[TusimpleLabel]) {
    let text: String = labels
        .iter()
        .map(|l| serde_json::to_string(l).unwrap() + "\n")
        .collect();
    std::fs::write(path, text).unwrap();
}

/// Score `labels` against the stills in `dir`; the JSON summary.
fn eval(dir: &Path, labels: &Path) -> Value {
    let json = dir.join("scores.json");
    common::lanetrack()
        .args(["eval", "--tusimple"])
        .arg(labels)
        .arg("--images")
        .arg(dir)
        .arg("--camera")
        .arg(dir.join("camera.toml"))
        .arg("--config")
        .arg(dir.join("config.toml"))
        .arg("--json")
        .arg(&json)
        .assert()
        .success();
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

#[test]
fn synthetic_stills_score_as_labelled_and_shifted_labels_score_as_shifted() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("stills");
    common::lanetrack()
        .args([
            "synth",
            "--scenario",
            "gentle",
            "--frames",
            "6",
            "--tusimple",
        ])
        .arg(&dir)
        .assert()
        .success();
    let original = labels(&dir);
    assert_eq!(original.len(), 6);
    for l in &original {
        assert!(dir.join(&l.raw_file).is_file(), "{} written", l.raw_file);
    }
    let s = eval(&dir, &dir.join("label_data.json"));
    assert_eq!(s["images"], 6);
    assert_eq!(s["detection_rate"], 1.0);
    let acc = s["tusimple"]["accuracy"].as_f64().unwrap();
    assert!(acc >= 0.95, "accuracy on its own labels {acc}");
    assert_eq!(s["tusimple"]["fn"], 0.0);

    // Labels moved 8 px: still within the 20 px threshold. Moved 40 px: the points are wrong
    // (but for a few near the horizon, where a moved left line comes within 20 px of the right
    // one), every line unmatched, and every detection a false positive.
    let shifted = |dx: f64| -> Vec<TusimpleLabel> {
        original
            .iter()
            .map(|l| TusimpleLabel {
                lanes: l
                    .lanes
                    .iter()
                    .map(|lane| {
                        lane.iter()
                            .map(|&x| if x >= 0.0 { x + dx } else { x })
                            .collect()
                    })
                    .collect(),
                ..l.clone()
            })
            .collect()
    };
    let near = tmp.path().join("near.json");
    write_labels(&near, &shifted(8.0));
    let s8 = eval(&dir, &near);
    let acc8 = s8["tusimple"]["accuracy"].as_f64().unwrap();
    assert!(acc8 >= acc - 0.05, "8 px shift: {acc8} vs {acc}");
    let far = tmp.path().join("far.json");
    write_labels(&far, &shifted(40.0));
    let s40 = eval(&dir, &far);
    let acc40 = s40["tusimple"]["accuracy"].as_f64().unwrap();
    assert!(acc40 < 0.05, "40 px shift: accuracy {acc40}");
    assert_eq!(s40["tusimple"]["fn"], 1.0);
    assert_eq!(s40["tusimple"]["fp"], 1.0);
}

#[test]
fn bad_labels_and_missing_pictures_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let labels = tmp.path().join("labels.json");
    std::fs::write(
        &labels,
        "{\"raw_file\":\"a.png\",\"h_samples\":[1,2],\"lanes\":[[1,2]]}\n{\"raw_file\":\"b.png\",\"h_samples\":[1],\"lanes\":[[1,2]]}\n",
    )
    .unwrap();
    common::lanetrack()
        .args(["eval", "--tusimple"])
        .arg(&labels)
        .arg("--images")
        .arg(tmp.path())
        .assert()
        .failure()
        .stderr(predicates::str::contains("line 2"));
    std::fs::write(
        &labels,
        "{\"raw_file\":\"gone.png\",\"h_samples\":[1,2],\"lanes\":[[1,2]]}\n",
    )
    .unwrap();
    let json = tmp.path().join("scores.json");
    common::lanetrack()
        .args(["eval", "--tusimple"])
        .arg(&labels)
        .arg("--images")
        .arg(tmp.path())
        .arg("--json")
        .arg(&json)
        .assert()
        .failure()
        .stderr(predicates::str::contains("gone.png"));
    assert!(!json.exists(), "no scores written for a failed run");
}

#[test]
fn calibration_recovers_the_camera_chessboards_were_rendered_through() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("boards");
    common::lanetrack()
        .args(["synth", "--chessboards"])
        .arg(&dir)
        .args(["--count", "10", "--seed", "2"])
        .assert()
        .success();
    let boards: Vec<_> = (0..10)
        .map(|i| dir.join(format!("board_{i:02}.png")))
        .collect();
    let out = tmp.path().join("cal.toml");
    common::lanetrack()
        .arg("calibrate")
        .args(&boards)
        .args(["--board", "9x6", "-o"])
        .arg(&out)
        .assert()
        .success();
    let cal = lanetrack::camera::CameraModel::load(&out).unwrap();
    let truth = lanetrack::camera::CameraModel::load(&dir.join("truth.camera.toml")).unwrap();
    assert_eq!(truth, lanetrack::synth::udacity_camera());
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    // Tolerances: 0.5 % on the focal lengths, 0.01 on k1 (k2 and k3 trade off against each
    // other and are not compared one by one).
    assert!(
        rel(cal.fx, truth.fx) < 0.005,
        "fx {} vs {}",
        cal.fx,
        truth.fx
    );
    assert!(
        rel(cal.fy, truth.fy) < 0.005,
        "fy {} vs {}",
        cal.fy,
        truth.fy
    );
    assert!(
        (cal.k1 - truth.k1).abs() < 0.01,
        "k1 {} vs {}",
        cal.k1,
        truth.k1
    );
}
