//! Helpers shared by the integration tests: the real binary, ffmpeg/ffprobe and test data.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The bundled 5 s sample clip (Udacity project video, MIT licence).
pub fn sample_clip() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample.mp4")
}

/// `../shared/data/udacity/<name>` when that workplace folder exists; otherwise `None` after
/// saying plainly that the test is skipped.
pub fn shared_data(name: &str, test: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/udacity")
        .join(name);
    if p.exists() {
        Some(p)
    } else {
        let msg = format!(
            "SKIPPED {test}: {} not found (full-length footage is not in the repo)\n",
            p.display()
        );
        // Straight to file descriptor 2: the test harness captures (and hides, for passing
        // tests) what goes through eprintln!, and a skip must be seen.
        // SAFETY: writing a valid buffer of the given length to fd 2.
        unsafe { libc::write(2, msg.as_ptr().cast(), msg.len()) };
        None
    }
}

pub fn lanetrack() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("lanetrack").expect("lanetrack binary")
}

/// Make a test input `dir/name` from the bundled sample with ffmpeg `args` (between the input
/// and the output).
pub fn from_sample(dir: &Path, name: &str, args: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let sample = sample_clip();
    let mut all = vec!["-i", sample.to_str().unwrap()];
    all.extend_from_slice(args);
    all.push(out.to_str().unwrap());
    ffmpeg(&all);
    out
}

/// Run the ffmpeg CLI quietly; panics with its stderr if it fails (test setup, not the product).
pub fn ffmpeg(args: &[&str]) {
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-nostdin"])
        .args(args)
        .output()
        .expect("ffmpeg CLI (installed by scripts/dev.sh setup)");
    assert!(
        out.status.success(),
        "ffmpeg {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// ffprobe's JSON for streams and format, with frames counted.
pub fn probe(path: &Path) -> serde_json::Value {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-show_streams",
            "-show_format",
            "-of",
            "json",
        ])
        .arg(path)
        .output()
        .expect("ffprobe");
    assert!(
        out.status.success(),
        "ffprobe {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("ffprobe JSON")
}

/// The first stream of `kind` ("video"/"audio") in a probe.
pub fn stream<'a>(probe: &'a serde_json::Value, kind: &str) -> Option<&'a serde_json::Value> {
    probe["streams"]
        .as_array()?
        .iter()
        .find(|s| s["codec_type"] == kind)
}

pub fn num(v: &serde_json::Value) -> f64 {
    match v {
        serde_json::Value::String(s) => s.parse().unwrap_or(f64::NAN),
        serde_json::Value::Number(n) => n.as_f64().unwrap_or(f64::NAN),
        _ => f64::NAN,
    }
}

/// Presentation times of every video frame, in seconds.
pub fn frame_times(path: &Path) -> Vec<f64> {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-show_entries",
            "frame=pts_time",
            "-of",
            "csv=p=0",
        ])
        .arg(path)
        .output()
        .expect("ffprobe");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.trim().trim_end_matches(',').parse().ok())
        .collect()
}

/// Decode the whole file with ffmpeg and return what it complained about (empty = clean).
pub fn decode_errors(path: &Path) -> String {
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-i"])
        .arg(path)
        .args(["-f", "null", "-"])
        .output()
        .expect("ffmpeg");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Frame `n` of a video as 8-bit grayscale (luma as ffmpeg converts it), for pixel comparisons.
pub fn gray_frame(path: &Path, n: usize, dir: &Path) -> image::GrayImage {
    let png = dir.join(format!(
        "{}-{n}.png",
        path.file_stem().unwrap().to_string_lossy()
    ));
    ffmpeg(&[
        "-i",
        path.to_str().unwrap(),
        "-vf",
        &format!("select=eq(n\\,{n}),format=gray"),
        "-frames:v",
        "1",
        png.to_str().unwrap(),
    ]);
    image::open(&png).expect("frame png").to_luma8()
}

/// Parse a JSON Lines report.
pub fn read_jsonl(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .expect("report")
        .lines()
        .map(|l| serde_json::from_str(l).expect("report line is JSON"))
        .collect()
}

/// Wait (up to `limit`) until a report being written in `dir` (a hidden `.NAME.partial-PID.jsonl`
/// temporary) holds a line: the run has tracked a frame. Tests that interrupt a run send their
/// signal after this rather than after a fixed sleep, which on a loaded machine can come before
/// the first frame. `false` if it never happened.
pub fn wait_for_first_report_line(dir: &Path, limit: std::time::Duration) -> bool {
    let start = std::time::Instant::now();
    while start.elapsed() < limit {
        let started = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .any(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                name.starts_with('.')
                    && name.contains(".partial-")
                    && name.ends_with(".jsonl")
                    && e.metadata().is_ok_and(|m| m.len() > 0)
            });
        if started {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    false
}

/// `lanetrack run INPUT -o OUTPUT --quiet EXTRA...`, unchecked (five minutes at most): the
/// finished command, for the caller's assertions.
pub fn run_cmd(input: &Path, output: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    lanetrack()
        .arg("run")
        .arg(input)
        .arg("-o")
        .arg(output)
        .arg("--quiet")
        .args(extra)
        .timeout(std::time::Duration::from_secs(300))
        .assert()
}

/// [`run_cmd`]'s exit code and stderr.
pub fn run_status(input: &Path, output: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let a = run_cmd(input, output, extra);
    let o = a.get_output();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `lanetrack eval` of `report` against `truth`, its JSON written to `json` and returned.
pub fn eval_json(report: &Path, truth: &Path, json: &Path) -> serde_json::Value {
    lanetrack()
        .args(["eval", "--report"])
        .arg(report)
        .arg("--truth")
        .arg(truth)
        .arg("--json")
        .arg(json)
        .assert()
        .success();
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

/// The bundled sample, small and light (320 px wide, about 0.3 Mbit/s) as MPEG-TS in `dir`:
/// UDP drops what the receiver's socket buffer cannot hold, and on a loaded machine the
/// sample's own 4 Mbit/s overran it.
pub fn small_ts(dir: &Path) -> PathBuf {
    from_sample(
        dir,
        "small.ts",
        &[
            "-vf",
            "scale=320:-2",
            "-c:v",
            "libx264",
            "-preset",
            "veryfast",
            "-b:v",
            "300k",
            "-g",
            "31",
            "-an",
            "-f",
            "mpegts",
        ],
    )
}

/// A UDP port nobody uses right now on 127.0.0.1.
pub fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free UDP port")
        .port()
}

/// Send `ts` to the UDP `url` in real time with the ffmpeg CLI, then stop: UDP has no end of
/// stream, so the socket just goes quiet, as a camera that died does.
pub fn play_over_udp(ts: &Path, url: &str) {
    let sent = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-re", "-i"])
        .arg(ts)
        .args(["-c", "copy", "-f", "mpegts"])
        .arg(format!("{url}?pkt_size=1316"))
        .status()
        .expect("ffmpeg CLI");
    assert!(sent.success(), "ffmpeg sending {} to {url}", ts.display());
}

/// Waits until some socket on this machine is bound to UDP `port`, reading the kernel's own
/// table (binding the port here to test it would race the program under test for it).
pub fn wait_for_udp_listener(port: u16, limit: std::time::Duration) {
    let wanted = format!(":{port:04X}");
    let start = std::time::Instant::now();
    loop {
        let table = std::fs::read_to_string("/proc/net/udp").unwrap_or_default();
        // Each row after the header: "sl local_address rem_address ...", addresses as HEX:PORT.
        let bound = table
            .lines()
            .skip(1)
            .filter_map(|row| row.split_whitespace().nth(1))
            .any(|local| local.ends_with(&wanted));
        if bound {
            return;
        }
        assert!(
            start.elapsed() < limit,
            "nothing bound UDP port {port} within {limit:?}"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

/// `assets/solidWhiteRight.mp4` (another car's camera) remuxed to MPEG-TS in `dir`, as a live
/// feed carries it; with its audio or without.
pub fn solid_white_right_ts(dir: &Path, audio: bool) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/solidWhiteRight.mp4");
    let ts = dir.join("swr.ts");
    let mut args = vec!["-i", src.to_str().unwrap()];
    if !audio {
        args.push("-an");
    }
    args.extend(["-c", "copy", "-f", "mpegts", ts.to_str().unwrap()]);
    ffmpeg(&args);
    ts
}
