//! Calibration on the committed Udacity chessboard photos, and the `calibrate` command's
//! behaviour on good and bad input (driving the real binary).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use assert_cmd::Command;
use predicates::prelude::*;

use lanetrack::calib::{self, BoardSpec, CalibOptions, Calibration, ImageReport, SkipReason};
use lanetrack::camera::CameraModel;

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(rel)
}

fn udacity_images() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(asset("camera_cal"))
        .expect("assets/camera_cal")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "jpg"))
        .collect();
    v.sort();
    v
}

/// OpenCV's `calibrateCamera` on the same 20 photos (17 boards found), RMS 1.00 px.
fn opencv_reference() -> CameraModel {
    lanetrack::camera::udacity_reference()
}

/// One calibration shared by the tests of this binary (it is the slow part).
fn udacity() -> &'static (Calibration, Vec<ImageReport>) {
    static CAL: OnceLock<(Calibration, Vec<ImageReport>)> = OnceLock::new();
    CAL.get_or_init(|| {
        let board = BoardSpec::new(9, 6, 25.0).expect("board");
        calib::calibrate_images(&udacity_images(), &board, &CalibOptions::default())
            .expect("calibration")
    })
}

/// Largest distance, in pixels, between where two models put the same ideal pixel, over the
/// part of the ideal image that lands inside the frame. Distortion coefficients trade off
/// against each other (k2 against k3 especially), so comparing the maps is the fair test.
fn max_map_difference(a: &CameraModel, b: &CameraModel) -> f64 {
    let mut worst: f64 = 0.0;
    for j in 0..=36 {
        for i in 0..=64 {
            let (u, v) = (i as f64 * 20.0, j as f64 * 20.0);
            let (ua, va) = a.distort_pixel(u, v);
            if !(0.0..1280.0).contains(&ua) || !(0.0..720.0).contains(&va) {
                continue;
            }
            let (ub, vb) = b.distort_pixel(u, v);
            worst = worst.max((ua - ub).hypot(va - vb));
        }
    }
    worst
}

#[test]
fn udacity_calibration_uses_17_boards_and_skips_the_cut_off_ones() {
    let (cal, reports) = udacity();
    assert!(cal.views.len() >= 17, "{} boards used", cal.views.len());
    let skipped: Vec<String> = reports
        .iter()
        .filter(|r| r.outcome.is_err())
        .map(|r| calib::file_name(&r.path))
        .collect();
    assert_eq!(
        skipped,
        ["calibration1.jpg", "calibration4.jpg", "calibration5.jpg"]
    );
    for r in reports.iter().filter(|r| r.outcome.is_err()) {
        assert!(
            matches!(r.outcome, Err(SkipReason::Partial { .. })),
            "{:?}",
            r.outcome
        );
    }
    // The two 1281x721 photos are within the size tolerance and count.
    let names: Vec<&str> = cal.views.iter().map(|v| v.name.as_str()).collect();
    assert!(names.contains(&"calibration7.jpg") && names.contains(&"calibration15.jpg"));
}

#[test]
fn udacity_calibration_is_close_to_opencv() {
    let (cal, _) = udacity();
    let c = &cal.camera;
    let r = opencv_reference();
    assert!(cal.rms_px <= 1.0, "RMS {} px", cal.rms_px);
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(rel(c.fx, r.fx) < 0.01, "fx {}", c.fx);
    assert!(rel(c.fy, r.fy) < 0.01, "fy {}", c.fy);
    assert!((c.cx - r.cx).abs() < 8.0, "cx {}", c.cx);
    assert!((c.cy - r.cy).abs() < 8.0, "cy {}", c.cy);
    assert!((c.k1 - r.k1).abs() < 0.03, "k1 {}", c.k1);
    assert!(
        (c.p1 - r.p1).abs() < 0.002 && (c.p2 - r.p2).abs() < 0.002,
        "p {} {}",
        c.p1,
        c.p2
    );
    let d = max_map_difference(c, &r);
    assert!(d < 3.0, "distortion maps differ by up to {d:.2} px");
}

#[test]
fn udacity_calibration_with_k3_fixed_matches_opencv_coefficients() {
    let board = BoardSpec::new(9, 6, 25.0).expect("board");
    let opts = CalibOptions {
        fix_k3: true,
        ..CalibOptions::default()
    };
    let (cal, _) = calib::calibrate_images(&udacity_images(), &board, &opts).expect("calibration");
    let (c, r) = (&cal.camera, opencv_reference());
    assert_eq!(c.k3, 0.0);
    assert!(cal.rms_px <= 1.0, "RMS {}", cal.rms_px);
    assert!((c.k1 - r.k1).abs() < 0.01, "k1 {}", c.k1);
    assert!((c.k2 - r.k2).abs() < 0.02, "k2 {}", c.k2);
}

/// Total-least-squares line through `pts`; returns the squared perpendicular residuals.
fn line_residuals(pts: &[(f64, f64)]) -> Vec<f64> {
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p.0 - mx, p.1 - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    // Direction of largest spread; the residual is the distance along its normal.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (nx, ny) = (-theta.sin(), theta.cos());
    pts.iter()
        .map(|p| ((p.0 - mx) * nx + (p.1 - my) * ny).powi(2))
        .collect()
}

#[test]
fn undistorted_board_rows_and_columns_are_straight() {
    let (cal, _) = udacity();
    let (mut sum, mut n, mut sum_raw) = (0.0, 0usize, 0.0);
    for v in &cal.views {
        let d = &v.detection;
        let lines = (0..d.rows)
            .map(|j| d.corners.iter().filter(|c| c.j == j).collect::<Vec<_>>())
            .chain((0..d.cols).map(|i| d.corners.iter().filter(|c| c.i == i).collect::<Vec<_>>()));
        for line in lines {
            let raw: Vec<(f64, f64)> = line.iter().map(|c| (c.x, c.y)).collect();
            let und: Vec<(f64, f64)> = line
                .iter()
                .map(|c| cal.camera.undistort_point(c.x, c.y))
                .collect();
            sum += line_residuals(&und).iter().sum::<f64>();
            sum_raw += line_residuals(&raw).iter().sum::<f64>();
            n += und.len();
        }
    }
    let rms = (sum / n as f64).sqrt();
    let rms_raw = (sum_raw / n as f64).sqrt();
    assert!(
        rms < 0.5,
        "undistorted grid lines: RMS residual {rms:.3} px"
    );
    // And the lens did bend them: the test would pass vacuously on a rectilinear lens.
    assert!(
        rms_raw > 2.0 * rms,
        "raw {rms_raw:.3} px vs undistorted {rms:.3} px"
    );
}

#[test]
fn committed_udacity_camera_file_is_current() {
    let (cal, _) = udacity();
    let file =
        CameraModel::load(&asset("udacity_camera.toml")).expect("assets/udacity_camera.toml");
    assert!(
        max_map_difference(&file, &cal.camera) < 0.05,
        "assets/udacity_camera.toml is stale: regenerate it with `lanetrack calibrate`"
    );
    assert_eq!((file.image_width, file.image_height), (1280, 720));
}

fn lanetrack() -> Command {
    Command::cargo_bin("lanetrack").expect("binary")
}

#[test]
fn cli_writes_the_camera_file_and_previews() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("camera.toml");
    let preview = dir.path().join("preview");
    let images: Vec<PathBuf> = [
        "calibration2.jpg",
        "calibration3.jpg",
        "calibration6.jpg",
        "calibration1.jpg",
    ]
    .iter()
    .map(|n| asset(&format!("camera_cal/{n}")))
    .collect();
    lanetrack()
        .arg("calibrate")
        .args(&images)
        .args(["--board", "9x6", "--square-mm", "25", "-o"])
        .arg(&out)
        .arg("--preview")
        .arg(&preview)
        .assert()
        .success()
        .stdout(predicate::str::contains("calibration1.jpg: skipped"))
        .stdout(predicate::str::contains("used 3 of 4 images"))
        .stdout(predicate::str::contains("RMS"));
    let text = std::fs::read_to_string(&out).expect("camera.toml");
    for key in [
        "version = 1",
        "fx =",
        "k3 =",
        "rms_px =",
        "images_used",
        "board_cols = 9",
        "square_mm = 25",
    ] {
        assert!(text.contains(key), "missing {key} in\n{text}");
    }
    CameraModel::load(&out).expect("written file loads");
    for f in [
        "calibration2_corners.png",
        "calibration2_undistorted.jpg",
        "calibration6_corners.png",
    ] {
        assert!(preview.join(f).is_file(), "{f}");
    }
    assert!(
        !preview.join("calibration1_corners.png").exists(),
        "skipped images get no preview"
    );
}

/// Run `calibrate` expecting failure: exit 1, a one-line message containing each of `needles`,
/// and no output file.
fn assert_fails(args: &[&std::ffi::OsStr], needles: &[&str]) {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("camera.toml");
    let assert = lanetrack()
        .arg("calibrate")
        .args(args)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "`{n}` not in: {stderr}");
    }
    assert!(!out.exists(), "nothing may be written on error");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).expect("dir").collect();
    assert!(leftovers.is_empty(), "temp files left: {leftovers:?}");
}

#[test]
fn cli_fails_without_images() {
    assert_fails(
        &["--board".as_ref(), "9x6".as_ref()],
        &["no calibration images"],
    );
}

#[test]
fn cli_names_an_unreadable_image() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bad = dir.path().join("broken.jpg");
    std::fs::write(&bad, b"not a jpeg").expect("write");
    let good = asset("camera_cal/calibration2.jpg");
    assert_fails(
        &[
            good.as_os_str(),
            bad.as_os_str(),
            "--board".as_ref(),
            "9x6".as_ref(),
        ],
        &["broken.jpg"],
    );
    let missing = dir.path().join("missing.jpg");
    assert_fails(
        &[missing.as_os_str(), "--board".as_ref(), "9x6".as_ref()],
        &["missing.jpg"],
    );
}

#[test]
fn cli_rejects_images_of_different_sizes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let small = dir.path().join("small.png");
    image::GrayImage::new(640, 480).save(&small).expect("png");
    let a = asset("camera_cal/calibration2.jpg");
    let b = asset("camera_cal/calibration3.jpg");
    assert_fails(
        &[
            a.as_os_str(),
            b.as_os_str(),
            small.as_os_str(),
            "--board".as_ref(),
            "9x6".as_ref(),
        ],
        &["small.png", "640x480", "1280x720"],
    );
}

#[test]
fn cli_fails_when_no_board_is_found() {
    let road = asset("test_images/test1.jpg");
    let road2 = asset("test_images/test2.jpg");
    assert_fails(
        &[
            road.as_os_str(),
            road2.as_os_str(),
            "--board".as_ref(),
            "9x6".as_ref(),
        ],
        &["no 9x6 chessboard found", "test1.jpg"],
    );
}

const ROS_YAML: &str =
    "image_width: 1280\nimage_height: 720\ncamera_matrix:\n  rows: 3\n  cols: 3\n  \
data: [1156.5, 0, 671.3, 0, 1151.3, 389.2, 0, 0, 1]\ndistortion_model: plumb_bob\n\
distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [-0.247, -0.025, -0.0007, 0.0001, 0.011]\n";

#[test]
fn cli_imports_a_ros_camera_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let src = dir.path().join("cam.yaml");
    std::fs::write(&src, ROS_YAML).expect("write");
    let out = dir.path().join("camera.toml");
    lanetrack()
        .args(["calibrate", "--import"])
        .arg(&src)
        .arg("-o")
        .arg(&out)
        .assert()
        .success();
    let c = CameraModel::load(&out).expect("load");
    assert_eq!(c, CameraModel::load(&src).expect("load yaml"));
    assert!((c.fx - 1156.5).abs() < 1e-9);
}

#[test]
fn cli_rejects_bad_camera_files() {
    let cases: [(&str, String, &[&str]); 5] = [
        (
            "truncated.yaml",
            ROS_YAML.replace("distortion_coefficients:", "other:"),
            &["truncated.yaml", "distortion_coefficients"],
        ),
        (
            "nan.yaml",
            ROS_YAML.replace("1156.5", ".nan"),
            &["nan.yaml", "fx", "NaN"],
        ),
        (
            "absurd.yaml",
            ROS_YAML.replace("671.3", "9000"),
            &["absurd.yaml", "cx", "9000", "0..1280"],
        ),
        (
            "huge.yaml",
            ROS_YAML.replace("-0.247", "-1e9"),
            &["huge.yaml", "k1"],
        ),
        (
            "garbage.xml",
            "<opencv_storage><image_width>12".to_string(),
            &["garbage.xml", "line 1"],
        ),
    ];
    for (name, text, needles) in cases {
        let dir = tempfile::tempdir().expect("tempdir");
        let src = dir.path().join(name);
        std::fs::write(&src, text).expect("write");
        assert_fails(&["--import".as_ref(), src.as_os_str()], needles);
    }
}

#[test]
fn partial_boards_count_when_allowed_and_their_labels_hold() {
    let board = BoardSpec::new(9, 6, 25.0).expect("board");
    let opts = CalibOptions {
        allow_partial: true,
        ..CalibOptions::default()
    };
    let (cal, _) = calib::calibrate_images(&udacity_images(), &board, &opts).expect("calibration");
    assert_eq!(cal.views.len(), 20);
    assert!(cal.rms_px <= 1.0, "RMS {}", cal.rms_px);
    let partial: Vec<_> = cal.views.iter().filter(|v| !v.detection.complete).collect();
    assert_eq!(partial.len(), 3);
    // A mislabelled fragment (a row or column off by one somewhere) would reproject several
    // pixels off; consistent labels reproject like the whole boards do.
    for v in partial {
        assert!(v.rms_px < 1.5, "{}: RMS {:.2} px", v.name, v.rms_px);
    }
}
