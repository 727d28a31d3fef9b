//! `lanetrack frame` end to end on a committed still.

use assert_cmd::Command;

#[test]
fn frame_writes_output_and_every_stage() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.png");
    let stages = dir.path().join("stages");
    let img = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/test_images/straight_lines1.jpg"
    );
    let assert = Command::cargo_bin("lanetrack")
        .unwrap()
        .args(["frame", img, "-o"])
        .arg(&out)
        .arg("--stages")
        .arg(&stages)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).to_string();
    assert!(stdout.starts_with("detected"), "{stdout}");
    let png = image::open(&out).unwrap();
    assert_eq!((png.width(), png.height()), (1280, 720));
    for name in [
        "1-undistorted.png",
        "2-birdseye.png",
        "3-white.png",
        "4-yellow.png",
        "5-gradient.png",
        "6-combined.png",
        "7-windows-fits.png",
    ] {
        assert!(stages.join(name).is_file(), "missing stage {name}");
    }
}

#[test]
fn frame_rejects_a_bad_config_with_the_key_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("lane.toml");
    std::fs::write(&cfg, "[masks]\nwhite_contrast = -1\n").unwrap();
    let img = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/test_images/test1.jpg");
    let assert = Command::cargo_bin("lanetrack")
        .unwrap()
        .args(["frame", img, "-o"])
        .arg(dir.path().join("o.png"))
        .arg("--config")
        .arg(&cfg)
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).to_string();
    assert!(
        stderr.contains("[masks] white_contrast = -1 is out of range (expected 0 <= x <= 5)"),
        "{stderr}"
    );
}

#[test]
fn a_still_from_a_camera_nobody_tuned_for_gets_its_own_view() {
    // A synthetic still through a 960x540, f = 800 px camera 1.6 m up, tilted up 0.05 rad:
    // the built-in (Udacity) view does not fit it; the view estimated from the picture does.
    let dir = tempfile::tempdir().unwrap();
    let cam = dir.path().join("cam.toml");
    lanetrack::camera::CameraFile::from_model(lanetrack::camera::CameraModel::pinhole(
        800.0, 800.0, 480.0, 270.0, 960, 540,
    ))
    .save(&cam)
    .unwrap();
    let stills = dir.path().join("stills");
    Command::cargo_bin("lanetrack")
        .unwrap()
        .args(["synth", "--tusimple"])
        .arg(&stills)
        .args(["--scenario", "straight", "--frames", "1", "--seed", "3"])
        .args([
            "--camera-height",
            "1.6",
            "--camera-pitch",
            "-0.05",
            "--camera",
        ])
        .arg(&cam)
        .assert()
        .success();
    let img = stills.join("clips/straight/00000.png");
    let run = |flags: &[&str]| {
        let a = Command::cargo_bin("lanetrack")
            .unwrap()
            .arg("frame")
            .arg(&img)
            .args(flags)
            .arg("-o")
            .arg(dir.path().join("out.png"))
            .assert()
            .success();
        (
            String::from_utf8_lossy(&a.get_output().stdout).into_owned(),
            String::from_utf8_lossy(&a.get_output().stderr).into_owned(),
        )
    };
    let (out, err) = run(&[]);
    assert!(err.contains("view estimated from the picture"), "{err}");
    let width: f64 = out
        .split("width ")
        .nth(1)
        .and_then(|w| w.split(" m").next())
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("{out}"));
    // The verdict line (after the light-adaptation line, when a step ran).
    assert!(out.lines().any(|l| l.starts_with("detected")), "{out}");
    assert!((width - 3.7).abs() < 0.05 * 3.7, "{out}");
    // The configured (built-in) view, as before: not estimated.
    let (_, err) = run(&["--warp", "config"]);
    assert!(!err.contains("view estimated"), "{err}");
}

#[test]
fn a_still_with_no_road_gets_no_lane_and_says_why() {
    // A grey picture: nothing to estimate a view from, so nothing is measured (the built-in
    // view, made for another camera, is used only when asked for with `--warp config`).
    let dir = tempfile::tempdir().unwrap();
    let img = dir.path().join("grey.png");
    image::RgbImage::from_pixel(640, 360, image::Rgb([128, 128, 128]))
        .save(&img)
        .unwrap();
    let out = dir.path().join("out.png");
    let stages = dir.path().join("stages");
    let a = Command::cargo_bin("lanetrack")
        .unwrap()
        .arg("frame")
        .arg(&img)
        .arg("-o")
        .arg(&out)
        .arg("--stages")
        .arg(&stages)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&a.get_output().stdout).to_string();
    let stderr = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(
        stdout.starts_with("not detected: no view: no road found"),
        "{stdout}"
    );
    assert!(stderr.contains("no lane is measured"), "{stderr}");
    // The picture comes back with the reason drawn on it (its top-left corner is no longer grey).
    let png = image::open(&out).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (640, 360));
    assert_ne!(png.get_pixel(12, 12), &image::Rgb([128, 128, 128]));
    assert!(stages.join("1-undistorted.png").is_file());
    assert!(!stages.join("7-windows-fits.png").exists());
}
