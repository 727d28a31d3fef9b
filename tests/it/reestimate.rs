//! Issue 16, "it keeps checking": a camera that moves for good during a file gets its view
//! estimated again from there, each file of a batch gets its own view, and footage from one
//! mount is never re-estimated. The moved camera is two synthetic clips of different mounts
//! joined with ffmpeg's concat demuxer.

use std::path::{Path, PathBuf};

use lanetrack::report::{FrameRecord, WarpOrigin};
use lanetrack::{Pipeline, WarpMode};
use serde_json::Value;

use crate::common::{ffmpeg, lanetrack};

/// Frames of each half (30 fps): the join is at `JOIN_S`.
const HALF: u32 = 180;
const JOIN_S: f64 = 6.0;

/// Two synthetic straight roads, `a` at the default mount and `b` from a camera turned 0.12 rad
/// right, tilted 0.055 rad further down and 0.25 m higher (a remounted camera), and both joined
/// into `ab` (re-encoded with a keyframe a second, as dashcams write them).
fn mounts(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let synth = |name: &str, seed: &str, mount: &[&str]| {
        let p = dir.join(name);
        lanetrack()
            .arg("synth")
            .arg("-o")
            .arg(&p)
            .args(["--frames", &HALF.to_string(), "--seed", seed])
            .args(mount)
            .assert()
            .success();
        p
    };
    let a = synth("a.mp4", "1", &[]);
    let b = synth(
        "b.mp4",
        "2",
        &[
            "--camera-yaw",
            "0.12",
            "--camera-pitch",
            "0.02",
            "--camera-height",
            "1.6",
        ],
    );
    let list = dir.join("list.txt");
    std::fs::write(
        &list,
        format!("file '{}'\nfile '{}'\n", a.display(), b.display()),
    )
    .unwrap();
    let ab = dir.join("ab.mp4");
    ffmpeg(&[
        "-f",
        "concat",
        "-safe",
        "0",
        "-i",
        list.to_str().unwrap(),
        "-c:v",
        "libx264",
        "-preset",
        "veryfast",
        "-g",
        "30",
        "-pix_fmt",
        "yuv420p",
        ab.to_str().unwrap(),
    ]);
    (a, b, ab)
}

/// Mean reported offset (metres) of the frames after the join that report one.
fn mean_offset_after_join(recs: &[FrameRecord]) -> f64 {
    let o: Vec<f64> = recs
        .iter()
        .filter(|r| r.pts_s >= JOIN_S)
        .filter_map(|r| r.offset_m)
        .collect();
    o.iter().sum::<f64>() / o.len().max(1) as f64
}

/// Share of the frames before and after the join whose own measurement passed the checks.
fn halves(recs: &[FrameRecord]) -> (f64, f64) {
    let rate = |part: Vec<&FrameRecord>| {
        part.iter().filter(|r| r.detected).count() as f64 / part.len().max(1) as f64
    };
    (
        rate(recs.iter().filter(|r| r.pts_s < JOIN_S).collect()),
        rate(recs.iter().filter(|r| r.pts_s >= JOIN_S).collect()),
    )
}

#[test]
fn a_camera_that_moved_midway_is_estimated_again_near_the_move() {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, ab) = mounts(dir.path());
    let mut recs = Vec::new();
    let done = Pipeline::new(&ab)
        .threads(2)
        .on_frame(|r| recs.push(r.clone()))
        .run()
        .unwrap();
    assert_eq!(recs.len(), 2 * HALF as usize);
    let w = done.summary.warp.clone().unwrap();
    assert_eq!(w.source, WarpOrigin::Auto, "{w:?}");
    assert_eq!(w.reestimated.len(), 1, "{w:#?}");
    let r = &w.reestimated[0];
    // The move lies between the two samples named (a frame's slack: the first frame of the
    // second clip may count as before), and the view switches half way between them, so
    // within half the sample spacing (here about a second) of the join.
    let [t0, t1] = r.moved_between_s;
    assert!(
        t0 <= JOIN_S + 1.5 / 30.0 && t1 >= JOIN_S - 1.5 / 30.0,
        "{r:?}"
    );
    assert!(t1 - t0 <= 1.5, "sampled {:.2} s apart: {r:?}", t1 - t0);
    assert!((r.from_s - JOIN_S).abs() <= (t1 - t0) / 2.0 + 0.1, "{r:?}");
    // The second camera looks further left (turned right) and its horizon is higher (tilted
    // down): the vanishing point moved left and up.
    assert!(
        r.vp_shift_px[0] < -80.0 && r.vp_shift_px[1] < -30.0,
        "{r:?}"
    );
    assert!(
        done.warnings.iter().any(|m| m.contains("the camera moved")),
        "{:?}",
        done.warnings
    );
    let (before, after) = halves(&recs);
    let offset = mean_offset_after_join(&recs);
    eprintln!(
        "moved camera, re-estimated: detected {before:.3} before, {after:.3} after the join; \
         mean offset after {offset:+.2} m"
    );
    assert!(before >= 0.9 && after >= 0.9, "{before:.3} / {after:.3}");
    // The synthetic car weaves about the lane's centre.
    assert!(
        offset.abs() < 0.2,
        "mean offset after the join {offset:+.2} m"
    );

    // Without estimating again (the first view kept for the whole run) the second half is
    // missed or measured wrong: the turned camera's road read through the first camera's view
    // (measured: a third of its frames not detected, and the car put 0.7 m off the centre on
    // the others). What the re-estimate is for.
    let mut config = lanetrack::config::Config::default();
    config.lane.warp = done.warp.clone().unwrap();
    let mut kept = Vec::new();
    Pipeline::new(&ab)
        .threads(2)
        .config(config)
        .warp_mode(WarpMode::Config)
        .on_frame(|r| kept.push(r.clone()))
        .run()
        .unwrap();
    let (before, after) = halves(&kept);
    let offset = mean_offset_after_join(&kept);
    eprintln!(
        "moved camera, one view: detected {before:.3} before, {after:.3} after the join; \
         mean offset after {offset:+.2} m"
    );
    assert!(before >= 0.9, "{before:.3}");
    assert!(
        after < 0.7 || offset.abs() > 0.4,
        "the first view fits the second camera: detected {after:.3}, offset {offset:+.2} m"
    );
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("JSON")
}

#[test]
fn each_file_of_a_batch_gets_its_own_view() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, _) = mounts(dir.path());
    let out = dir.path().join("out");
    lanetrack()
        .arg("run")
        .args([&a, &b])
        .arg("-o")
        .arg(&out)
        .args(["--no-video", "--jobs", "1", "--threads", "2"])
        .assert()
        .success();
    let vp = |name: &str| {
        let s = read_json(&out.join(format!("{name}.summary.json")));
        let w = &s["warp"];
        assert_eq!(w["source"], "auto", "{w}");
        // One mount per file: nothing to estimate again.
        assert!(w.get("reestimated").is_none(), "{w}");
        let v = w["vanishing_point"].as_array().unwrap();
        let lane = &s["lane"]["detection_rate"];
        assert!(lane.as_f64().unwrap() >= 0.9, "{name}: {lane}");
        (v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
    };
    let (va, vb) = (vp("a"), vp("b"));
    // b's camera turned right and down: its own estimate sits well left of and above a's.
    assert!(va.0 - vb.0 > 80.0 && va.1 - vb.1 > 30.0, "{va:?} {vb:?}");
}
