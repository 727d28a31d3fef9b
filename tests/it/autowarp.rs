//! Issue 16: the bird's-eye view estimated from the video itself. With no flags at all (no
//! camera, no config) real footage from three mounts, two of them cameras the built-in view was
//! never made for, is tracked from the first second. Full-length footage lives in
//! ../shared/data; those tests skip (saying so) without it.

use std::path::{Path, PathBuf};

use lanetrack::camera::{CameraFile, CameraModel};
use lanetrack::report::{FrameRecord, WarpOrigin};
use lanetrack::{Pipeline, RunSummary, WarpMode};

/// `../shared/data/<rel>`, or `None` after saying plainly that the test is skipped.
fn shared(rel: &str, test: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    if p.exists() {
        return Some(p);
    }
    let msg = format!("SKIPPED {test}: {} not found\n", p.display());
    // SAFETY: writing a valid buffer of the given length to fd 2 (the harness hides eprintln!).
    unsafe { libc::write(2, msg.as_ptr().cast(), msg.len()) };
    None
}

/// Run `input` with nothing but the defaults; its records and summary.
fn run_plain(input: &Path) -> (Vec<FrameRecord>, RunSummary) {
    let mut recs = Vec::new();
    let done = Pipeline::new(input)
        .threads(2)
        .on_frame(|r| recs.push(r.clone()))
        .run()
        .unwrap();
    (recs, done)
}

struct Rates {
    detected: f64,
    /// Share of the detected frames whose filtered lane width is within the range asked for.
    width_ok: f64,
    /// Frames until the first one with a lane drawn.
    first_lane: Option<u64>,
}

/// Detection, and the share of detected frames with a lane `width` wide (m).
fn rates_within(recs: &[FrameRecord], width: std::ops::RangeInclusive<f64>) -> Rates {
    let det: Vec<&FrameRecord> = recs.iter().filter(|r| r.detected).collect();
    let ok = det
        .iter()
        .filter(|r| r.lane_width_m.is_some_and(|w| width.contains(&w)))
        .count();
    Rates {
        detected: det.len() as f64 / recs.len().max(1) as f64,
        width_ok: ok as f64 / det.len().max(1) as f64,
        first_lane: recs.iter().find(|r| !r.lanes.is_empty()).map(|r| r.frame),
    }
}

/// [`rates_within`] 3.4-4.0 m, the self-calibrating view's must-hold on the highway.
fn rates(recs: &[FrameRecord]) -> Rates {
    rates_within(recs, 3.4..=4.0)
}

fn check_auto(done: &RunSummary) {
    let w = done.summary.warp.as_ref().expect("warp record");
    assert_eq!(w.source, WarpOrigin::Auto, "{w:?}");
    assert!(
        w.vanishing_point.is_some() && w.frames_used.unwrap() >= 3,
        "{w:?}"
    );
}

/// `../shared/data/<rel>` run with nothing but the defaults, its view checked to be estimated;
/// `None` (said plainly) when the footage is not there.
fn run_shared(rel: &str, test: &str) -> Option<(Vec<FrameRecord>, RunSummary)> {
    let p = shared(rel, test)?;
    let (recs, done) = run_plain(&p);
    check_auto(&done);
    Some((recs, done))
}

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn project_video_with_no_flags_is_detected_at_the_right_width() {
    let Some((recs, done)) = run_shared("udacity/project_video.mp4", "project_video_with_no_flags")
    else {
        return;
    };
    let r = rates(&recs);
    eprintln!(
        "project_video: detected {:.1} %, width 3.4-4.0 m on {:.1} %, {}",
        100.0 * r.detected,
        100.0 * r.width_ok,
        done.summary.warp.as_ref().unwrap().one_line()
    );
    assert!(r.detected >= 0.98, "detected {:.3}", r.detected);
    assert!(r.width_ok >= 0.95, "width ok {:.3}", r.width_ok);
    // Issue 16: the view estimates itself again at most once on this one-camera drive.
    let again = &done.summary.warp.as_ref().unwrap().reestimated;
    assert!(again.len() <= 1, "{again:#?}");
}

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn challenge_video_with_no_flags_is_detected() {
    let Some((recs, _)) = run_shared(
        "udacity/challenge_video_first6s.mp4",
        "challenge_with_no_flags",
    ) else {
        return;
    };
    let r = rates(&recs);
    eprintln!(
        "challenge_video_first6s: detected {:.1} %",
        100.0 * r.detected
    );
    assert!(r.detected >= 0.90, "detected {:.3}", r.detected);
}

/// Issue 18 on the winding mountain road, with no flags (the view estimated): detected by the
/// frames' own checks on at least 85 %, with the lane width 3.0-4.0 m on 95 % of those. Before the
/// tracker modelled the view's pitch error (`track::model::PITCH`) it was 82.5 % and 57.7 %: the
/// lines spread apart with distance where the road rises ahead, and a constant-width lane read
/// 4.1-4.4 m.
#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn the_winding_road_keeps_its_width_over_the_hills() {
    let Some((recs, _)) = run_shared(
        "udacity/harder_challenge_video_first9.6s.mp4",
        "the_winding_road_keeps_its_width_over_the_hills",
    ) else {
        return;
    };
    let Rates {
        detected, width_ok, ..
    } = rates_within(&recs, 3.0..=4.0);
    eprintln!(
        "harder_challenge: detected {:.1} %, width 3.0-4.0 m on {:.1} %",
        100.0 * detected,
        100.0 * width_ok
    );
    assert!(detected >= 0.85, "detected {detected:.3}");
    assert!(width_ok >= 0.95, "width 3.0-4.0 m on {width_ok:.3}");
}

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn another_cars_camera_has_a_lane_from_the_first_second() {
    let Some((recs, _)) = run_shared("lanelines-p1/solidWhiteRight.mp4", "solid_white_right")
    else {
        return;
    };
    let r = rates(&recs);
    eprintln!(
        "solidWhiteRight: detected {:.1} %, first lane at frame {:?}",
        100.0 * r.detected,
        r.first_lane
    );
    assert!(r.detected >= 0.95, "detected {:.3}", r.detected);
    // 25 fps: a lane inside the first second.
    assert!(r.first_lane.is_some_and(|f| f < 25), "{:?}", r.first_lane);
}

#[test]
fn the_bundled_sample_gets_its_own_view_and_a_configured_one_wins() {
    let clip = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample.mp4");
    let (recs, done) = run_plain(&clip);
    check_auto(&done);
    // One camera: its view is not estimated again.
    assert!(done.summary.warp.as_ref().unwrap().reestimated.is_empty());
    let r = rates(&recs);
    assert!(r.detected >= 0.9, "detected {:.3}", r.detected);
    assert!(r.first_lane.is_some_and(|f| f < 25), "{:?}", r.first_lane);
    // --warp config: the built-in view as it is, recorded as the config's.
    let done = Pipeline::new(&clip)
        .threads(2)
        .warp_mode(WarpMode::Config)
        .run()
        .unwrap();
    let w = done.summary.warp.unwrap();
    assert_eq!(w.source, WarpOrigin::Config);
    assert_eq!(w.src, lanetrack::lane::config::WarpConfig::default().src);
}

/// A narrower picture (a 4:3 sensor, a longer lens) has the lane's lines leave its sides above
/// its bottom: the view is raised to stay inside it, rather than given up for the built-in one
/// (which drew a wrong lane here: 0 of 125 frames detected, and 13 of 500 frames warned of a
/// departure on the project video cropped the same way).
#[test]
fn a_picture_narrower_than_the_lane_at_the_bonnet_gets_a_view_inside_it() {
    let dir = tempfile::tempdir().unwrap();
    let clip = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample.mp4");
    let narrow = dir.path().join("narrow.mp4");
    crate::common::ffmpeg(&[
        "-i",
        clip.to_str().unwrap(),
        "-vf",
        "crop=800:720:240:0",
        "-c:v",
        "libx264",
        "-preset",
        "veryfast",
        narrow.to_str().unwrap(),
    ]);
    let (recs, done) = run_plain(&narrow);
    check_auto(&done);
    let w = done.summary.warp.as_ref().unwrap();
    // Every corner inside the picture, the near edge above the bottom.
    assert!(
        w.src.iter().flatten().all(|v| (0.0..=1.0).contains(v)),
        "{w:?}"
    );
    let r = rates(&recs);
    assert!(r.detected >= 0.9, "detected {:.3}", r.detected);
    assert!(r.width_ok >= 0.9, "width ok {:.3}", r.width_ok);
    assert!(recs.iter().all(|r| r.departure.is_none()));
}

/// A video whose view finds no road measures no lane (a view made for another camera would
/// draw one in the wrong place, with wrong metres): every frame undetected with the reason as
/// its rejection, nothing drawn but the reason, and the summary and warnings say so.
#[test]
fn a_video_with_no_road_says_so_and_still_runs() {
    let dir = tempfile::tempdir().unwrap();
    let blank = dir.path().join("blank.mp4");
    crate::common::ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "color=c=gray:s=640x360:d=2:r=25",
        "-c:v",
        "libx264",
        "-pix_fmt",
        "yuv420p",
        blank.to_str().unwrap(),
    ]);
    let (recs, done) = run_plain(&blank);
    assert_eq!(recs.len(), 50);
    let w = done.summary.warp.as_ref().unwrap();
    assert_eq!(w.source, WarpOrigin::NoRoad);
    assert!(
        w.note
            .as_deref()
            .is_some_and(|n| n.starts_with("no road found")),
        "{w:?}"
    );
    assert!(w.one_line().contains("NO ROAD FOUND"), "{}", w.one_line());
    assert!(
        done.warnings.iter().any(|m| m.contains("no road found")),
        "{:?}",
        done.warnings
    );
    for r in &recs {
        assert!(
            !r.detected && r.lanes.is_empty() && r.status.is_none(),
            "{r:?}"
        );
        assert!(
            r.rejection
                .as_deref()
                .is_some_and(|j| j.starts_with("no view: no road found")),
            "{r:?}"
        );
    }
}

/// `--save-warp` writes the view a run found as a config a later run takes as it is; a run
/// that found no road writes nothing (there is no view to hand on) and says so.
#[test]
fn save_warp_keeps_a_found_view_and_refuses_a_missing_one() {
    let dir = tempfile::tempdir().unwrap();
    let saved = dir.path().join("view.toml");
    let summary = dir.path().join("again.json");
    let clip = crate::common::sample_clip();
    crate::common::lanetrack()
        .args([
            "run",
            clip.to_str().unwrap(),
            "--no-video",
            "-q",
            "--save-warp",
        ])
        .arg(&saved)
        .assert()
        .success();
    let cfg = lanetrack::config::Config::load(&saved).unwrap();
    assert!(cfg.warp_src_given, "the saved view sets [warp] src");
    crate::common::lanetrack()
        .args([
            "run",
            clip.to_str().unwrap(),
            "--no-video",
            "-q",
            "--config",
        ])
        .arg(&saved)
        .arg("--summary")
        .arg(&summary)
        .assert()
        .success();
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["warp"]["source"], "config", "{}", s["warp"]);

    let blank = dir.path().join("blank.mp4");
    crate::common::ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "color=c=gray:s=640x360:d=1:r=25",
        "-c:v",
        "libx264",
        "-pix_fmt",
        "yuv420p",
        blank.to_str().unwrap(),
    ]);
    let none = dir.path().join("none.toml");
    let out = crate::common::lanetrack()
        .args([
            "run",
            blank.to_str().unwrap(),
            "--no-video",
            "-q",
            "--save-warp",
        ])
        .arg(&none)
        .assert()
        .success();
    let err = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(!none.exists(), "a view was saved for a video with no road");
    assert!(err.contains("no view to save"), "{err}");
}

/// A 34° lens tilted 0.08 rad up and turned 0.03 rad on a camera 1.8 m up (960x540, f 1600 px:
/// the road only in the picture's bottom third, from 25 m ahead), rendered by `synth` and run
/// with no flags, is measured within the automatic view's targets (docs/view.md). Before: no dash period was found (the
/// dashes were read down fixed columns the bend and the weave leave, the period below the
/// shortest lag), the length came from the 60° assumed (74 m of 145), the view reached where
/// paint is 1.4 px wide (detected 23 %), and with the near edge more than 20 m ahead the offset
/// was read at the picture's bottom middle (0.51 m RMS, radius 67 % off).
#[test]
fn a_long_lens_tilted_up_is_measured_at_the_car_with_its_length_from_the_dashes() {
    let dir = tempfile::tempdir().unwrap();
    let (warp, e) = synth_mount(dir.path(), (960, 540, 1600.0), (1.8, -0.08, 0.03));
    let get = |k: &str| e[k].as_f64().unwrap_or(f64::INFINITY);
    let summary = format!("{warp} {e}");
    assert_eq!(warp["source"], "auto", "{summary}");
    assert_eq!(warp["length_from"], "dashes", "{summary}");
    assert!(get("detection_rate") >= 0.9, "{summary}");
    assert!(get("lane_width_rms_m") / 3.7 <= 0.05, "{summary}");
    assert!(get("offset_rms_m") <= 0.10, "{summary}");
    assert!(get("radius_rel_err_median") <= 0.15, "{summary}");
}

/// A 100° lens 1.1 m up, level, turned 0.03 rad left (1920x1080, f 800 px: the road seen from
/// 1.8 m ahead), rendered by `synth` and run with no flags, measures the 1 km bend within issue
/// 16's targets. Before: the view ended a share of the way to the horizon, 12 m ahead, 10.3 m
/// long (its length right, from the dashes), and the radius was 17.5 % off.
#[test]
fn a_wide_lens_low_on_the_car_has_a_view_long_enough_to_measure_the_bend() {
    let dir = tempfile::tempdir().unwrap();
    let (warp, e) = synth_mount(dir.path(), (1920, 1080, 800.0), (1.1, 0.0, -0.03));
    let get = |k: &str| e[k].as_f64().unwrap_or(f64::INFINITY);
    let summary = format!("{warp} {e}");
    assert_eq!(warp["source"], "auto", "{summary}");
    assert_eq!(warp["length_from"], "dashes", "{summary}");
    assert!(warp["view_length_m"].as_f64().unwrap() >= 20.0, "{summary}");
    assert!(get("detection_rate") >= 0.9, "{summary}");
    assert!(get("lane_width_rms_m") / 3.7 <= 0.05, "{summary}");
    assert!(get("offset_rms_m") <= 0.10, "{summary}");
    assert!(get("radius_rel_err_median") <= 0.15, "{summary}");
}

/// The `gentle` drive (150 frames, seed 1) through a distortion-free camera of `(width, height,
/// focal px)` at `(height m, pitch rad, yaw rad)`, rendered by `synth` into `dir` and run with
/// no flags; the run summary's `warp` and `lanetrack eval`'s figures.
fn synth_mount(
    dir: &Path,
    lens: (u32, u32, f64),
    mount: (f64, f64, f64),
) -> (serde_json::Value, serde_json::Value) {
    let (w, h, f) = lens;
    let cam = dir.join("lens.toml");
    let model = CameraModel::pinhole(f, f, w as f64 / 2.0, h as f64 / 2.0, w, h);
    CameraFile::from_model(model).save(&cam).unwrap();
    let base = dir.join("mount");
    let file = |ext: &str| base.with_extension(ext);
    let (height, pitch, yaw) = (
        mount.0.to_string(),
        mount.1.to_string(),
        mount.2.to_string(),
    );
    crate::common::lanetrack()
        .args([
            "synth",
            "--scenario",
            "gentle",
            "--frames",
            "150",
            "--seed",
            "1",
        ])
        .args(["--camera-height", &height, "--camera-pitch", &pitch])
        .args(["--camera-yaw", &yaw, "--camera"])
        .arg(&cam)
        .arg("-o")
        .arg(file("mp4"))
        .assert()
        .success();
    crate::common::lanetrack()
        .arg("run")
        .arg(file("mp4"))
        .args(["--no-video", "--quiet", "--report"])
        .arg(file("jsonl"))
        .arg("--summary")
        .arg(file("summary.json"))
        .assert()
        .success();
    let e = crate::common::eval_json(&file("jsonl"), &file("truth.jsonl"), &file("eval.json"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(file("summary.json")).unwrap()).unwrap();
    (summary["warp"].clone(), e)
}
