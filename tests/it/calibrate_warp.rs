//! `lanetrack calibrate-warp`: the warp found from one straight-road picture.

use std::path::Path;
use std::time::Duration;

use crate::common::*;

fn asset(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(p)
}

fn src_points(config: &Path) -> Vec<[f64; 2]> {
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(config).unwrap()).unwrap();
    t["warp"]["src"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let a = p.as_array().unwrap();
            [a[0].as_float().unwrap(), a[1].as_float().unwrap()]
        })
        .collect()
}

#[test]
fn straight_road_gives_the_hand_tuned_warp_and_finds_the_lane() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("warp.toml");
    lanetrack()
        .arg("calibrate-warp")
        .arg(asset("test_images/straight_lines1.jpg"))
        .arg("--camera")
        .arg(asset("udacity_camera.toml"))
        .arg("-o")
        .arg(&cfg)
        .assert()
        .success();
    // The default warp was tuned by hand on this picture: the automatic one lands within
    // 1.5 % of the frame of each corner.
    let hand = [
        [0.4564, 0.64],
        [0.5481, 0.64],
        [0.8190, 0.95],
        [0.2019, 0.95],
    ];
    for (a, b) in src_points(&cfg).iter().zip(hand) {
        assert!(
            (a[0] - b[0]).abs() < 0.015 && (a[1] - b[1]).abs() < 0.015,
            "{a:?} vs {b:?}"
        );
    }
    // And the lane is found with it on both straight pictures, straight and centred.
    for img in ["straight_lines1.jpg", "straight_lines2.jpg"] {
        let a = lanetrack()
            .arg("frame")
            .arg(asset(&format!("test_images/{img}")))
            .arg("--camera")
            .arg(asset("udacity_camera.toml"))
            .arg("--config")
            .arg(&cfg)
            .arg("-o")
            .arg(dir.path().join("out.png"))
            .assert()
            .success();
        let out = String::from_utf8_lossy(&a.get_output().stderr).into_owned()
            + &String::from_utf8_lossy(&a.get_output().stdout);
        assert!(out.contains("detected:"), "{img}: {out}");
    }
}

#[test]
fn a_picture_without_lines_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let blank = dir.path().join("blank.png");
    image::RgbImage::from_pixel(640, 360, image::Rgb([90, 90, 90]))
        .save(&blank)
        .unwrap();
    let a = lanetrack()
        .arg("calibrate-warp")
        .arg(&blank)
        .arg("-o")
        .arg(dir.path().join("w.toml"))
        .assert()
        .code(1);
    let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(
        err.contains("blank.png") && err.contains("lane line"),
        "{err}"
    );
    assert!(!dir.path().join("w.toml").exists());
}

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn challenge_clip_is_tracked_with_its_own_warp() {
    let Some(clip) = shared_data(
        "challenge_video_first6s.mp4",
        "challenge_clip_is_tracked_with_its_own_warp",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let still = dir.path().join("f.png");
    ffmpeg(&[
        "-ss",
        "2",
        "-i",
        clip.to_str().unwrap(),
        "-frames:v",
        "1",
        still.to_str().unwrap(),
    ]);
    let cfg = dir.path().join("warp.toml");
    lanetrack()
        .arg("calibrate-warp")
        .arg(&still)
        .arg("--camera")
        .arg(asset("udacity_camera.toml"))
        .arg("-o")
        .arg(&cfg)
        .assert()
        .success();
    let report = dir.path().join("r.jsonl");
    lanetrack()
        .arg("run")
        .arg(&clip)
        .arg("--camera")
        .arg(asset("udacity_camera.toml"))
        .arg("--config")
        .arg(&cfg)
        .args(["--no-video", "--quiet", "--report"])
        .arg(&report)
        .timeout(Duration::from_secs(300))
        .assert()
        .success();
    let lines = read_jsonl(&report);
    let detected =
        lines.iter().filter(|l| l["detected"] == true).count() as f64 / lines.len() as f64;
    assert!(detected > 0.4, "detection {detected}");
    // The seam and the crack run beside the lane: taking one for a line would make the lane
    // about half as wide. Every tracked frame has a plausible lane width.
    for l in lines.iter().filter(|l| l["status"] == "tracking") {
        let w = l["lane_width_m"].as_f64().unwrap();
        assert!(
            (2.8..=4.6).contains(&w),
            "lane width {w} at frame {}",
            l["frame"]
        );
    }
}

#[test]
fn dash_spacing_gives_the_length_of_road_in_view() {
    // A synthetic straight road (3 m dashes, 9 m gaps: a 12 m period) whose truth knows which
    // road distance each pixel sees: the view length calibrate-warp measures from the dashes
    // must match the distance between the trapezoid's far and near edges on that road.
    use lanetrack::synth::{Generator, Scenario, SynthConfig};
    let dir = tempfile::tempdir().unwrap();
    let cfg = SynthConfig {
        frames: 1,
        ..SynthConfig::new(Scenario::Straight)
    };
    let camera = cfg.camera;
    let gen = Generator::new(cfg).unwrap();
    let mut frame = lanetrack::frame::Yuv420::new(0, 0, Default::default());
    gen.render(0, &mut frame);
    let png = dir.path().join("road.png");
    lanetrack::lane::still::rgb_from_yuv420(&frame)
        .save(&png)
        .unwrap();
    let cam_file = dir.path().join("camera.toml");
    lanetrack::camera::CameraFile::from_model(camera)
        .save(&cam_file)
        .unwrap();
    let out = dir.path().join("warp.toml");
    let a = lanetrack()
        .arg("calibrate-warp")
        .arg(&png)
        .arg("--camera")
        .arg(&cam_file)
        .arg("-o")
        .arg(&out)
        .assert()
        .success();
    let stderr = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(stderr.contains("from the dashes"), "{stderr}");
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let measured = t["warp"]["view_length_m"].as_float().unwrap();
    let src = src_points(&out);
    let (w, h) = (frame.width as f64, frame.height as f64);
    let road_s = |p: [f64; 2]| {
        let (u, v) = camera.distort_pixel(p[0] * w, p[1] * h);
        gen.road_at_pixel(0, u.round() as usize, v.round() as usize)
            .expect("the trapezoid's corners are on the road")
            .0
    };
    let truth = road_s(src[3]) - road_s(src[0]);
    let truth = truth.abs();
    println!("view length: measured {measured:.2} m, truth {truth:.2} m");
    assert!(
        (measured - truth).abs() < 0.1 * truth,
        "measured {measured:.1} m, truth {truth:.1} m"
    );
}

/// The `# Written by … vanishing point X, Y).` line and `view_length_m` of a config written by
/// `calibrate-warp` on a video.
fn vp_and_length(config: &Path) -> ((f64, f64), f64) {
    let text = std::fs::read_to_string(config).unwrap();
    let head = text.lines().next().unwrap();
    let vp = head.rsplit("vanishing point ").next().unwrap();
    let mut it = vp
        .trim_end_matches(").")
        .split(", ")
        .map(|v| v.parse::<f64>().unwrap());
    let (x, y) = (it.next().unwrap(), it.next().unwrap());
    let t: toml::Table = toml::from_str(&text).unwrap();
    let len = t["warp"]["view_length_m"].as_float().unwrap();
    ((x, y), len)
}

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn five_stretches_of_one_clip_give_the_same_view() {
    let Some(clip) = shared_data(
        "project_video.mp4",
        "five_stretches_of_one_clip_give_the_same_view",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut found = Vec::new();
    for start in ["0", "10", "20", "30", "40"] {
        let cfg = dir.path().join(format!("w{start}.toml"));
        lanetrack()
            .arg("calibrate-warp")
            .arg(&clip)
            .args(["--start", start, "--length", "10", "-o"])
            .arg(&cfg)
            .assert()
            .success();
        found.push(vp_and_length(&cfg));
    }
    let range = |v: Vec<f64>| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let (x0, x1) = range(found.iter().map(|f| f.0 .0).collect());
    let (y0, y1) = range(found.iter().map(|f| f.0 .1).collect());
    let (l0, l1) = range(found.iter().map(|f| f.1).collect());
    // Each 10 s stretch has bends of its own, and a bend moves the vanishing point of a
    // straight-line fit round it (columns 619.7-655.3 with nothing taken back, 629.2-643.3
    // with each line's near and far pieces extrapolated to the car). From the lanes at the car
    // (src/view/ridge.rs), measured: columns 636.0-640.9, rows 419.3-423.7, 23.4-25.6 m. The
    // issue's 5 px.
    assert!(
        x1 - x0 <= 5.0,
        "vanishing point columns {x0:.1}..{x1:.1}: {found:?}"
    );
    assert!(
        y1 - y0 <= 5.0,
        "vanishing point rows {y0:.1}..{y1:.1}: {found:?}"
    );
    let mid = (l0 + l1) / 2.0;
    assert!(
        (l1 - l0) / 2.0 <= 0.1 * mid,
        "view lengths {l0:.1}..{l1:.1} m: {found:?}"
    );
}
