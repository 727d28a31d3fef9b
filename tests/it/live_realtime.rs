//! Issue 31, real time: `--realtime` paces a file at its frame rate; a run on an input that
//! cannot wait drops the frames it cannot keep up with, before the lane work, and says which;
//! `--reconnect` opens a dropped stream again and goes on; every run measures the latency from
//! a frame's arrival to its report line.

use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::common::*;
use crate::never_lose::bin;

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// Wait for `child` (up to `limit`), reading its stderr, and follow its peak resident memory
/// (the kernel's `VmHWM`, read while it runs). Its exit code, stderr and peak in kB.
fn wait_with_peak(mut child: Child, limit: Duration) -> (Option<i32>, String, u64) {
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut pipe, &mut s);
        s
    });
    let status_file = format!("/proc/{}/status", child.id());
    let (start, mut peak) = (Instant::now(), 0u64);
    loop {
        let hwm = std::fs::read_to_string(&status_file)
            .ok()
            .and_then(|s| {
                s.lines()
                    .find_map(|l| l.strip_prefix("VmHWM:"))
                    .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            })
            .unwrap_or(0);
        peak = peak.max(hwm);
        if let Some(status) = child.try_wait().unwrap() {
            return (status.code(), reader.join().unwrap(), peak);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `lanetrack run CLIP --no-video --realtime` with a report and a summary in `d`, `fault` set as
/// the fault hook; exit code, stderr, wall time, peak memory (kB), report lines and summary.
fn realtime_run(
    d: &Path,
    name: &str,
    fault: Option<&str>,
) -> (Option<i32>, String, Duration, u64, Vec<Value>, Value) {
    let (report, summary) = (
        d.join(format!("{name}.jsonl")),
        d.join(format!("{name}.json")),
    );
    let mut cmd = bin();
    cmd.arg("run")
        .arg(sample_clip())
        .args(["--realtime", "--no-video", "--quiet", "--warp", "config"])
        .arg("--report")
        .arg(&report)
        .arg("--summary")
        .arg(&summary)
        .stderr(Stdio::piped());
    if let Some(f) = fault {
        cmd.env("LANETRACK_FAULT", f);
    }
    let started = Instant::now();
    let (code, stderr, peak) = wait_with_peak(cmd.spawn().unwrap(), Duration::from_secs(120));
    let wall = started.elapsed();
    assert_eq!(code, Some(0), "{stderr}");
    (
        code,
        stderr,
        wall,
        peak,
        read_jsonl(&report),
        read_json(&summary),
    )
}

/// Every report line is there once, in order, and the frames' times only go forward.
fn assert_every_frame_in_order(recs: &[Value], frames: usize) {
    assert_eq!(recs.len(), frames);
    let mut last = f64::NEG_INFINITY;
    for (i, r) in recs.iter().enumerate() {
        assert_eq!(r["frame"].as_u64(), Some(i as u64), "{r}");
        let t = num(&r["pts_s"]);
        assert!(t > last, "frame {i}: time {t} after {last}");
        last = t;
    }
}

#[test]
fn realtime_plays_a_file_at_its_frame_rate_with_every_frame_and_its_latency() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (_, stderr, wall, _, paced, summary) = realtime_run(d, "paced", None);
    // The sample: 125 frames at 25 fps, the last one 4.96 s after the first.
    assert!(
        wall >= Duration::from_secs_f64(4.96),
        "took {wall:?}: {stderr}"
    );
    assert_every_frame_in_order(&paced, 125);
    // The same file as fast as it goes: the same frames reported.
    let fast = d.join("fast.jsonl");
    lanetrack()
        .arg("run")
        .arg(sample_clip())
        .args(["--no-video", "--warp", "config", "--quiet", "--report"])
        .arg(&fast)
        .assert()
        .success();
    let fast = read_jsonl(&fast);
    assert_eq!(fast.len(), paced.len());
    let latency = &summary["latency"];
    let measured = latency["frames"].as_u64().unwrap();
    let dropped = summary["live"]["dropped"].as_u64().unwrap();
    // Every frame is either measured (processed) or reported as dropped.
    assert_eq!(measured + dropped, 125, "{summary}");
    assert_eq!(summary["frames"].as_u64(), Some(measured), "{summary}");
    let (median, p99) = (num(&latency["median_ms"]), num(&latency["p99_ms"]));
    assert!(
        median > 0.0 && median <= p99 && p99 <= num(&latency["max_ms"]),
        "{latency}"
    );
    if dropped == 0 {
        // Nothing dropped: pacing changed when frames came, not what was found in them.
        assert_eq!(paced, fast);
    }
}

#[test]
fn a_run_too_slow_for_its_input_drops_frames_before_the_lane_work_and_says_which() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (_, _, _, paced_peak, _, _) = realtime_run(d, "paced", None);
    // 80 ms more per frame in the tracker: about 12 frames a second for a 25 fps input.
    let (_, stderr, _, slow_peak, recs, summary) = realtime_run(d, "slow", Some("track:0:slow80"));
    assert_every_frame_in_order(&recs, 125);
    let dropped: Vec<&Value> = recs.iter().filter(|r| r["dropped"] == true).collect();
    let n = dropped.len() as u64;
    assert_eq!(summary["live"]["dropped"].as_u64(), Some(n), "{summary}");
    // Half the frames or so; at least a third however the machine is loaded.
    assert!((125 / 3..125).contains(&n), "{n} of 125 dropped: {stderr}");
    assert_eq!(summary["frames"].as_u64(), Some(125 - n), "{summary}");
    for r in &dropped {
        // Nothing was measured or tracked on a dropped frame.
        assert!(
            r["detected"] == false && r["status"].is_null() && r["offset_m"].is_null(),
            "{r}"
        );
    }
    // The lane work goes on over the frames kept: the tracker still holds the lane.
    let shown = recs
        .iter()
        .filter(|r| r["dropped"] != true && r["offset_m"].is_number())
        .count() as u64;
    assert!(
        shown * 10 >= (125 - n) * 7,
        "{shown} of {} kept frames with a lane",
        125 - n
    );
    // Never behind by more than the few frames in flight: without drops the last frame would
    // wait 125 × 80 ms − 5 s ≈ 5 s for its turn.
    let max_ms = num(&summary["latency"]["max_ms"]);
    assert!(max_ms < 2_000.0, "latency up to {max_ms} ms");
    // And memory is what a run that keeps up takes, not a queue of waiting frames.
    assert!(
        slow_peak < paced_peak + 64 * 1024,
        "peak {slow_peak} kB against {paced_peak} kB keeping up"
    );
    assert!(!stderr.contains("panic"), "{stderr}");
}

/// Start `lanetrack run URL` with `args`, its stderr piped.
fn spawn_url(url: &str, args: &[&str]) -> Child {
    bin()
        .args(["run", url, "--quiet"])
        .args(args)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn reconnect_opens_a_dropped_feed_again_and_reports_the_gap() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = small_ts(d);
    let port = free_udp_port();
    let url = format!("udp://127.0.0.1:{port}");
    let (report, summary) = (d.join("r.jsonl"), d.join("r.json"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let child = spawn_url(
        &url,
        &[
            "--timeout",
            "2",
            "--reconnect",
            "--no-video",
            "--warp",
            "config",
            "--report",
            &s(&report),
            "--summary",
            &s(&summary),
        ],
    );
    wait_for_udp_listener(port, Duration::from_secs(60));
    play_over_udp(&ts, &url);
    // Silent for longer than the timeout: the read gives up, and the stream is opened again.
    std::thread::sleep(Duration::from_millis(2500));
    wait_for_udp_listener(port, Duration::from_secs(10));
    play_over_udp(&ts, &url);
    // Then the feed goes for good: the tries to reopen it fail and the run ends as timed out.
    let (code, stderr, _) = wait_with_peak(child, Duration::from_secs(120));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("no data came for 2 s"), "{stderr}");
    let recs = read_jsonl(&report);
    let sum = read_json(&summary);
    let gaps = sum["live"]["reconnects"].as_array().unwrap();
    assert_eq!(gaps.len(), 1, "{sum}");
    let gap = &gaps[0];
    // The silence between the last packet read and the first after: the test's 2.5 s pause,
    // less how far the reader was behind the sender when it stopped (seen at 1.5 s on a loaded
    // machine), plus the wait for the stream to be opened again.
    let gap_s = num(&gap["gap_s"]);
    assert!((1.0..10.0).contains(&gap_s), "{gap}");
    let after = gap["first_frame_after"].as_u64().unwrap();
    assert_eq!(gap["last_frame_before"].as_u64(), Some(after - 1), "{gap}");
    // Both plays are in the report (125 frames each, give or take what UDP lost), numbered on
    // and with times that go on across the gap.
    assert!(recs.len() > 200, "{} frames: {stderr}", recs.len());
    assert!(after > 90 && (after as usize) < recs.len() - 90, "{gap}");
    assert_every_frame_in_order(&recs, recs.len());
    assert!(num(&recs[after as usize]["pts_s"]) >= num(&gap["resumed_at_s"]) - 1e-6);
}

/// Waits until some socket on this machine listens on TCP `port` (the kernel's own table; state
/// `0A` is LISTEN).
fn wait_for_tcp_listener(port: u16, limit: Duration) {
    let wanted = format!(":{port:04X}");
    let start = Instant::now();
    loop {
        let table = std::fs::read_to_string("/proc/net/tcp").unwrap_or_default();
        let listening = table.lines().skip(1).any(|row| {
            let cols: Vec<&str> = row.split_whitespace().collect();
            cols.len() > 3 && cols[1].ends_with(&wanted) && cols[3] == "0A"
        });
        if listening {
            return;
        }
        assert!(
            start.elapsed() < limit,
            "nothing listens on TCP {port} within {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A TCP port nobody listens on right now.
fn free_tcp_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free TCP port")
        .port()
}

#[test]
fn solid_white_right_over_rtsp_on_loopback_stopped_after_5_s_keeps_every_frame_received() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = solid_white_right_ts(d, false);
    let port = free_tcp_port();
    let url = format!("rtsp://127.0.0.1:{port}/live");
    let (out, report, summary) = (
        d.join("rtsp.mp4"),
        d.join("rtsp.jsonl"),
        d.join("rtsp.json"),
    );
    let s = |p: &Path| p.to_str().unwrap().to_string();
    // lanetrack is the RTSP server here (`?listen`): the camera side pushes to it, as a
    // dashcam's uploader or `ffmpeg -f rtsp` does.
    let child = spawn_url(
        &format!("{url}?listen"),
        &[
            "--timeout",
            "30",
            "-o",
            &s(&out),
            "--report",
            &s(&report),
            "--summary",
            &s(&summary),
        ],
    );
    wait_for_tcp_listener(port, Duration::from_secs(60));
    let mut sender = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-re", "-i"])
        .arg(&ts)
        .args(["-c", "copy", "-f", "rtsp", "-rtsp_transport", "tcp"])
        .arg(&url)
        .stderr(Stdio::null())
        .spawn()
        .expect("ffmpeg CLI");
    std::thread::sleep(Duration::from_secs(5));
    crate::never_lose::send_signal(&child, "INT");
    let (code, stderr, _) = wait_with_peak(child, Duration::from_secs(120));
    let _ = sender.kill();
    let _ = sender.wait();
    assert_eq!(code, Some(130), "{stderr}");
    // A playable MP4 of what came, and a report line for every frame received, in order.
    assert!(decode_errors(&out).is_empty(), "{}", decode_errors(&out));
    let recs = read_jsonl(&report);
    assert_every_frame_in_order(&recs, recs.len());
    let kept: Vec<&Value> = recs.iter().filter(|r| r["dropped"] != true).collect();
    let frames = crate::never_lose::video_frames(&out) as usize;
    assert_eq!(kept.len(), frames, "{stderr}");
    // Five seconds of a 25 fps stream, give or take the connection's set-up.
    assert!(
        (75..=140).contains(&recs.len()),
        "{} frames: {stderr}",
        recs.len()
    );
    let detected = kept.iter().filter(|r| r["detected"] == true).count();
    let rate = detected as f64 / kept.len() as f64;
    eprintln!(
        "solidWhiteRight over RTSP: {} frames, detected {:.1} %",
        recs.len(),
        100.0 * rate
    );
    assert!(rate >= 0.95, "detected {rate:.3}: {stderr}");
    let sum = read_json(&summary);
    assert_eq!(sum["interrupted"], true, "{sum}");
    assert_eq!(sum["warp"]["source"], "auto", "{sum}");
}
