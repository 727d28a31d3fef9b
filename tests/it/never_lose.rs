//! Issue 35: mishaps that lost a user's data. Outputs that were inputs, live inputs that stall,
//! signals that deleted the recording, `--skip-existing` fooled by a reused file name, and
//! manifests read against the wrong folder. Each test is named after the mishap it pins.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::*;

pub(crate) fn bin() -> Command {
    Command::new(assert_cmd::cargo::cargo_bin("lanetrack"))
}

fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

pub(crate) fn video_frames(path: &Path) -> i64 {
    stream(&probe(path), "video").unwrap()["nb_read_frames"]
        .as_str()
        .unwrap()
        .parse()
        .unwrap()
}

/// Wait up to `limit` for `child` to exit (its stderr read meanwhile); kill it and fail when
/// it does not.
pub(crate) fn wait_within(child: &mut Child, limit: Duration, what: &str) -> (Option<i32>, String) {
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut pipe, &mut s);
        s
    });
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Some(status) = child.try_wait().unwrap() {
            return (status.code(), reader.join().unwrap());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    panic!("{what}: still running {limit:?} later");
}

pub(crate) fn send_signal(child: &Child, sig: &str) {
    let status = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn side_outputs_naming_an_input_overwrote_it_with_exit_0() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("in.mp4");
    std::fs::copy(sample_clip(), &input).unwrap();
    let camera = d.join("cam.toml");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/udacity_camera.toml"),
        &camera,
    )
    .unwrap();
    let config = d.join("my.toml");
    std::fs::write(&config, "# settings\n").unwrap();
    std::fs::hard_link(&input, d.join("hard.jsonl")).unwrap();
    std::os::unix::fs::symlink(&camera, d.join("soft.png")).unwrap();
    let manifest = d.join("list.txt");
    std::fs::write(&manifest, format!("{}\n", input.display())).unwrap();
    let before = |p: &Path| std::fs::read(p).unwrap();
    let (video, cam, cfg, list) = (
        before(&input),
        before(&camera),
        before(&config),
        before(&manifest),
    );
    let cases: Vec<(Vec<&str>, &str, &str)> = vec![
        (
            vec!["in.mp4", "-o", "out.mp4", "--summary", "in.mp4"],
            "--summary in.mp4",
            "in.mp4",
        ),
        (
            vec![
                "in.mp4",
                "-o",
                "out.mp4",
                "--camera",
                "cam.toml",
                "--summary",
                "cam.toml",
            ],
            "--summary cam.toml",
            "--camera cam.toml",
        ),
        (
            vec![
                "in.mp4",
                "-o",
                "out.mp4",
                "--summary",
                "my.toml",
                "--config",
                "my.toml",
            ],
            "--summary my.toml",
            "--config my.toml",
        ),
        (
            vec![
                "in.mp4",
                "-o",
                "out.mp4",
                "--config",
                "./my.toml",
                "--save-warp",
                "my.toml",
            ],
            "--save-warp my.toml",
            "my.toml",
        ),
        // A hard link and a symlink are the file they lead to.
        (
            vec!["in.mp4", "-o", "out.mp4", "--report", "hard.jsonl"],
            "hard.jsonl",
            "in.mp4",
        ),
        (
            vec![
                "in.mp4", "-o", "out.mp4", "--camera", "cam.toml", "--plot", "soft.png",
            ],
            "soft.png",
            "cam.toml",
        ),
        // A batch: its summary over its manifest.
        (
            vec![
                "--inputs-from",
                "list.txt",
                "-o",
                "out",
                "--batch-summary",
                "list.txt",
            ],
            "--batch-summary list.txt",
            "list.txt",
        ),
    ];
    for (args, out, input_named) in cases {
        let o = bin()
            .arg("run")
            .args(&args)
            .current_dir(d)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(out) && stderr.contains(input_named),
            "{args:?}: names both: {stderr}"
        );
        assert!(
            !d.join("out.mp4").exists() && !d.join("out").exists(),
            "{args:?}"
        );
    }
    assert!(before(&input) == video && before(&camera) == cam);
    assert!(before(&config) == cfg && before(&manifest) == list);
}

/// `s.ts`: the sample as MPEG-TS, the way a live stream arrives.
pub(crate) fn sample_ts(dir: &Path) -> PathBuf {
    from_sample(dir, "s.ts", &["-c", "copy", "-f", "mpegts"])
}

/// Start `lanetrack run -` with `extra` flags and feed it `ts` through a pipe that stays open
/// (the sender has stopped, not hung up). Returns the child and a flag set once every byte was
/// taken by the pipe.
fn spawn_stalled_pipe(
    d: &Path,
    ts: &Path,
    extra: &[&str],
) -> (Child, std::sync::mpsc::Receiver<()>) {
    let mut child = bin()
        .args(["run", "-", "--warp", "config", "--quiet", "-o"])
        .arg(d.join("x.mp4"))
        .arg("--report")
        .arg(d.join("x.jsonl"))
        .args(extra)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let bytes = std::fs::read(ts).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        stdin.write_all(&bytes).unwrap();
        let _ = tx.send(());
        // Held open, as a sender that stopped sending holds it.
        std::thread::sleep(Duration::from_secs(300));
        drop(stdin);
    });
    (child, rx)
}

/// The size of the report being written in `d` (its hidden temporary).
fn partial_report_len(d: &Path) -> u64 {
    std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".partial-"))
        .filter(|e| e.file_name().to_string_lossy().ends_with(".jsonl"))
        .map(|e| e.metadata().map_or(0, |m| m.len()))
        .sum()
}

/// Wait until everything sent has been processed: the report being written in `d` has frames
/// and has stopped growing.
pub(crate) fn wait_until_stalled(d: &Path) {
    let mut last = (partial_report_len(d), Instant::now());
    let start = Instant::now();
    while last.1.elapsed() < Duration::from_millis(1500) {
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "the run never settled"
        );
        std::thread::sleep(Duration::from_millis(100));
        let now = partial_report_len(d);
        if now != last.0 || now == 0 {
            last = (now, Instant::now());
        }
    }
}

#[test]
fn stalled_live_input_ignored_ctrl_c_and_a_second_one_deleted_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = sample_ts(d);
    let (mut child, all_sent) = spawn_stalled_pipe(d, &ts, &[]);
    all_sent.recv_timeout(Duration::from_secs(300)).unwrap();
    wait_until_stalled(d);
    send_signal(&child, "INT");
    std::thread::sleep(Duration::from_millis(50));
    // A second Ctrl-C must not cost the recording either.
    send_signal(&child, "INT");
    // The sender still holds the pipe open: only the interrupt callback can end the read.
    assert_stopped_keeping_the_sample(&mut child, d, "stalled input after SIGINT");
}

/// `child`, stopped by SIGINT after its input stalled, exits 130 within 10 s and keeps
/// `d/x.mp4` and `d/x.jsonl` with every frame it received: the whole 5 s sample (125 frames).
pub(crate) fn assert_stopped_keeping_the_sample(child: &mut Child, d: &Path, what: &str) {
    let (code, stderr) = wait_within(child, Duration::from_secs(10), what);
    assert_eq!(code, Some(130), "{stderr}");
    assert!(!stderr.contains("removed"), "{stderr}");
    let out = d.join("x.mp4");
    assert!(out.exists(), "the recording is kept: {stderr}");
    assert!(decode_errors(&out).is_empty());
    assert_eq!(video_frames(&out), 125, "{stderr}");
    assert_eq!(read_jsonl(&d.join("x.jsonl")).len(), 125);
}

#[test]
fn stalled_live_input_never_ended_without_a_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = sample_ts(d);
    let (mut child, _) = spawn_stalled_pipe(d, &ts, &["--timeout", "2"]);
    let (code, stderr) = wait_within(
        &mut child,
        Duration::from_secs(240),
        "stalled input with --timeout 2",
    );
    // A dead feed is an error, and what came before it is kept.
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(
            "error: -: no data came for 2 s (--timeout): the feed went silent; the 125 frames \
             received were processed and kept"
        ),
        "{stderr}"
    );
    let out = d.join("x.mp4");
    assert!(decode_errors(&out).is_empty());
    assert_eq!(video_frames(&out), 125, "{stderr}");
}

#[test]
fn udp_with_default_flags_failed_binding_its_port_twice() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = small_ts(d);
    let port = free_udp_port();
    let url = format!("udp://127.0.0.1:{port}");
    let out = d.join("u.mp4");
    // Default flags: the automatic view, which samples a file ahead, must not open it again.
    let mut child = bin()
        .args(["run", &url, "--quiet", "--timeout", "3", "-o"])
        .arg(&out)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // UDP keeps nothing sent before the port is bound, and a loaded machine can take seconds
    // to start the run: send only once the socket is there.
    wait_for_udp_listener(port, Duration::from_secs(60));
    play_over_udp(&ts, &url);
    let (code, stderr) = wait_within(&mut child, Duration::from_secs(120), "UDP run");
    assert!(!stderr.contains("bind failed"), "{stderr}");
    // UDP has no end of stream: the feed going quiet ends the run, as a dead feed (exit 1).
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("no data came for 3 s (--timeout)"),
        "{stderr}"
    );
    let n = video_frames(&out);
    assert!(n > 100, "{n} frames of 125 arrived and were kept: {stderr}");
}

/// A one-second clip of `frames` frames, starting `from` seconds into the sample.
fn clip(path: &Path, from: &str, frames: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let s = sample_clip();
    ffmpeg(&[
        "-ss",
        from,
        "-i",
        s.to_str().unwrap(),
        "-frames:v",
        frames,
        "-an",
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        path.to_str().unwrap(),
    ]);
}

fn batch(d: &Path, args: &[&str]) -> serde_json::Value {
    let o = bin()
        .args([
            "run",
            "--quiet",
            "--no-video",
            "--threads",
            "1",
            "--jobs",
            "1",
            "--skip-existing",
        ])
        .args(["-o", "out"])
        .args(args)
        .current_dir(d)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {stderr}");
    read_json(&d.join("out/batch.json"))
}

/// Each entry's (input, status).
fn statuses(b: &serde_json::Value) -> Vec<(String, String)> {
    b["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f["input"].as_str().unwrap().into(),
                f["status"].as_str().unwrap().into(),
            )
        })
        .collect()
}

/// (input file recorded, frames) of every summary in `out`.
fn summaries(out: &Path) -> Vec<(String, u64)> {
    let mut all: Vec<(String, u64)> = std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".summary.json"))
        .map(|e| {
            let v = read_json(&e.path());
            (
                v["input"].as_str().unwrap().into(),
                v["frames"].as_u64().unwrap(),
            )
        })
        .collect();
    all.sort();
    all
}

#[test]
fn skip_existing_skipped_a_new_file_that_shared_an_old_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    clip(&d.join("day1/FILE0001.MP4"), "0", "3");
    clip(&d.join("day2/FILE0001.MP4"), "2", "4");
    batch(d, &["day1/FILE0001.MP4"]);
    let b = batch(d, &["day2/FILE0001.MP4", "day1/FILE0001.MP4"]);
    assert_eq!(
        statuses(&b),
        [
            ("day2/FILE0001.MP4".to_string(), "ok".to_string()),
            ("day1/FILE0001.MP4".to_string(), "skipped".to_string())
        ]
    );
    let expected = vec![
        ("day1/FILE0001.MP4".to_string(), 3),
        ("day2/FILE0001.MP4".to_string(), 4),
    ];
    assert_eq!(
        summaries(&d.join("out")),
        expected,
        "each file's outputs are its own"
    );
    // Through a manifest, both are finished now.
    std::fs::write(d.join("list.txt"), "day1/FILE0001.MP4\nday2/FILE0001.MP4\n").unwrap();
    let b = batch(d, &["--inputs-from", "list.txt"]);
    assert!(statuses(&b).iter().all(|(_, s)| s == "skipped"), "{b}");
    // A card written over with a new clip of the same name is new.
    clip(&d.join("day2/FILE0001.MP4"), "1", "5");
    let b = batch(d, &["day1", "day2"]);
    let got = statuses(&b);
    assert_eq!(got.len(), 2, "{b}");
    assert!(
        got.contains(&("day1/FILE0001.MP4".into(), "skipped".into())),
        "{b}"
    );
    assert!(
        got.contains(&("day2/FILE0001.MP4".into(), "ok".into())),
        "{b}"
    );
    // Under a name of its own: the outputs of the clip it replaced are not written over.
    let frames: Vec<u64> = summaries(&d.join("out")).into_iter().map(|s| s.1).collect();
    assert_eq!(frames, [3, 4, 5]);
}

#[test]
fn manifest_lines_were_read_against_the_current_directory_bom_and_duplicates_too() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    clip(&d.join("d/one.mp4"), "0", "2");
    clip(&d.join("d/two.mp4"), "1", "2");
    std::fs::create_dir(d.join("lists")).unwrap();
    // Notepad's UTF-8: a byte-order mark and CRLF; one file under three spellings.
    std::fs::write(
        d.join("lists/m.txt"),
        "\u{feff}../d/one.mp4\r\n../d/./one.mp4\r\n../lists/../d/one.mp4\r\n../d/two.mp4\r\n",
    )
    .unwrap();
    // Run from elsewhere: the lines are relative to the manifest's folder.
    std::fs::create_dir(d.join("elsewhere")).unwrap();
    let o = bin()
        .args([
            "run",
            "--quiet",
            "--no-video",
            "--threads",
            "1",
            "--inputs-from",
        ])
        .arg(d.join("lists/m.txt"))
        .arg("-o")
        .arg(d.join("out"))
        .current_dir(d.join("elsewhere"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert_eq!(
        stderr.matches("listed more than once").count(),
        2,
        "{stderr}"
    );
    let b = read_json(&d.join("out/batch.json"));
    let got = statuses(&b);
    assert_eq!(got.len(), 2, "{b}");
    assert!(got.iter().all(|(_, s)| s == "ok"), "{b}");
}
