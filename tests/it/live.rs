//! Issue 31: live streams. A stream that can be read only once (standard input, a FIFO, a live
//! URL) gets its own view, estimated from its first seconds, which are held and then processed,
//! so the report and the video still start at its first frame; `--report -` hands each frame's
//! line to another program as soon as the frame is done.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::Duration;

use serde_json::Value;

use crate::common::*;
use crate::never_lose::{bin, sample_ts, video_frames, wait_within};

/// Feed `bytes` to the child's standard input from a thread, holding the pipe open (as a live
/// sender does) until `release` is dropped or sent to.
fn feed_held_open(child: &mut Child, bytes: Vec<u8>) -> std::sync::mpsc::Sender<()> {
    let mut stdin = child.stdin.take().unwrap();
    let (release, held) = channel::<()>();
    std::thread::spawn(move || {
        // The run may end (and close its end) before taking it all: not this thread's concern.
        let _ = stdin.write_all(&bytes);
        let _ = held.recv();
        drop(stdin);
    });
    release
}

/// Every line the child writes to standard output, sent as it comes.
fn lines_as_they_come(child: &mut Child) -> Receiver<String> {
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

fn parse(line: &str) -> Value {
    serde_json::from_str(line).unwrap_or_else(|e| panic!("not a JSON line ({e}): {line:?}"))
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn detected_share(recs: &[Value]) -> f64 {
    let n = recs.iter().filter(|r| r["detected"] == true).count();
    n as f64 / recs.len().max(1) as f64
}

fn first_lane(recs: &[Value]) -> Option<u64> {
    recs.iter()
        .find(|r| r["lanes"].as_array().is_some_and(|l| !l.is_empty()))
        .and_then(|r| r["frame"].as_u64())
}

#[test]
fn report_lines_reach_standard_output_while_the_input_is_still_open() {
    let dir = tempfile::tempdir().unwrap();
    let ts = sample_ts(dir.path());
    // The default flags: the view is estimated from the stream's first seconds.
    let mut child = bin()
        .args(["run", "-", "--no-video", "--report", "-", "--quiet"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let lines = lines_as_they_come(&mut child);
    let release = feed_held_open(&mut child, std::fs::read(&ts).unwrap());
    let first = lines
        .recv_timeout(Duration::from_secs(120))
        .expect("a report line while the input is still open");
    // The sender still holds the pipe open: the input has not ended, and the run goes on.
    assert!(child.try_wait().unwrap().is_none());
    assert_eq!(parse(&first)["frame"], 0);
    drop(release);
    let (code, stderr) = wait_within(&mut child, Duration::from_secs(120), "--report -");
    assert_eq!(code, Some(0), "{stderr}");
    // Standard output holds the report and nothing else: a JSON object per frame, in order.
    let all: Vec<Value> = std::iter::once(first)
        .chain(lines.iter())
        .map(|l| parse(&l))
        .collect();
    assert_eq!(all.len(), 125, "{stderr}");
    for (i, r) in all.iter().enumerate() {
        assert_eq!(r["frame"].as_u64(), Some(i as u64));
    }
}

#[test]
fn a_report_reader_that_leaves_early_costs_its_lines_not_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("x.mp4");
    let mut child = bin()
        .args(["run"])
        .arg(sample_clip())
        .args(["--warp", "config", "--quiet", "--report", "-", "-o"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // One line read, then the reader goes (`lanetrack ... | head -1`); the lines do not all fit
    // in the pipe, so the run meets the closed end.
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    assert_eq!(parse(&line)["frame"], 0);
    drop(stdout);
    let (code, stderr) = wait_within(&mut child, Duration::from_secs(300), "reader gone");
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stderr.contains("standard output (--report -) was closed by the program reading it"),
        "{stderr}"
    );
    assert!(decode_errors(&out).is_empty());
    assert_eq!(video_frames(&out), 125, "{stderr}");
}

#[test]
fn a_batch_cannot_share_standard_output_for_its_reports() {
    let dir = tempfile::tempdir().unwrap();
    let ts = sample_ts(dir.path());
    let o = lanetrack()
        .arg("run")
        .arg(sample_clip())
        .arg(&ts)
        .args(["--report", "-", "-o"])
        .arg(dir.path().join("out"))
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&o.get_output().stderr).into_owned();
    assert!(
        stderr.contains("--report - (standard output) is for one input"),
        "{stderr}"
    );
}

/// `lanetrack run - ARGS` with `ts` piped into it (closed once sent); its exit code and stderr.
fn run_piped(ts: &Path, args: &[&str]) -> (Option<i32>, String) {
    let mut child = bin()
        .args(["run", "-", "--quiet"])
        .args(args)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(feed_held_open(&mut child, std::fs::read(ts).unwrap()));
    wait_within(&mut child, Duration::from_secs(300), "piped run")
}

#[test]
fn a_piped_stream_gets_its_own_view_from_its_first_seconds_and_every_frame_from_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = sample_ts(d);
    let s = |n: &str| d.join(n).to_str().unwrap().to_string();
    let (code, stderr) = run_piped(
        &ts,
        &[
            "-o",
            &s("live.mp4"),
            "--report",
            &s("live.jsonl"),
            "--summary",
            &s("live.json"),
            "--save-warp",
            &s("view.toml"),
        ],
    );
    assert_eq!(code, Some(0), "{stderr}");
    assert!(!stderr.contains("read only once"), "{stderr}");
    let summary = read_json(&d.join("live.json"));
    assert_eq!(summary["warp"]["source"], "auto", "{summary}");
    // The first seconds were held (compressed: a few megabytes), then processed.
    let held = &summary["live"]["buffered"];
    let (frames, secs) = (held["frames"].as_u64().unwrap(), num(&held["seconds"]));
    assert!((100..=125).contains(&frames), "{held}");
    assert!((4.0..=6.0).contains(&secs), "{held}");
    assert!(held["bytes"].as_u64().unwrap() < 8 << 20, "{held}");
    assert!(num(&summary["live"]["view_known_s"]) > 0.0, "{summary}");
    assert!(num(&summary["live"]["first_record_s"]) >= num(&summary["live"]["view_known_s"]));
    let live = read_jsonl(&d.join("live.jsonl"));
    assert_eq!(live.len(), 125);
    assert_eq!(live[0]["frame"], 0);
    assert_eq!(video_frames(&d.join("live.mp4")), 125);
    assert!(decode_errors(&d.join("live.mp4")).is_empty());
    let rate = detected_share(&live);
    assert!(rate >= 0.9, "detected {rate:.3}");
    assert!(
        first_lane(&live).is_some_and(|f| f < 25),
        "{:?}",
        first_lane(&live)
    );

    // The same stream read as a file with the view the stream found: every frame the same,
    // so the held frames were processed once each, in order, from the first.
    run_cmd(
        &ts,
        &d.join("file.mp4"),
        &["--config", &s("view.toml"), "--report", &s("file.jsonl")],
    )
    .success();
    assert_eq!(read_jsonl(&d.join("file.jsonl")), live);
}

#[test]
fn another_cars_camera_piped_as_mpeg_ts_has_a_lane_from_the_first_second() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = solid_white_right_ts(d, true);
    let report = d.join("swr.jsonl");
    let out = d.join("swr.mp4");
    let (code, stderr) = run_piped(
        &ts,
        &[
            "-o",
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(0), "{stderr}");
    let recs = read_jsonl(&report);
    assert_eq!(recs.len(), 221);
    let rate = detected_share(&recs);
    eprintln!(
        "solidWhiteRight through a pipe: detected {:.1} %, first lane at frame {:?}",
        100.0 * rate,
        first_lane(&recs)
    );
    assert!(rate >= 0.95, "detected {rate:.3}");
    // 25 fps: a lane inside the first second.
    assert!(
        first_lane(&recs).is_some_and(|f| f < 25),
        "{:?}",
        first_lane(&recs)
    );
    assert_eq!(video_frames(&out), 221);
}

#[test]
fn a_feed_that_stops_sending_ends_the_run_with_an_error_keeping_what_came() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = small_ts(d);
    let port = free_udp_port();
    let url = format!("udp://127.0.0.1:{port}");
    let (out, report) = (d.join("u.mp4"), d.join("u.jsonl"));
    let mut child = bin()
        .args(["run", &url, "--quiet", "--timeout", "3", "-o"])
        .arg(&out)
        .arg("--report")
        .arg(&report)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_udp_listener(port, Duration::from_secs(60));
    // The sender plays the clip in real time, then stops; UDP has no end of stream, so the
    // socket just goes quiet, as a camera that died does.
    play_over_udp(&ts, &url);
    let silent = std::time::Instant::now();
    let (code, stderr) = wait_within(&mut child, Duration::from_secs(60), "UDP feed gone");
    let ended = silent.elapsed();
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "error: {url}: no data came for 3 s (--timeout): the feed went silent; the "
        )),
        "{stderr}"
    );
    // The bound: the timeout and two seconds to finish.
    assert!(
        ended < Duration::from_secs(5),
        "ended {ended:?} after the feed stopped"
    );
    // What came is kept, valid, and the report has a line per frame of the video.
    assert!(decode_errors(&out).is_empty());
    let n = video_frames(&out);
    assert!(n > 100, "{n} of 125 frames kept: {stderr}");
    // A line per frame of the video, besides any frame dropped because the run fell behind.
    let processed = read_jsonl(&report)
        .iter()
        .filter(|r| r["dropped"] != true)
        .count();
    assert_eq!(processed as i64, n);
}

/// Whether an MP4 is fragmented (holds a movie fragment box).
fn has_fragments(path: &Path) -> bool {
    std::fs::read(path)
        .unwrap()
        .windows(4)
        .any(|w| w == b"moof")
}

#[test]
fn a_run_killed_outright_leaves_every_finished_fragment_playable() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = sample_ts(d);
    let out = d.join("live.mp4");
    // A live input: fragmented by default, written at its path from the start.
    let mut child = bin()
        .args(["run", "-", "--quiet", "--report", "-", "-o"])
        .arg(&out)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let lines = lines_as_they_come(&mut child);
    let _held = feed_held_open(&mut child, std::fs::read(&ts).unwrap());
    // Tracked until the run waits for more input (the decoder and x264 hold back their last
    // few frames while the input stays open): no new line for 3 s.
    let first = lines
        .recv_timeout(Duration::from_secs(120))
        .expect("a first report line");
    let mut tracked = 1;
    assert_eq!(parse(&first)["frame"], 0);
    while let Ok(line) = lines.recv_timeout(Duration::from_secs(3)) {
        assert_eq!(parse(&line)["frame"], tracked);
        tracked += 1;
    }
    assert!(tracked >= 100, "{tracked} frames tracked");
    assert!(out.exists(), "the video is at its path while it is written");
    child.kill().unwrap();
    child.wait().unwrap();
    // What the kill left: a file ffprobe reads and ffmpeg decodes cleanly, with the frames of
    // the fragments finished (a second each; x264 holds back a few frames, so at least the
    // fragments up to two seconds before the last frame tracked).
    assert!(has_fragments(&out));
    assert!(decode_errors(&out).is_empty(), "{}", decode_errors(&out));
    let n = video_frames(&out) as usize;
    assert!(
        n >= 50 && n <= tracked,
        "{n} of {tracked} frames survived the kill"
    );
}

#[test]
fn fragmented_asked_for_a_file_keeps_every_frame_and_a_file_is_not_fragmented_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (frag, plain) = (d.join("frag.mp4"), d.join("plain.mp4"));
    run_cmd(&sample_clip(), &frag, &["--fragmented", "--no-audio"]).success();
    run_cmd(&sample_clip(), &plain, &["--no-audio"]).success();
    assert!(has_fragments(&frag) && !has_fragments(&plain));
    assert_eq!(video_frames(&frag), 125);
    assert!(decode_errors(&frag).is_empty());
    // The same frames at the same times as the unfragmented file.
    assert_eq!(frame_times(&frag), frame_times(&plain));
}
