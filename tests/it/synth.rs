//! `lanetrack synth` end to end: a playable video plus a truth line per frame, deterministic.

use crate::common::*;

#[test]
fn same_seed_gives_byte_identical_video_and_truth() {
    let dir = tempfile::tempdir().unwrap();
    let mut videos = Vec::new();
    let mut truths = Vec::new();
    for (name, seed) in [("a", "7"), ("b", "7"), ("c", "8")] {
        let out = dir.path().join(format!("{name}.mp4"));
        lanetrack()
            .args([
                "synth",
                "--scenario",
                "shadows",
                "--frames",
                "12",
                "--seed",
                seed,
                "-o",
            ])
            .arg(&out)
            .assert()
            .success();
        let p = probe(&out);
        let v = stream(&p, "video").unwrap();
        assert_eq!(v["nb_read_frames"], "12");
        assert_eq!(v["r_frame_rate"], "30/1");
        assert!(decode_errors(&out).is_empty());
        let truth = read_jsonl(&dir.path().join(format!("{name}.truth.jsonl")));
        assert_eq!(truth.len(), 12);
        videos.push(std::fs::read(&out).unwrap());
        truths.push(std::fs::read(dir.path().join(format!("{name}.truth.jsonl"))).unwrap());
    }
    assert_eq!(videos[0], videos[1], "same seed, same bytes");
    assert_eq!(truths[0], truths[1]);
    assert_ne!(videos[0], videos[2], "another seed, another video");
}

#[test]
fn bad_scenario_or_unwritable_output_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.mp4");
    lanetrack()
        .args(["synth", "--scenario", "moon", "-o"])
        .arg(&out)
        .assert()
        .code(2);
    let a = lanetrack()
        .args(["synth", "--frames", "3", "-o"])
        .arg(dir.path().join("missing/x.mp4"))
        .assert()
        .code(1);
    assert!(String::from_utf8_lossy(&a.get_output().stderr).contains("x.mp4"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn new_scenarios_render_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let cam = dir.path().join("small.camera.toml");
    let camera = lanetrack::synth::udacity_camera()
        .scaled_to(320, 180)
        .unwrap()
        .0;
    lanetrack::camera::CameraFile::from_model(camera)
        .save(&cam)
        .unwrap();
    for sc in ["noise", "blur", "night", "double-yellow", "curvy"] {
        let out = dir.path().join(format!("{sc}.mp4"));
        lanetrack()
            .args(["synth", "--scenario", sc, "--frames", "3", "--camera"])
            .arg(&cam)
            .arg("-o")
            .arg(&out)
            .assert()
            .success();
        let p = probe(&out);
        assert_eq!(stream(&p, "video").unwrap()["nb_read_frames"], "3", "{sc}");
        let truth = read_jsonl(&dir.path().join(format!("{sc}.truth.jsonl")));
        assert_eq!(truth.len(), 3, "{sc}");
        let points = truth
            .iter()
            .flat_map(|t| t["lanes"].as_array().unwrap().iter())
            .flat_map(|l| l.as_array().unwrap().iter())
            .filter(|x| x.as_f64().unwrap() >= 0.0)
            .count();
        match sc {
            // No road, or no marking left to see: nothing is labelled.
            "noise" | "blur" => assert_eq!(points, 0, "{sc}"),
            _ => assert!(points > 10, "{sc}: {points} labelled points"),
        }
    }
}
