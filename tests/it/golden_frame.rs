//! The rendered overlay against committed golden pictures: `lanetrack frame` on a Udacity still
//! and on a synthetic road must draw what was drawn when the golden PNG was made, within a small
//! tolerance. The output is shrunk to a quarter (320x180) and cut to its lower part, where the
//! lane is drawn, so the committed PNGs stay small; a change to the polygon, its colours, the
//! line edges or the lens correction still moves hundreds of those pixels.
//!
//! `REGENERATE=1 cargo test --release --locked --test it golden_frame::` rewrites the golden
//! PNGs (tests/it/golden/frame/) from the current binary.

use std::path::{Path, PathBuf};

use image::{imageops, RgbImage};

use crate::common::lanetrack;

/// A channel may differ by this much without the pixel counting as changed (resampling and
/// rounding, not drawing).
const CHANNEL_TOLERANCE: u8 = 3;
/// At most this many changed pixels of the 320x90 compared (0.3 %).
const MAX_CHANGED_PIXELS: usize = 86;

/// The quarter-size picture's rows compared: from here to the bottom.
const TOP_ROW: u32 = 90;

fn golden_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/it/golden/frame")
        .join(format!("{name}.png"))
}

/// Shrink `lanetrack frame`'s output the way the golden PNG was made.
fn comparable(full: &RgbImage) -> RgbImage {
    let small = imageops::resize(full, 320, 180, imageops::FilterType::Triangle);
    imageops::crop_imm(&small, 0, TOP_ROW, 320, 180 - TOP_ROW).to_image()
}

/// Pixels whose channels differ by more than the tolerance, and the largest channel difference.
fn differences(got: &RgbImage, want: &RgbImage) -> (usize, u8) {
    let mut changed = 0;
    let mut max = 0;
    for (g, w) in got.pixels().zip(want.pixels()) {
        let d = (0..3).map(|c| g[c].abs_diff(w[c])).max().unwrap();
        max = max.max(d);
        if d > CHANNEL_TOLERANCE {
            changed += 1;
        }
    }
    (changed, max)
}

/// Run `lanetrack frame` on `image` with `flags` (each a flag and its file) and `extra` plain
/// arguments, and compare with golden `name`.
fn check(name: &str, image: &Path, flags: &[(&str, PathBuf)], extra: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.png");
    let mut cmd = lanetrack();
    cmd.arg("frame").arg(image).arg("-o").arg(&out).args(extra);
    for (flag, path) in flags {
        cmd.arg(flag).arg(path);
    }
    cmd.assert().success();
    let got = comparable(&image::open(&out).unwrap().to_rgb8());
    let golden = golden_path(name);
    if std::env::var_os("REGENERATE").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        got.save(&golden).unwrap();
        eprintln!("REGENERATE: rewrote {}", golden.display());
        return;
    }
    let want = image::open(&golden)
        .unwrap_or_else(|e| panic!("{}: {e} (REGENERATE=1 writes it)", golden.display()))
        .to_rgb8();
    assert_eq!(got.dimensions(), want.dimensions(), "{name}: size");
    let (changed, max) = differences(&got, &want);
    if changed > MAX_CHANGED_PIXELS {
        let kept = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("golden-{name}.png"));
        got.save(&kept).unwrap();
        panic!(
            "{name}: {changed} pixels differ from {} by more than {CHANNEL_TOLERANCE} (at most \
             {MAX_CHANGED_PIXELS} may; largest difference {max}); this run's picture: {}",
            golden.display(),
            kept.display()
        );
    }
}

#[test]
fn overlay_on_a_udacity_still_matches_the_golden_picture() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    check(
        "test1",
        &root.join("assets/test_images/test1.jpg"),
        &[("--camera", root.join("assets/udacity_camera.toml"))],
        // The built-in view is the Udacity camera's, and one picture of this bend shows the
        // estimator no road (it then measures no lane: `cli_frame.rs`).
        &["--warp", "config"],
    );
}

#[test]
fn overlay_on_a_synthetic_road_matches_the_golden_picture() {
    // A synthetic still with its camera and config, from `lanetrack synth` (seeded, so the same
    // picture every time).
    let dir = tempfile::tempdir().unwrap();
    let stills = dir.path().join("stills");
    lanetrack()
        .args(["synth", "--tusimple"])
        .arg(&stills)
        .args(["--scenario", "gentle", "--frames", "1", "--seed", "1"])
        .assert()
        .success();
    check(
        "synthetic-gentle",
        &stills.join("clips/gentle/00000.png"),
        &[
            ("--camera", stills.join("camera.toml")),
            ("--config", stills.join("config.toml")),
        ],
        &[],
    );
}
