//! The straight-lane detector (`--detector hough`) on real pictures: Udacity's straight stills,
//! a challenge-video frame with a crack and an asphalt/concrete seam beside the lane, and the
//! straight stretches of the real video. The painted markings are located here independently of
//! the detector: runs of bright columns on a few rows, brighter than the row's median.

use std::path::Path;

use crate::common::*;
use lanetrack::camera::CameraModel;
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::frame::Yuv420;
use lanetrack::hough::{
    HoughBuffers, HoughConfig, HoughDetector, HoughMeasurement, Line, Turn, Verdict,
};
use lanetrack::lane::still::yuv420_from_rgb;
use lanetrack::lane::warp::undistort_remap;

static UDACITY: std::sync::LazyLock<CameraModel> =
    std::sync::LazyLock::new(lanetrack::synth::udacity_camera);

const FULL: ColorInfo = ColorInfo {
    matrix: Matrix::Bt601,
    full_range: true,
};

/// How far (px) a found line may be from the painted marking's centre.
const TOLERANCE_PX: f64 = 20.0;

fn asset(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(rel)
}

fn load(rel: &str) -> Yuv420 {
    let p = asset(rel);
    let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    yuv420_from_rgb(&img.to_rgb8(), FULL)
}

fn undistorted(f: &Yuv420) -> Yuv420 {
    let map = undistort_remap(Some(&UDACITY), f.width, f.height).unwrap();
    let mut out = f.clone();
    map.apply(f, &mut out);
    out
}

fn detect_with(f: &Yuv420, cfg: &HoughConfig) -> (HoughDetector, HoughMeasurement) {
    let d = HoughDetector::new(cfg, f.width, f.height).unwrap();
    let m = d.detect(&f.y, &mut HoughBuffers::default());
    (d, m)
}

/// Centres of the painted markings nearest the middle on each side at `row`: columns brighter
/// by 20 levels than both the 20 px of road beyond 20 px on either side (paint is a narrow
/// bright band; a sunlit slab of road is not brighter than its own inside), on at least 2 of
/// the 5 rows around `row`, in runs 4 to 60 px wide.
fn markings_at(f: &Yuv420, row: usize) -> (f64, f64) {
    const NEAR: usize = 20;
    const FAR: usize = 40;
    let w = f.width;
    let mut count = vec![0u32; w];
    for r in row - 2..=row + 2 {
        let line = &f.y[r * w..(r + 1) * w];
        let mean =
            |a: usize, b: usize| line[a..b].iter().map(|&v| v as f64).sum::<f64>() / (b - a) as f64;
        for c in FAR..w - FAR {
            let side = mean(c - FAR, c - NEAR).max(mean(c + NEAR, c + FAR));
            if line[c] as f64 > side + 20.0 {
                count[c] += 1;
            }
        }
    }
    let mut runs = Vec::new();
    let mut start = None;
    // One past the end closes a run that reaches the last column.
    for (c, &n) in count.iter().chain(std::iter::once(&0)).enumerate() {
        let bright = n >= 2;
        match (bright, start) {
            (true, None) => start = Some(c),
            (false, Some(s)) => {
                if (4..=60).contains(&(c - s)) {
                    runs.push((s + c - 1) as f64 / 2.0);
                }
                start = None;
            }
            _ => {}
        }
    }
    let mid = w as f64 / 2.0;
    let left = runs
        .iter()
        .copied()
        .filter(|&x| x < mid)
        .fold(f64::NAN, f64::max);
    let right = runs
        .iter()
        .copied()
        .filter(|&x| x > mid)
        .fold(f64::NAN, f64::min);
    assert!(
        left.is_finite() && right.is_finite(),
        "no markings found on row {row}: runs {runs:?}"
    );
    (left, right)
}

fn assert_on_markings(name: &str, f: &Yuv420, l: &Line, r: &Line, row: usize) {
    let (ml, mr) = markings_at(f, row);
    let y = row as f64;
    assert!(
        (l.x_at(y) - ml).abs() < TOLERANCE_PX,
        "{name}: left line at {:.1}, marking at {ml} (row {row})",
        l.x_at(y)
    );
    assert!(
        (r.x_at(y) - mr).abs() < TOLERANCE_PX,
        "{name}: right line at {:.1}, marking at {mr} (row {row})",
        r.x_at(y)
    );
}

#[test]
fn straight_stills_both_lines_on_the_markings_and_straight() {
    for name in ["straight_lines1", "straight_lines2"] {
        let raw = load(&format!("test_images/{name}.jpg"));
        // As decoded, and undistorted as `run --camera` gives it to the detector.
        for (what, f) in [("decoded", raw.clone()), ("undistorted", undistorted(&raw))] {
            let (d, m) = detect_with(&f, &HoughConfig::default());
            let label = format!("{name} ({what})");
            assert!(m.detected, "{label}: {:?}", m.rejection);
            let (l, r) = (m.lines.left.unwrap(), m.lines.right.unwrap());
            // The bottom row of the region of interest (the bonnet is below it).
            let bottom = d.roi_rows().1.round() as usize;
            assert_on_markings(&label, &f, &l, &r, bottom);
            assert_eq!(
                d.turn(m.vanishing_point.unwrap()),
                Turn::Straight,
                "{label}"
            );
        }
    }
}

/// Challenge video, frame at 2 s (`assets/test_images/challenge_crack.jpg`): a long crack runs
/// from the middle of the road down to the right, parallel-ish to the dashed right line, and
/// the seam between asphalt and concrete runs beside the yellow left line. Both give strong,
/// long Hough segments at lane-line angles.
const CRACK_ROW: usize = 650;

#[test]
fn crack_and_seam_segments_are_rejected_on_a_real_frame() {
    let f = load("test_images/challenge_crack.jpg");
    let (_, m) = detect_with(&f, &HoughConfig::default());
    assert!(m.detected, "{:?}", m.rejection);
    let (l, r) = (m.lines.left.unwrap(), m.lines.right.unwrap());
    assert_on_markings("challenge_crack", &f, &l, &r, CRACK_ROW);
    // Segments at lane-line lean far from both markings (the crack, the seam) were found and
    // rejected.
    let (ml, mr) = markings_at(&f, CRACK_ROW);
    let y = CRACK_ROW as f64;
    let far_from_paint: Vec<_> = m
        .lines
        .segments
        .iter()
        .filter(|(s, v)| {
            let dxdy = (s.x2 - s.x1) / (s.y2 - s.y1);
            let x = s.x1 + dxdy * (y - s.y1);
            *v != Verdict::Lean && (x - ml).abs() > 60.0 && (x - mr).abs() > 60.0
        })
        .collect();
    assert!(
        far_from_paint.len() >= 2,
        "the crack and the seam should be among the segments: {:?}",
        m.lines.segments
    );
    for (s, v) in &far_from_paint {
        assert!(
            matches!(
                v,
                Verdict::NotPaint | Verdict::Outlier(_) | Verdict::WrongSide
            ),
            "segment {s:?} off the paint was kept: {v:?}"
        );
    }
    // The IQR rule alone (paint test off) is not enough here: the crack gives more segments
    // than the right line's short dashes and outvotes them, and the seam sits close to the
    // yellow line; at least one line is pulled off its marking. So the paint test is needed,
    // and the assertions above are not vacuous.
    let off = HoughConfig {
        paint_contrast: 0.0,
        ..HoughConfig::default()
    };
    let (_, m) = detect_with(&f, &off);
    let (l, r) = (m.lines.left.unwrap(), m.lines.right.unwrap());
    let worst = (l.x_at(y) - ml).abs().max((r.x_at(y) - mr).abs());
    assert!(
        worst > TOLERANCE_PX,
        "without the paint test the crack or seam should have won: left {:.1} vs {ml}, right {:.1} vs {mr}",
        l.x_at(y),
        r.x_at(y)
    );
}

/// Run the binary with `--detector hough` on `clip` and return the report.
fn run_hough(clip: &Path, dir: &Path) -> Vec<serde_json::Value> {
    let report = dir.join("r.jsonl");
    lanetrack()
        .arg("run")
        .arg(clip)
        .args(["--camera", asset("udacity_camera.toml").to_str().unwrap()])
        .args(["--detector", "hough", "--no-video", "--quiet"])
        .arg("--report")
        .arg(&report)
        .assert()
        .success();
    read_jsonl(&report)
}

#[test]
fn sample_clip_is_straight_with_both_lines() {
    let dir = tempfile::tempdir().unwrap();
    let r = run_hough(&sample_clip(), dir.path());
    assert_eq!(r.len(), 125);
    let detected = r.iter().filter(|l| l["detected"] == true).count();
    assert!(detected as f64 >= 0.95 * r.len() as f64, "{detected}/125");
    // After the first few frames (the tracker confirming), every frame has both lines, a
    // vanishing point above the region of interest, "straight", and TuSimple points.
    for l in &r[5..] {
        assert!(l["left_fit"].is_array() && l["right_fit"].is_array(), "{l}");
        assert_eq!(l["turn"], "straight", "{l}");
        assert_eq!(l["radius_m"], serde_json::Value::Null);
        assert_eq!(l["lanes"].as_array().unwrap().len(), 2);
        let vp = l["vanishing_point"].as_array().unwrap();
        assert!(vp[1].as_f64().unwrap() < 0.62 * 720.0, "{l}");
    }
}

/// Frames of `project_video.mp4` where the road is straight, found with the other detector:
/// 13 s to 23 s, where the bird's-eye detector's per-second median radius is above 2.8 km (it
/// is 0.5-0.7 km before, in the left curve, and 0.7-1.1 km after, in the right curves).
const STRAIGHT_STRETCHES: &[(usize, usize)] = &[(325, 575)];

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn project_video_straight_stretches_are_straight_with_both_lines() {
    let Some(video) = shared_data(
        "project_video.mp4",
        "project_video_straight_stretches_are_straight_with_both_lines",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let r = run_hough(&video, dir.path());
    assert_eq!(r.len(), 1260);
    for &(from, to) in STRAIGHT_STRETCHES {
        let stretch = &r[from..to];
        let both = stretch
            .iter()
            .filter(|l| l["left_fit"].is_array() && l["right_fit"].is_array())
            .count();
        let straight = stretch.iter().filter(|l| l["turn"] == "straight").count();
        // Not only under the turn threshold: straight ahead, within 3 % of the width.
        let ahead = stretch
            .iter()
            .filter(|l| {
                l["vanishing_point"][0]
                    .as_f64()
                    .is_some_and(|x| (x - 640.0).abs() < 0.03 * 1280.0)
            })
            .count();
        let n = stretch.len() as f64;
        assert!(
            both as f64 >= 0.98 * n,
            "frames {from}..{to}: both lines in {both}"
        );
        assert!(
            straight as f64 >= 0.98 * n,
            "frames {from}..{to}: straight in {straight}"
        );
        assert!(
            ahead as f64 >= 0.98 * n,
            "frames {from}..{to}: ahead in {ahead}"
        );
    }
}

#[test]
fn the_flag_overrides_the_config_and_birdseye_leaves_the_hough_fields_null() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("h.toml");
    std::fs::write(&cfg, "[hough]\ndetector = \"hough\"\n").unwrap();
    let clip = from_sample(dir.path(), "short.mp4", &["-frames:v", "10", "-an"]);
    let report = dir.path().join("b.jsonl");
    lanetrack()
        .arg("run")
        .arg(&clip)
        .args(["--config", cfg.to_str().unwrap(), "--detector", "birdseye"])
        .args([
            "--no-video",
            "--quiet",
            "--report",
            report.to_str().unwrap(),
        ])
        .assert()
        .success();
    for l in read_jsonl(&report) {
        assert!(l["vanishing_point"].is_null() && l["turn"].is_null(), "{l}");
    }
    // And the config's choice holds without the flag.
    lanetrack()
        .arg("run")
        .arg(&clip)
        .args(["--config", cfg.to_str().unwrap()])
        .args([
            "--no-video",
            "--quiet",
            "--report",
            report.to_str().unwrap(),
        ])
        .assert()
        .success();
    assert!(read_jsonl(&report).iter().any(|l| l["turn"] == "straight"));
    // A bad detector name is a usage error naming it.
    let a = lanetrack()
        .args(["run", "--detector", "sobel", "--no-video"])
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(err.contains("sobel"), "{err}");
}
