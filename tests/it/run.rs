//! `lanetrack run` end to end: the real binary on real footage and on variants made with ffmpeg.

use std::path::Path;
use std::time::Duration;

use crate::common::*;

fn run_ok(input: &Path, output: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    run_cmd(input, output, extra).success()
}

/// Same frame count, frame rate, duration (within a frame) and audio as the input; clean decode.
fn assert_same_timing(input: &Path, output: &Path) {
    let (pi, po) = (probe(input), probe(output));
    let (vi, vo) = (stream(&pi, "video").unwrap(), stream(&po, "video").unwrap());
    assert_eq!(vo["codec_name"], "h264");
    assert_eq!(vi["nb_read_frames"], vo["nb_read_frames"], "frame count");
    assert_eq!(vi["r_frame_rate"], vo["r_frame_rate"], "frame rate");
    let fps = {
        let r: Vec<f64> = vi["r_frame_rate"]
            .as_str()
            .unwrap()
            .split('/')
            .map(|x| x.parse().unwrap())
            .collect();
        r[0] / r[1]
    };
    let (di, d_o) = (num(&vi["duration"]), num(&vo["duration"]));
    assert!(
        (di - d_o).abs() <= 1.0 / fps + 1e-6,
        "video duration {di} vs {d_o}"
    );
    if let Some(ai) = stream(&pi, "audio") {
        let ao = stream(&po, "audio").expect("audio stream copied");
        assert_eq!(ai["codec_name"], ao["codec_name"]);
        assert_eq!(ai["nb_read_frames"], ao["nb_read_frames"], "audio packets");
        assert!(
            (num(&ai["duration"]) - num(&ao["duration"])).abs() < 0.05,
            "audio duration"
        );
    }
    let errors = decode_errors(output);
    assert!(errors.is_empty(), "output decodes with errors: {errors}");
}

#[test]
fn sample_clip_keeps_frames_rate_duration_and_audio() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sample.lanes.mp4");
    let report = dir.path().join("r.jsonl");
    let summary = dir.path().join("s.json");
    run_ok(
        &sample_clip(),
        &out,
        &[
            "--report",
            report.to_str().unwrap(),
            "--summary",
            summary.to_str().unwrap(),
        ],
    );
    assert_same_timing(&sample_clip(), &out);

    let lines = read_jsonl(&report);
    assert_eq!(lines.len(), 125);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["frame"], i as u64);
        assert!((l["pts_s"].as_f64().unwrap() - i as f64 / 25.0).abs() < 1e-9);
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["frames"], 125);
    assert!(s["fps"].as_f64().unwrap() > 0.0);
    for stage in ["decode", "worker", "track", "render", "encode"] {
        assert!(
            s["stages"][stage]["ms_per_frame"].as_f64().is_some(),
            "stage {stage} in summary"
        );
    }
}

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn full_project_video_keeps_timing() {
    let Some(input) = shared_data("project_video.mp4", "full_project_video_keeps_timing") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.mp4");
    run_ok(&input, &out, &["--preset", "ultrafast"]);
    assert_same_timing(&input, &out);
}

#[test]
fn vfr_input_keeps_its_timestamps() {
    let dir = tempfile::tempdir().unwrap();
    // Drop frames 10..=20 and 30..=32 without re-timing: the gaps make the stream variable-rate.
    let vfr = from_sample(
        dir.path(),
        "vfr.mp4",
        &[
            "-t",
            "2",
            "-an",
            "-vf",
            "select='not(between(n\\,10\\,20))*not(between(n\\,30\\,32))'",
            "-fps_mode",
            "vfr",
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
        ],
    );
    let out = dir.path().join("vfr.lanes.mp4");
    run_ok(&vfr, &out, &[]);
    let (ti, to) = (frame_times(&vfr), frame_times(&out));
    assert_eq!(ti.len(), 50 - 11 - 3);
    assert_eq!(ti.len(), to.len());
    for (a, b) in ti.iter().zip(&to) {
        assert!((a - b).abs() < 1e-3, "frame time {a} became {b}");
    }
}

#[test]
fn odd_sized_input_is_padded_to_even() {
    let dir = tempfile::tempdir().unwrap();
    let odd = from_sample(
        dir.path(),
        "odd.mkv",
        &["-t", "1", "-an", "-vf", "scale=1279:719", "-c:v", "ffv1"],
    );
    let out = dir.path().join("odd.mp4");
    run_ok(&odd, &out, &[]);
    let p = probe(&out);
    let v = stream(&p, "video").unwrap();
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(1280), Some(720))
    );
    assert_eq!(v["nb_read_frames"], "25");
    // The picture itself is unchanged: compare rows 150..400, clear of the overlay (text at the top, lane and stats at the bottom).
    let (a, b) = (
        gray_frame(&odd, 10, dir.path()),
        gray_frame(&out, 10, dir.path()),
    );
    let mut diff = 0.0;
    for y in 150..400 {
        for x in 0..1279 {
            diff += (a.get_pixel(x, y)[0] as f64 - b.get_pixel(x, y)[0] as f64).abs();
        }
    }
    let mean = diff / (250.0 * 1279.0);
    assert!(mean < 2.0, "mean luma difference {mean}");
}

#[test]
fn full_range_yuvj420p_stays_full_range() {
    let dir = tempfile::tempdir().unwrap();
    let j = from_sample(
        dir.path(),
        "j.mkv",
        &[
            "-t", "1", "-an", "-c:v", "mjpeg", "-q:v", "2", "-pix_fmt", "yuvj420p",
        ],
    );
    assert_eq!(stream(&probe(&j), "video").unwrap()["pix_fmt"], "yuvj420p");
    let out = dir.path().join("j.mp4");
    run_ok(&j, &out, &[]);
    let v = stream(&probe(&out), "video").unwrap().clone();
    assert_eq!(v["color_range"], "pc", "output tagged full range");
    // If the range were mishandled, levels would be squeezed or stretched by ~14%.
    let (a, b) = (
        gray_frame(&j, 5, dir.path()),
        gray_frame(&out, 5, dir.path()),
    );
    let mean = |img: &image::GrayImage| {
        let s: f64 = (150..400)
            .flat_map(|y| (0..1280).map(move |x| (x, y)))
            .map(|(x, y)| img.get_pixel(x, y)[0] as f64)
            .sum();
        s / (250.0 * 1280.0)
    };
    let (ma, mb) = (mean(&a), mean(&b));
    assert!((ma - mb).abs() < 2.0, "mean luma {ma} vs {mb}");
}

#[test]
fn thread_count_does_not_change_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let mut reports = Vec::new();
    for t in ["1", "4"] {
        let r = dir.path().join(format!("r{t}.jsonl"));
        lanetrack()
            .args(["run", "--no-video", "--quiet", "--threads", t, "--report"])
            .arg(&r)
            .arg(sample_clip())
            .timeout(Duration::from_secs(300))
            .assert()
            .success();
        reports.push(std::fs::read_to_string(&r).unwrap());
    }
    assert_eq!(reports[0].lines().count(), 125);
    assert_eq!(reports[0], reports[1]);
}

#[test]
fn skipping_the_picture_does_not_change_the_numbers() {
    // --no-video skips the lens correction and drawing of the output picture; every number in
    // the report must be what a run that writes the video reports.
    let dir = tempfile::tempdir().unwrap();
    let (with, without) = (
        dir.path().join("with.jsonl"),
        dir.path().join("without.jsonl"),
    );
    lanetrack()
        .args(["run", "--quiet", "-o"])
        .arg(dir.path().join("out.mp4"))
        .arg("--report")
        .arg(&with)
        .timeout(Duration::from_secs(300))
        .assert()
        .success();
    lanetrack()
        .args(["run", "--quiet", "--no-video", "--report"])
        .arg(&without)
        .timeout(Duration::from_secs(300))
        .assert()
        .success();
    let (a, b) = (
        std::fs::read_to_string(&with).unwrap(),
        std::fs::read_to_string(&without).unwrap(),
    );
    assert_eq!(a.lines().count(), 125);
    assert!(a.contains("\"detected\":true"), "the sample clip has lanes");
    assert_eq!(a, b);
}

#[test]
fn injected_stage_errors_end_the_run_and_leave_no_output() {
    for fault in [
        "worker:30",
        "track:30",
        "render:30",
        "encode:30",
        "decode:30:panic",
        "worker:7:panic",
        "track:30:panic",
        "render:30:panic",
        "encode:30:panic",
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o.mp4");
        let report = dir.path().join("o.jsonl");
        let assert = lanetrack()
            .env("LANETRACK_FAULT", fault)
            .args(["run", "--quiet", "-o"])
            .arg(&out)
            .arg("--report")
            .arg(&report)
            .arg(sample_clip())
            .timeout(Duration::from_secs(120))
            .assert()
            .code(1);
        let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
        let stage = fault.split(':').next().unwrap();
        let last = stderr.lines().last().unwrap_or_default();
        assert!(
            last.contains(stage),
            "{fault}: error names the stage: {stderr}"
        );
        assert!(
            !last.contains("channel") && !last.contains("aborted"),
            "{fault}: root cause, not a symptom: {last}"
        );
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "{fault}: files left behind: {left:?}");
    }
}

fn assert_clean_failure(input: &Path, expect: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.mp4");
    let assert = lanetrack()
        .arg("run")
        .arg(input)
        .arg("-o")
        .arg(&out)
        .timeout(Duration::from_secs(60))
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert_eq!(
        stderr.lines().count(),
        1,
        "one line for {}: {stderr}",
        input.display()
    );
    assert!(
        stderr.contains(expect),
        "{}: expected {expect:?} in {stderr}",
        input.display()
    );
    assert!(
        stderr.contains(&*input.file_name().unwrap().to_string_lossy()),
        "names the file: {stderr}"
    );
    assert!(!stderr.contains("panicked"));
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing left in the output directory"
    );
}

#[test]
fn bad_inputs_fail_with_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert_clean_failure(&d.join("missing.mp4"), "no such file");
    // A directory is a batch of its videos (tests/it/batch.rs); one with none is a usage error.
    std::fs::create_dir(d.join("folder.mp4")).unwrap();
    let assert = lanetrack()
        .arg("run")
        .arg(d.join("folder.mp4"))
        .arg("-o")
        .arg(d.join("out"))
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("folder.mp4: no video files in it"),
        "{stderr}"
    );
    assert!(!d.join("out").exists());
    std::fs::write(d.join("empty.mp4"), b"").unwrap();
    assert_clean_failure(&d.join("empty.mp4"), "file is empty");
    std::fs::write(d.join("text.mp4"), "this is not a video\n".repeat(50)).unwrap();
    assert_clean_failure(&d.join("text.mp4"), "cannot open as video");
    let audio = d.join("audio.m4a");
    ffmpeg(&[
        "-i",
        sample_clip().to_str().unwrap(),
        "-vn",
        "-c",
        "copy",
        audio.to_str().unwrap(),
    ]);
    assert_clean_failure(&audio, "no video stream");
}

#[test]
fn truncated_mp4_with_index_at_the_end_cannot_be_opened() {
    // The bundled clip was written by ffmpeg without faststart: its index (moov) is at the end,
    // so the first half is just media data.
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(sample_clip()).unwrap();
    let cut = dir.path().join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert_clean_failure(&cut, "moov atom not found");
}

#[test]
fn truncated_mp4_with_index_first_is_an_error_but_keeps_what_was_read() {
    let dir = tempfile::tempdir().unwrap();
    let fast = from_sample(
        dir.path(),
        "fast.mp4",
        &["-c", "copy", "-movflags", "+faststart"],
    );
    let bytes = std::fs::read(&fast).unwrap();
    let cut = dir.path().join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = dir.path().join("cut.lanes.mp4");
    let assert = lanetrack()
        .arg("run")
        .arg(&cut)
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .timeout(Duration::from_secs(60))
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).into_owned();
    assert!(
        stderr.contains("cut.mp4") && stderr.contains("truncated"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"));
    // What could be read was processed into a valid file.
    let p = probe(&out);
    let n: u64 = stream(&p, "video").unwrap()["nb_read_frames"]
        .as_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(n > 20 && n < 125, "{n} frames kept");
    assert!(decode_errors(&out).is_empty());
}

#[test]
fn sigint_and_sigterm_finish_a_valid_file_of_the_frames_done() {
    use std::process::{Command, Stdio};
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("i.mp4");
        let report = dir.path().join("i.jsonl");
        let summary = dir.path().join("i.json");
        // A slow preset so the run is still going when the signal arrives.
        let child = Command::new(assert_cmd::cargo::cargo_bin("lanetrack"))
            .args(["run", "--quiet", "--preset", "medium", "-o"])
            .arg(&out)
            .arg("--report")
            .arg(&report)
            .arg("--summary")
            .arg(&summary)
            .arg(sample_clip())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        assert!(
            wait_for_first_report_line(dir.path(), Duration::from_secs(120)),
            "SIG{sig}: no frame was tracked"
        );
        let status = Command::new("kill")
            .arg(format!("-{sig}"))
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(status.success());
        let output = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        if output.status.code() == Some(0) {
            panic!("SIG{sig}: the run finished before the signal; make the test input longer");
        }
        assert_eq!(output.status.code(), Some(code), "SIG{sig}: {stderr}");
        let reported = read_jsonl(&report).len() as i64;
        let p = probe(&out);
        let n: i64 = stream(&p, "video").unwrap()["nb_read_frames"]
            .as_str()
            .unwrap()
            .parse()
            .unwrap();
        assert!(n > 0 && n < 125, "SIG{sig}: {n} frames");
        assert!(
            (n - reported).abs() <= 3,
            "SIG{sig}: video has {n} frames, report {reported}"
        );
        let sum: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
        assert_eq!(
            sum["interrupted"], true,
            "SIG{sig}: summary says interrupted"
        );
        assert_eq!(
            sum["frames"].as_i64(),
            Some(reported),
            "SIG{sig}: summary and report agree"
        );
        assert!(decode_errors(&out).is_empty());
    }
}
