//! `lanetrack run` with several inputs or a directory: outputs per file, the overall summary,
//! bad files skipped, names that clash, Ctrl-C.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::common::*;
use serde_json::Value;

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("JSON")
}

fn video_frames(path: &Path) -> u64 {
    let p = probe(path);
    stream(&p, "video").unwrap()["nb_read_frames"]
        .as_str()
        .unwrap()
        .parse()
        .unwrap()
}

fn batch(args: &[&Path], extra: &[&str]) -> assert_cmd::assert::Assert {
    lanetrack()
        .arg("run")
        .args(args)
        .args(["--preset", "ultrafast", "--jobs", "2", "--threads", "2"])
        .args(extra)
        .timeout(Duration::from_secs(300))
        .assert()
}

/// The entry of `batch.json` for the input whose path ends with `name`.
fn entry<'a>(summary: &'a Value, name: &str) -> &'a Value {
    summary["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["input"].as_str().unwrap().ends_with(name))
        .unwrap_or_else(|| panic!("{name} not in batch summary: {summary}"))
}

/// Video, report and summary of a processed input agree with each other and with `frames`.
fn assert_outputs(out: &Path, name: &str, frames: u64) {
    assert_eq!(video_frames(&out.join(format!("{name}.lanes.mp4"))), frames);
    assert!(decode_errors(&out.join(format!("{name}.lanes.mp4"))).is_empty());
    assert_eq!(
        read_jsonl(&out.join(format!("{name}.jsonl"))).len() as u64,
        frames
    );
    let s = read_json(&out.join(format!("{name}.summary.json")));
    assert_eq!(s["frames"], frames);
}

#[test]
fn one_bad_file_among_good_ones_is_reported_and_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = from_sample(d, "a.mp4", &["-t", "1", "-c", "copy"]);
    let b = from_sample(d, "b.mkv", &["-t", "0.6", "-an", "-c:v", "copy"]);
    // Not a video at all, but named like one.
    let junk = d.join("junk.mp4");
    std::fs::write(&junk, "this is a text file, not a video\n".repeat(100)).unwrap();
    // A real MP4 with its bytes cut in half (the index is at the end, so it cannot be opened).
    let full = from_sample(d, "whole.mp4", &["-t", "1", "-c", "copy"]);
    let bytes = std::fs::read(&full).unwrap();
    let cut = d.join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    // Index first, then cut: readable up to the cut, so processed that far, kept, and flagged.
    let fast = from_sample(
        d,
        "fast.mp4",
        &["-t", "1", "-c", "copy", "-movflags", "+faststart"],
    );
    let bytes = std::fs::read(&fast).unwrap();
    let short = d.join("short.mp4");
    std::fs::write(&short, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out = d.join("out");

    let assert = batch(
        &[&a, &junk, &b, &cut, &short],
        &["-o", out.to_str().unwrap()],
    )
    .code(1);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(
        stderr.contains("junk.mp4") && stderr.contains("cut.mp4"),
        "{stderr}"
    );

    assert_outputs(&out, "a", 25);
    assert_outputs(&out, "b", 15);
    let s = read_json(&out.join("batch.json"));
    assert_eq!(entry(&s, "a.mp4")["status"], "ok");
    assert_eq!(entry(&s, "b.mkv")["status"], "ok");
    assert_eq!(entry(&s, "b.mkv")["frames"], 15);
    for bad in ["junk.mp4", "cut.mp4"] {
        let e = entry(&s, bad);
        assert_eq!(e["status"], "failed", "{e}");
        assert_eq!(e["frames"], 0);
        let why = e["error"].as_str().unwrap();
        assert!(why.contains(bad), "error names the file: {why}");
        assert!(e["output"].is_null());
    }
    let damaged = entry(&s, "short.mp4");
    assert_eq!(damaged["status"], "damaged", "{damaged}");
    let kept = damaged["frames"].as_u64().unwrap();
    assert!(kept > 0 && kept < 25, "{kept} frames of the cut file");
    assert_outputs(&out, "short", kept);
    let t = &s["totals"];
    assert_eq!(
        (&t["files"], &t["ok"], &t["failed"], &t["damaged"]),
        (&5.into(), &2.into(), &2.into(), &1.into())
    );
    assert_eq!(t["frames"], 40 + kept);
    assert!(t["fps"].as_f64().unwrap() > 0.0);
    assert_eq!(s["interrupted"], false);
    // Nothing at all for the bad files, and no temporary files left.
    let mut left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        [
            "a.jsonl",
            "a.lanes.mp4",
            "a.summary.json",
            "b.jsonl",
            "b.lanes.mp4",
            "b.summary.json",
            "batch.json",
            "short.jsonl",
            "short.lanes.mp4",
            "short.summary.json"
        ]
    );
}

#[test]
fn a_directory_means_its_videos_in_name_order() {
    let dir = tempfile::tempdir().unwrap();
    let clips = dir.path().join("clips");
    std::fs::create_dir(&clips).unwrap();
    from_sample(&clips, "z.MOV", &["-t", "0.4", "-c", "copy"]);
    from_sample(&clips, "m.mp4", &["-t", "0.6", "-c", "copy"]);
    std::fs::write(clips.join("notes.txt"), "not a video").unwrap();
    // An output of an earlier run in the same folder is not an input.
    from_sample(&clips, "old.lanes.mp4", &["-t", "0.2", "-c", "copy"]);
    let out = dir.path().join("out");

    batch(&[&clips], &["-o", out.to_str().unwrap(), "--quiet"]).success();
    let s = read_json(&out.join("batch.json"));
    let inputs: Vec<&str> = s["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    assert_eq!(inputs, ["m", "z"]);
    assert_outputs(&out, "m", 15);
    assert_outputs(&out, "z", 10);
    assert_eq!(s["totals"]["ok"], 2);
}

#[test]
fn inputs_with_the_same_stem_do_not_overwrite_each_other() {
    let dir = tempfile::tempdir().unwrap();
    let (d1, d2) = (dir.path().join("d1"), dir.path().join("d2"));
    std::fs::create_dir(&d1).unwrap();
    std::fs::create_dir(&d2).unwrap();
    let first = from_sample(&d1, "clip.mp4", &["-t", "1", "-c", "copy"]);
    let second = from_sample(&d2, "clip.mp4", &["-t", "0.4", "-c", "copy"]);
    let out = dir.path().join("out");
    let reports = dir.path().join("reports");
    std::fs::create_dir(&reports).unwrap();
    let template = format!("{}/{{name}}.frames.jsonl", reports.display());

    batch(
        &[&first, &second],
        &[
            "-o",
            out.to_str().unwrap(),
            "--report",
            &template,
            "--quiet",
        ],
    )
    .success();
    assert_eq!(video_frames(&out.join("clip.lanes.mp4")), 25);
    assert_eq!(video_frames(&out.join("clip-2.lanes.mp4")), 10);
    assert_eq!(read_jsonl(&reports.join("clip.frames.jsonl")).len(), 25);
    assert_eq!(read_jsonl(&reports.join("clip-2.frames.jsonl")).len(), 10);
    let s1 = read_json(&out.join("clip.summary.json"));
    let s2 = read_json(&out.join("clip-2.summary.json"));
    assert_eq!(PathBuf::from(s1["input"].as_str().unwrap()), first);
    assert_eq!(PathBuf::from(s2["input"].as_str().unwrap()), second);
}

#[test]
fn batch_flags_that_cannot_work_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let a = from_sample(dir.path(), "a.mp4", &["-t", "0.2", "-c", "copy"]);
    let b = from_sample(dir.path(), "b.mp4", &["-t", "0.2", "-c", "copy"]);
    let file = dir.path().join("one.jsonl");
    // One report file for two inputs would be overwritten.
    let assert = batch(&[&a, &b], &["--report", file.to_str().unwrap()]).code(2);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(
        stderr.contains("--report") && stderr.contains("{name}"),
        "{stderr}"
    );
    // -o naming an existing file.
    let assert = batch(&[&a, &b], &["-o", a.to_str().unwrap()]).code(2);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(stderr.contains("-o is a directory"), "{stderr}");
    // --summary template without {name}: the two summaries would collide.
    batch(&[&a, &b], &["--summary", "same.json"]).code(2);
    // Batch-only flags with one input.
    lanetrack()
        .args(["run", "--jobs", "2"])
        .arg(&a)
        .assert()
        .code(2);
    let listed: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(listed.len(), 2, "nothing was written");
}

#[test]
fn sigint_stops_the_batch_and_keeps_what_was_done() {
    use std::process::{Command, Stdio};
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.mp4");
    let b = dir.path().join("b.mp4");
    std::fs::copy(sample_clip(), &a).unwrap();
    std::fs::copy(sample_clip(), &b).unwrap();
    let out = dir.path().join("out");
    // One file at a time and a slow preset, so the first is still running when the signal comes.
    let child = Command::new(assert_cmd::cargo::cargo_bin("lanetrack"))
        .args(["run", "--quiet", "--preset", "medium", "--jobs", "1", "-o"])
        .arg(&out)
        .arg(&a)
        .arg(&b)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    assert!(
        wait_for_first_report_line(&out, Duration::from_secs(120)),
        "no frame was tracked"
    );
    let status = Command::new("kill")
        .arg("-INT")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");

    let s = read_json(&out.join("batch.json"));
    assert_eq!(s["interrupted"], true);
    let first = entry(&s, "a.mp4");
    assert_eq!(first["status"], "interrupted", "{s}");
    let n = first["frames"].as_u64().unwrap();
    assert!(n > 0 && n < 125, "{n} frames");
    // The stopped file's outputs are complete and agree; the other was never started.
    assert_eq!(video_frames(&out.join("a.lanes.mp4")), n);
    assert!(decode_errors(&out.join("a.lanes.mp4")).is_empty());
    assert_eq!(read_jsonl(&out.join("a.jsonl")).len() as u64, n);
    assert_eq!(entry(&s, "b.mp4")["status"], "not_started");
    assert!(!out.join("b.lanes.mp4").exists());
}
