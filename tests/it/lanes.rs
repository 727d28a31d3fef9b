//! Lane finding and tracking end to end on real footage: the report's numbers.

use std::path::Path;
use std::time::Duration;

use crate::common::*;

fn camera() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/udacity_camera.toml")
}

/// Run `--no-video` with the Udacity calibration and return the report lines.
fn report_for(input: &Path) -> Vec<serde_json::Value> {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r.jsonl");
    lanetrack()
        .arg("run")
        .arg(input)
        .arg("--camera")
        .arg(camera())
        .args(["--no-video", "--quiet", "--report"])
        .arg(&report)
        .timeout(Duration::from_secs(600))
        .assert()
        .success();
    read_jsonl(&report)
}

fn f(v: &serde_json::Value) -> Option<f64> {
    v.as_f64()
}

/// Checks every report must pass: a lost track draws nothing and reports no stale numbers.
fn assert_consistent(lines: &[serde_json::Value]) {
    for l in lines {
        if l["status"] == "lost" {
            assert!(
                l["offset_m"].is_null() && l["radius_m"].is_null(),
                "stale numbers when lost: {l}"
            );
            assert!(
                l["lanes"].as_array().unwrap().is_empty(),
                "lane points when lost: {l}"
            );
        }
        assert!(
            l["confidence"].as_f64().unwrap() >= 0.0 && l["confidence"].as_f64().unwrap() <= 1.0
        );
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

#[test]
fn bundled_sample_is_tracked_throughout() {
    let lines = report_for(&sample_clip());
    assert_eq!(lines.len(), 125);
    assert_consistent(&lines);
    let detected = lines.iter().filter(|l| l["detected"] == true).count();
    assert!(detected >= 123, "{detected} of 125 detected");
    assert!(
        lines[10..].iter().all(|l| l["status"] == "tracking"),
        "tracking after acquisition"
    );
    for l in &lines {
        if let Some(o) = f(&l["offset_m"]) {
            assert!(o.abs() < 0.5, "offset {o} at frame {}", l["frame"]);
        }
    }
    // The lane points are in the picture, left of right.
    let l = &lines[60];
    let lanes = l["lanes"].as_array().unwrap();
    let row = 15; // frame row 600: both lines are in view there
    let (xl, xr) = (
        lanes[0][row].as_f64().unwrap(),
        lanes[1][row].as_f64().unwrap(),
    );
    assert!(xl > 100.0 && xl < xr && xr < 1200.0, "{xl} {xr}");
}

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn project_video_detection_offset_radius_and_smoothness() {
    let Some(input) = shared_data(
        "project_video.mp4",
        "project_video_detection_offset_radius_and_smoothness",
    ) else {
        return;
    };
    let lines = report_for(&input);
    assert_eq!(lines.len(), 1260);
    assert_consistent(&lines);
    let detected = lines.iter().filter(|l| l["detected"] == true).count() as f64 / 1260.0;
    assert!(detected >= 0.98, "detection rate {detected}");
    assert!(
        lines.iter().all(|l| l["status"] != "lost"),
        "the lane is never lost on this clip"
    );
    let offsets: Vec<f64> = lines.iter().filter_map(|l| f(&l["offset_m"])).collect();
    assert!(offsets.len() >= 1255);
    // The car drives up to about half a metre left of the lane's centre (measured at the road
    // point under the camera, which this camera, turned 0.02 rad on its mount, does not see at
    // its picture's bottom middle).
    assert!(
        offsets.iter().all(|o| o.abs() <= 0.6),
        "offset range {:?}",
        offsets
            .iter()
            .fold((0.0f64, 0.0f64), |a, &o| (a.0.min(o), a.1.max(o)))
    );
    // The first left curve (about 1 km): radius between 400 m and 2 km while in it. The view is
    // estimated from the video (its length from the dashes), so the radius carries that
    // estimate's few per cent of scale error on top of the filter's.
    for l in lines
        .iter()
        .filter(|l| (6.0..=12.0).contains(&l["pts_s"].as_f64().unwrap()))
    {
        let r = f(&l["radius_m"]).unwrap();
        assert!(
            r < 0.0 && (400.0..=2000.0).contains(&r.abs()),
            "radius {r} at {}",
            l["pts_s"]
        );
    }
    // The filter's output is smooth: median frame-to-frame change of the drawn offset < 2 cm.
    let steps: Vec<f64> = offsets.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let m = median(steps);
    assert!(m < 0.02, "median offset step {m}");
}

#[test]
fn blank_and_lineless_video_is_reported_undetected_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let black = dir.path().join("black.mp4");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "color=black:size=1280x720:rate=25",
        "-t",
        "1",
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        black.to_str().unwrap(),
    ]);
    let white = dir.path().join("white.mp4");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "color=white:size=1280x720:rate=25",
        "-t",
        "1",
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        white.to_str().unwrap(),
    ]);
    for v in [black, white] {
        let lines = report_for(&v);
        assert_eq!(lines.len(), 25);
        assert!(
            lines
                .iter()
                .all(|l| l["detected"] == false && l["offset_m"].is_null()),
            "{}",
            v.display()
        );
        assert_consistent(&lines);
    }
}

#[test]
fn debug_view_adds_the_mask_and_birds_eye_thumbnails() {
    let dir = tempfile::tempdir().unwrap();
    let clip = from_sample(dir.path(), "clip.mp4", &["-t", "1", "-an", "-c", "copy"]);
    let mut dark_fraction = Vec::new();
    for debug in [false, true] {
        let out = dir.path().join(format!("o{debug}.mp4"));
        let mut cmd = lanetrack();
        cmd.arg("run")
            .arg(&clip)
            .arg("--camera")
            .arg(camera())
            .arg("-o")
            .arg(&out)
            .arg("--quiet");
        if debug {
            cmd.arg("--debug-view");
        }
        cmd.timeout(Duration::from_secs(120)).assert().success();
        // The mask thumbnail sits in the top-right corner over the sky: mostly black when shown.
        let img = gray_frame(&out, 20, dir.path());
        let region: Vec<u8> = (20..220)
            .flat_map(|y| (880..1050).map(move |x| (x, y)))
            .map(|(x, y)| img.get_pixel(x, y)[0])
            .collect();
        dark_fraction.push(region.iter().filter(|&&p| p < 30).count() as f64 / region.len() as f64);
    }
    assert!(dark_fraction[0] < 0.05, "plain output: {dark_fraction:?}");
    assert!(dark_fraction[1] > 0.5, "debug view: {dark_fraction:?}");
}
