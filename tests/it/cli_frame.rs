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
