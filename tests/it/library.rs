//! The crate used from Rust: the `offsets` example (compiled into this test and run on the sample
//! clip) and the `Pipeline` builder's outputs matching the binary's.

#[path = "../../examples/offsets.rs"]
mod offsets;

use crate::common::*;
use lanetrack::report::FrameRecord;
use lanetrack::Pipeline;

fn sample_camera() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/udacity_camera.toml")
}

#[test]
fn offsets_example_prints_one_line_per_frame_matching_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let mut out = Vec::new();
    let done = offsets::print_offsets(&sample_clip(), &sample_camera(), &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "time_s\toffset_m\tradius_m");
    assert_eq!(lines.len() - 1, 125);
    assert_eq!(done.summary.frames, 125);

    // The same numbers as the binary's report of the same clip.
    let report = dir.path().join("r.jsonl");
    lanetrack()
        .args(["run", "--quiet", "--no-video", "--report"])
        .arg(&report)
        .assert()
        .success();
    let records = read_jsonl(&report);
    assert_eq!(records.len(), 125);
    let mut tracked = 0;
    for (line, rec) in lines[1..].iter().zip(&records) {
        let cols: Vec<&str> = line.split('\t').collect();
        let t: f64 = cols[0].parse().unwrap();
        assert!((t - rec["pts_s"].as_f64().unwrap()).abs() < 1e-3, "{line}");
        match rec["offset_m"].as_f64() {
            Some(o) => {
                tracked += 1;
                assert!(
                    (cols[1].parse::<f64>().unwrap() - o).abs() <= 0.005,
                    "{line}"
                );
            }
            None => assert_eq!(cols[1], "-", "{line}"),
        }
    }
    assert!(tracked > 100, "only {tracked} frames had a lane");
}

#[test]
fn builder_writes_video_and_report_and_calls_back_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let clip = from_sample(dir.path(), "c.mp4", &["-t", "1", "-c", "copy"]);
    let out = dir.path().join("c.lanes.mp4");
    let report = dir.path().join("c.jsonl");
    let mut frames = Vec::new();
    let done = Pipeline::new(&clip)
        .output(&out)
        .report(&report)
        .threads(2)
        .on_frame(|r: &FrameRecord| frames.push(r.frame))
        .run()
        .unwrap();
    assert_eq!(done.summary.frames, 25);
    assert_eq!(frames, (0..25).collect::<Vec<u64>>());
    assert_eq!(read_jsonl(&report).len(), 25);
    let p = probe(&out);
    assert_eq!(stream(&p, "video").unwrap()["nb_read_frames"], "25");
    assert_eq!(done.summary.output.as_deref(), Some(out.to_str().unwrap()));
}

#[test]
fn failing_sink_ends_the_run_and_leaves_no_files() {
    let dir = tempfile::tempdir().unwrap();
    let clip = from_sample(dir.path(), "c.mp4", &["-t", "1", "-c", "copy"]);
    let out = dir.path().join("o.mp4");
    let report = dir.path().join("o.jsonl");
    let mut sink = |r: &FrameRecord| {
        if r.frame == 10 {
            Err(std::io::Error::other("disk full"))
        } else {
            Ok(())
        }
    };
    let err = Pipeline::new(&clip)
        .output(&out)
        .report(&report)
        .sink(&mut sink)
        .run()
        .unwrap_err();
    assert!(err.to_string().contains("disk full"), "{err}");
    assert!(err.to_string().contains("c.mp4"), "{err}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["c.mp4"], "only the input is left");
}

#[test]
fn stop_flag_keeps_a_valid_video_of_the_frames_done() {
    use std::sync::atomic::{AtomicBool, Ordering};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.mp4");
    let stop = AtomicBool::new(false);
    let done = Pipeline::new(sample_clip())
        .output(&out)
        .stop_flag(&stop)
        .on_frame(|r: &FrameRecord| {
            if r.frame == 30 {
                stop.store(true, Ordering::SeqCst);
            }
        })
        .run()
        .unwrap();
    assert!(done.interrupted());
    let n = done.summary.frames;
    assert!(n > 30 && n < 125, "{n} frames");
    let p = probe(&out);
    assert_eq!(
        stream(&p, "video").unwrap()["nb_read_frames"],
        n.to_string()
    );
    assert!(decode_errors(&out).is_empty());
}

#[test]
fn stopped_before_the_run_begins_writes_nothing() {
    use std::sync::atomic::AtomicBool;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.mp4");
    let report = dir.path().join("o.jsonl");
    let stop = AtomicBool::new(true);
    // Several times: the flag set before the run must end it the same way each time.
    for _ in 0..5 {
        let err = Pipeline::new(sample_clip())
            .output(&out)
            .report(&report)
            .stop_flag(&stop)
            .run()
            .unwrap_err();
        assert!(
            matches!(
                err,
                lanetrack::RunError::Video(lanetrack::video::VideoError::OpenStopped { .. })
            ),
            "{err}"
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
