//! Real dashcam files: how people cut, record and lose them. Each input is made with
//! the ffmpeg CLI from a few seconds of the bundled sample, so these run on a fresh clone.

use std::path::Path;
use std::time::Duration;

use crate::common::*;

/// `lanetrack run INPUT -o OUTPUT --quiet EXTRA...`: exit code and stderr.
fn run(input: &Path, output: &Path, extra: &[&str]) -> (Option<i32>, String) {
    run_status(input, output, extra)
}

/// Video frames ffmpeg itself decodes from `path` (video stream only, as a player would).
fn ffmpeg_video_frames(path: &Path) -> usize {
    let out = std::process::Command::new("ffprobe")
        .args(["-v", "quiet", "-select_streams", "v:0", "-count_frames"])
        .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
        .arg(path)
        .output()
        .expect("ffprobe");
    String::from_utf8_lossy(&out.stdout)
        .trim()
        .trim_end_matches(',')
        .parse()
        .expect("frame count")
}

fn stream_duration(path: &Path, kind: &str) -> f64 {
    num(&stream(&probe(path), kind).unwrap_or_else(|| panic!("{kind} stream"))["duration"])
}

/// Every output frame is shown at its input time, counted from the first frame, within 1 ms.
fn assert_times_kept(input: &Path, output: &Path) {
    let (ti, to) = (frame_times(input), frame_times(output));
    assert_eq!(ti.len(), to.len(), "frame count");
    let (t0, o0) = (ti[0], to[0]);
    assert!(o0.abs() < 1e-3, "output starts at {o0} s, not at 0");
    for (k, (a, b)) in ti.iter().zip(&to).enumerate() {
        assert!(
            ((a - t0) - (b - o0)).abs() < 1e-3,
            "frame {k}: input {a} s (from start {}) became {b} s",
            a - t0
        );
    }
}

// Case 1: `ffmpeg -ss A -t B -c copy` writes an edit list that hides the packets before A back to
// the keyframe; the container's frame count includes them. That is a complete file.
#[test]
fn stream_copied_cut_is_complete_not_truncated() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cut = from_sample(d, "cut.mp4", &["-ss", "1.3", "-t", "2", "-c", "copy"]);
    let expected = ffmpeg_video_frames(&cut);
    let out = d.join("cut.lanes.mp4");
    let report = d.join("cut.jsonl");
    let report_arg = report.to_str().unwrap();
    let (code, stderr) = run(
        &cut,
        &out,
        &["--report", report_arg, "--preset", "ultrafast"],
    );
    assert_eq!(code, Some(0), "{stderr}");
    assert!(!stderr.contains("truncated"), "{stderr}");
    assert_eq!(read_jsonl(&report).len(), expected, "frames ffmpeg decodes");
    assert_eq!(ffmpeg_video_frames(&out), expected);
    assert!(decode_errors(&out).is_empty());
}

// Case 2: a dashcam's fragmented MP4 cut off by power loss. Its audio sits after the video in
// the last fragment, past the cut: it must not end the video, and the cut must be reported
// although a fragmented file has no frame count.
#[test]
fn truncated_fragmented_mp4_keeps_every_readable_frame_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let frag = from_sample(
        d,
        "frag.mp4",
        &[
            "-t",
            "4",
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
            "-c:a",
            "aac",
            "-movflags",
            "frag_keyframe+empty_moov",
        ],
    );
    let bytes = std::fs::read(&frag).unwrap();
    let cut = d.join("cut90.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() * 9 / 10]).unwrap();
    let readable = ffmpeg_video_frames(&cut);
    assert!(readable > 50, "test input: ffmpeg reads {readable} frames");

    let out = d.join("cut90.lanes.mp4");
    let report = d.join("cut90.jsonl");
    let (code, stderr) = run(&cut, &out, &["--report", report.to_str().unwrap()]);
    assert_eq!(code, Some(1), "a cut input is not a success: {stderr}");
    assert!(stderr.contains("truncated"), "{stderr}");
    let frames = read_jsonl(&report).len();
    // ffmpeg shows the last, partly missing frame too; we may skip it.
    assert!(
        frames + 1 >= readable && frames <= readable,
        "{frames} frames processed, ffmpeg decodes {readable}"
    );
    assert_eq!(ffmpeg_video_frames(&out), frames);
    assert!(decode_errors(&out).is_empty());

    // The whole fragmented file is complete: every frame, exit 0, no warning.
    let (code, stderr) = run(&frag, &d.join("frag.lanes.mp4"), &[]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(!stderr.contains("warning"), "{stderr}");
    assert_eq!(ffmpeg_video_frames(&d.join("frag.lanes.mp4")), 100);
}

// Case 3: phone-like variable frame rate (90 kHz, 15 then 30 fps, jitter). Rounding to a
// 1/r_frame_rate encoder grid pushed frames later and later; the video ended after its audio.
#[test]
fn variable_frame_rate_keeps_every_frame_time_within_a_millisecond() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let vfr = from_sample(
        d,
        "vfr.mp4",
        &[
            "-t",
            "4",
            "-vf",
            "fps=30,select='if(lt(n,45),not(mod(n,2)),1)',settb=1/90000,\
             setpts='PTS+0.012*sin(N*1.7)/TB'",
            "-vsync",
            "passthrough",
            "-enc_time_base",
            "1/90000",
            "-video_track_timescale",
            "90000",
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
            "-c:a",
            "aac",
        ],
    );
    let out = d.join("vfr.lanes.mp4");
    let (code, stderr) = run(&vfr, &out, &["--preset", "ultrafast"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_times_kept(&vfr, &out);
    let (v, a) = (
        stream_duration(&out, "video"),
        stream_duration(&out, "audio"),
    );
    assert!((v - a).abs() < 0.1, "video {v} s, audio {a} s");
}

// Case 4: dashcam MOV/AVI/MKV audio that MP4 cannot carry is encoded as AAC; never a failure.
#[test]
fn pcm_adpcm_and_flac_audio_become_aac() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let video = [
        "-t",
        "2",
        "-vf",
        "scale=640:360",
        "-c:v",
        "mjpeg",
        "-q:v",
        "5",
    ];
    for (name, audio) in [
        ("dash.mov", "pcm_s16le"),
        ("dash.avi", "adpcm_ima_wav"),
        ("dash.mkv", "flac"),
    ] {
        let input = from_sample(d, name, &[&video[..], &["-c:a", audio]].concat());
        let out = d.join(format!("{name}.lanes.mp4"));
        let (code, stderr) = run(&input, &out, &["--preset", "ultrafast"]);
        assert_eq!(code, Some(0), "{name}: {stderr}");
        assert!(stderr.contains("encoded as AAC"), "{name}: {stderr}");
        let p = probe(&out);
        let a = stream(&p, "audio").unwrap_or_else(|| panic!("{name}: audio kept"));
        assert_eq!(a["codec_name"], "aac", "{name}");
        let (da, dv) = (num(&a["duration"]), stream_duration(&out, "video"));
        assert!((da - 2.0).abs() < 0.1, "{name}: audio {da} s");
        assert!((dv - 2.0).abs() < 0.05, "{name}: video {dv} s");
        assert!(decode_errors(&out).is_empty(), "{name}");
    }
}

// Case 5: MPEG-TS starts at 1.4 s (or wherever the recorder's clock was); MKV counts in
// milliseconds. Output times start at the first frame, audio shifted alike, nothing rounded.
#[test]
fn transport_stream_start_times_and_mkv_milliseconds_are_kept() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let enc = [
        "-t",
        "3",
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        "-c:a",
        "aac",
    ];
    let ts = from_sample(d, "drive.ts", &enc);
    let late = from_sample(
        d,
        "late.ts",
        &[&enc[..], &["-output_ts_offset", "600"]].concat(),
    );
    for input in [&ts, &late] {
        let out = input.with_extension("lanes.mp4");
        let (code, stderr) = run(input, &out, &["--preset", "ultrafast"]);
        assert_eq!(code, Some(0), "{stderr}");
        let p = probe(&out);
        let total = num(&p["format"]["duration"]);
        assert!((total - 3.0).abs() < 0.1, "{}: {total} s", input.display());
        let audio_start = num(&stream(&p, "audio").expect("audio")["start_time"]);
        assert!(audio_start.abs() < 0.05, "audio starts at {audio_start} s");
        assert_times_kept(input, &out);
    }
    // Frames at whole milliseconds off the 25 fps grid (0.053, 0.106, ...).
    let mkv = from_sample(
        d,
        "ms.mkv",
        &[
            "-t",
            "2",
            "-an",
            "-vf",
            "setpts='N/25/TB+0.013*mod(N\\,3)/TB'",
            "-vsync",
            "passthrough",
            // ffmpeg's own encoder would round to 1/25 s, as lanetrack's did.
            "-enc_time_base",
            "1/1000",
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
        ],
    );
    let times = frame_times(&mkv);
    assert!((times[1] - 0.053).abs() < 1e-6, "test input: {times:?}");
    let out = d.join("ms.lanes.mp4");
    let (code, stderr) = run(&mkv, &out, &["--preset", "ultrafast"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_times_kept(&mkv, &out);
}

/// Hidden temporaries (`.NAME.partial-PID.*`) in `dir`.
fn partial_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".partial-"))
        .collect()
}

/// `lanetrack run` on the sample with a slow preset (so signals find it running), writing
/// `dir/i.mp4` and `dir/i.jsonl`.
fn spawn_slow_run(dir: &Path) -> std::process::Child {
    std::process::Command::new(assert_cmd::cargo::cargo_bin("lanetrack"))
        .args(["run", "--quiet", "--preset", "medium", "-o"])
        .arg(dir.join("i.mp4"))
        .arg("--report")
        .arg(dir.join("i.jsonl"))
        .arg(sample_clip())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

fn kill(child: &std::process::Child, sig: &str) {
    let status = std::process::Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
}

// Case 8: a second Ctrl-C does not cost the frames done (it says the stop is under way) and
// leaves no litter; SIGKILL leaves litter that the next run writing the same outputs removes.
// Nothing broken ever sits at a target.
#[test]
fn interrupts_and_kills_leave_no_litter() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let child = spawn_slow_run(d);
    assert!(wait_for_first_report_line(d, Duration::from_secs(120)));
    kill(&child, "INT");
    std::thread::sleep(Duration::from_millis(50));
    kill(&child, "INT");
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted after"), "{stderr}");
    assert!(!stderr.contains("removed"), "{stderr}");
    assert_eq!(partial_files(d), Vec::<String>::new(), "{stderr}");
    // A frame was tracked before the signals: the video of the frames done is kept.
    assert!(d.join("i.mp4").exists(), "{stderr}");
    assert!(decode_errors(&d.join("i.mp4")).is_empty());

    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut child = spawn_slow_run(d);
    assert!(wait_for_first_report_line(d, Duration::from_secs(120)));
    kill(&child, "KILL");
    child.wait().unwrap();
    assert!(
        !partial_files(d).is_empty(),
        "SIGKILL leaves its temporaries"
    );
    assert!(!d.join("i.mp4").exists() && !d.join("i.jsonl").exists());
    let report = d.join("i.jsonl");
    let (code, stderr) = run(
        &sample_clip(),
        &d.join("i.mp4"),
        &[
            "--preset",
            "ultrafast",
            "--report",
            report.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(
        partial_files(d),
        Vec::<String>::new(),
        "the next run cleans up"
    );
    assert_eq!(read_jsonl(&report).len(), 125);
}

/// `lanetrack run` on the sample with a `--camera` or `--config` file holding `text`: exit code
/// and stderr; nothing may be written.
fn run_with_file(flag: &str, name: &str, text: &str) -> (Option<i32>, String) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join(name);
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("o.mp4");
    let r = run(&sample_clip(), &out, &[flag, file.to_str().unwrap()]);
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().collect();
    assert_eq!(left.len(), 1, "only the {flag} file: {left:?}");
    r
}

// Case 10: camera files. A type error named no key, an unknown key was accepted, and a
// distortion that folds the image over (k1 = 50) gave a confidently wrong lane.
#[test]
fn camera_file_errors_name_the_key_and_folding_distortion_is_refused() {
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/udacity_camera.toml"),
    )
    .unwrap();
    let k1 = good
        .lines()
        .find(|l| l.starts_with("k1 = "))
        .expect("k1 line");
    for (text, expected) in [
        (
            good.replace("fx = ", "fx = \"").replace("\nfy", "\"\nfy"),
            &["cam.toml", "`fx`", "expected a number"][..],
        ),
        (
            format!("{good}foo_bar = 1\n"),
            &["`foo_bar`", "unknown key"][..],
        ),
        (
            good.replace(k1, "k1 = 50"),
            &["cam.toml", "no dashcam lens bends that much"][..],
        ),
    ] {
        let (code, stderr) = run_with_file("--camera", "cam.toml", &text);
        assert_eq!(code, Some(1), "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        for e in expected {
            assert!(stderr.contains(e), "expected {e:?}: {stderr}");
        }
    }
}

// Case 12: config messages. An unknown section lists all eight; a bad config file is a runtime
// error (exit 1, like an unreadable input: the command line itself was fine), documented in
// README.md and docs/config.md.
#[test]
fn config_errors_list_every_section_and_exit_1() {
    let (code, stderr) = run_with_file("--config", "my.toml", "[wrap]\nwidth = 400\n");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("my.toml") && stderr.contains("`wrap`"),
        "{stderr}"
    );
    for s in [
        "warp",
        "masks",
        "search",
        "checks",
        "draw",
        "tracker",
        "departure",
        "hough",
    ] {
        assert!(stderr.contains(&format!("[{s}]")), "{s}: {stderr}");
    }
    let (code, stderr) = run_with_file("--config", "my.toml", "[warp]\nwidth = \"wide\"\n");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("width"), "{stderr}");
}

// Case 11: partial success. A summary that cannot be written after the video and the report
// were says which outputs are complete; one that cannot be written at all fails before any
// output exists. Two runs writing the same output at once: the second refuses.
#[test]
fn partial_success_says_what_exists_and_a_second_writer_refuses() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let clip = from_sample(d, "short.mp4", &["-t", "1", "-c", "copy"]);
    let (video, report, summary) = (d.join("v.mp4"), d.join("r.jsonl"), d.join("s.json"));
    let args = [
        "--preset",
        "ultrafast",
        "--report",
        report.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ];
    let o = lanetrack()
        .args(["run", "--quiet", "-o"])
        .arg(&video)
        .arg(&clip)
        .args(args)
        .env("LANETRACK_FAULT", "summary:0")
        .timeout(Duration::from_secs(300))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("s.json") && stderr.contains("v.mp4") && stderr.contains("r.jsonl"),
        "names the failure and what is complete: {stderr}"
    );
    assert!(stderr.contains("are complete"), "{stderr}");
    assert!(video.exists() && report.exists() && !summary.exists());
    assert!(decode_errors(&video).is_empty());
    assert_eq!(partial_files(d), Vec::<String>::new());

    // A summary in a missing directory: refused before anything is written.
    let bad = d.join("missing/s.json");
    let (video2, report2) = (d.join("v2.mp4"), d.join("r2.jsonl"));
    let (code, stderr) = run(
        &clip,
        &video2,
        &[
            "--report",
            report2.to_str().unwrap(),
            "--summary",
            bad.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("s.json"), "{stderr}");
    assert!(!video2.exists() && !report2.exists());

    // A second run writing the output a first one is writing is refused; the first completes.
    let child = spawn_slow_run(d);
    assert!(wait_for_first_report_line(d, Duration::from_secs(120)));
    let (code, stderr) = run(&clip, &d.join("i.mp4"), &[]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("i.mp4") && stderr.contains("is writing it right now"),
        "{stderr}"
    );
    kill(&child, "INT");
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(decode_errors(&d.join("i.mp4")).is_empty());
    assert_eq!(partial_files(d), Vec::<String>::new());
}

// Case 9: input that is not a plain file: standard input, a FIFO, an http:// URL (a loopback
// server only). Each was refused ("no such file", "file is empty").
#[test]
fn stdin_fifo_and_http_inputs_are_read() {
    use std::process::{Command, Stdio};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Index first: a pipe cannot seek back to an index at the end (ffmpeg cannot either).
    let clip = from_sample(
        d,
        "clip.mp4",
        &["-t", "1", "-c", "copy", "-movflags", "+faststart"],
    );
    let frames = |report: &Path| read_jsonl(report).len();

    // stdin
    let report = d.join("stdin.jsonl");
    let o = Command::new(assert_cmd::cargo::cargo_bin("lanetrack"))
        .args(["run", "-", "--quiet", "--preset", "ultrafast", "--report"])
        .arg(&report)
        .current_dir(d)
        .stdin(std::fs::File::open(&clip).unwrap())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "stdin: {stderr}");
    assert_eq!(frames(&report), 25, "stdin");
    let out = d.join("stdin.lanes.mp4");
    assert_eq!(ffmpeg_video_frames(&out), 25);
    assert!(stream(&probe(&out), "audio").is_some(), "stdin: audio kept");

    // FIFO, fed by a writer that starts after lanetrack
    let fifo = d.join("feed.mp4");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo reads the NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let writer = {
        let (clip, fifo) = (clip.clone(), fifo.clone());
        std::thread::spawn(move || {
            let data = std::fs::read(clip).unwrap();
            std::fs::write(fifo, data).unwrap();
        })
    };
    let report = d.join("fifo.jsonl");
    let (code, stderr) = run(
        &fifo,
        &d.join("fifo.lanes.mp4"),
        &[
            "--preset",
            "ultrafast",
            "--report",
            report.to_str().unwrap(),
        ],
    );
    writer.join().unwrap();
    assert_eq!(code, Some(0), "fifo: {stderr}");
    assert_eq!(frames(&report), 25, "fifo");

    // http:// on a loopback server in the clip's directory
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut server = Command::new("python3")
        .args([
            "-m",
            "http.server",
            "--bind",
            "127.0.0.1",
            &port.to_string(),
        ])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("python3 for a loopback HTTP server");
    let up = (0..100).any(|_| {
        std::thread::sleep(Duration::from_millis(100));
        std::net::TcpStream::connect(("127.0.0.1", port)).is_ok()
    });
    let report = d.join("http.jsonl");
    let url = format!("http://127.0.0.1:{port}/clip.mp4?X-Amz-Signature=abc.def");
    let o = Command::new(assert_cmd::cargo::cargo_bin("lanetrack"))
        .args(["run", &url, "--quiet", "--preset", "ultrafast", "--report"])
        .arg(&report)
        .current_dir(d)
        .output()
        .unwrap();
    let _ = server.kill();
    let _ = server.wait();
    assert!(up, "the loopback server did not start");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "http: {stderr}");
    assert_eq!(frames(&report), 25, "http");
    assert_eq!(
        ffmpeg_video_frames(&d.join("clip.lanes.mp4")),
        25,
        "named after the URL's file"
    );
}

/// Give the (only) track of an MP4 the display matrix `[a b; c d]` (whole numbers), by
/// rewriting its `tkhd` box: FFmpeg 5.1's command line cannot set one (`-display_rotation` came
/// later, the `rotate` tag is ignored).
fn set_track_matrix(path: &Path, m: [i32; 4]) {
    let mut b = std::fs::read(path).unwrap();
    let p = b.windows(4).position(|w| w == b"tkhd").expect("tkhd");
    let start = p - 4;
    let at = start + if b[p + 4] == 0 { 48 } else { 60 };
    for (k, v) in [m[0], m[1], 0, m[2], m[3], 0].iter().enumerate() {
        b[at + 4 * k..at + 4 * k + 4].copy_from_slice(&(v << 16).to_be_bytes());
    }
    std::fs::write(path, b).unwrap();
}

fn detected(report: &Path) -> usize {
    read_jsonl(report)
        .iter()
        .filter(|r| r["detected"] == true)
        .count()
}

/// Mean absolute difference of frame `n` of two videos (luma).
fn frame_difference(a: &Path, b: &Path, n: usize, dir: &Path) -> f64 {
    let (fa, fb) = (gray_frame(a, n, dir), gray_frame(b, n, dir));
    assert_eq!(fa.dimensions(), fb.dimensions());
    let sum: u64 = fa
        .pixels()
        .zip(fb.pixels())
        .map(|(p, q)| u64::from(p.0[0].abs_diff(q.0[0])))
        .sum();
    sum as f64 / (fa.width() * fa.height()) as f64
}

// Case 7: an upside-down mount (display matrix 180°) and a portrait phone (90°): frames are
// turned upright before lane finding, and the output is written upright, without a matrix.
#[test]
fn rotated_video_is_turned_upright_before_lane_finding() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let camera = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/udacity_camera.toml");
    let enc = ["-t", "2", "-an", "-c:v", "libx264", "-preset", "ultrafast"];
    let upright = from_sample(d, "upright.mp4", &enc);
    let flipped = from_sample(
        d,
        "flipped.mp4",
        &[&enc[..], &["-vf", "hflip,vflip"]].concat(),
    );
    set_track_matrix(&flipped, [-1, 0, 0, -1]);
    let portrait = from_sample(
        d,
        "portrait.mp4",
        &[&enc[..], &["-vf", "transpose=2"]].concat(),
    );
    set_track_matrix(&portrait, [0, 1, -1, 0]);

    let process = |input: &Path| {
        let out = input.with_extension("lanes.mp4");
        let report = input.with_extension("jsonl");
        let (code, stderr) = run(
            input,
            &out,
            &[
                "--preset",
                "ultrafast",
                "--camera",
                camera.to_str().unwrap(),
                "--report",
                report.to_str().unwrap(),
            ],
        );
        assert_eq!(code, Some(0), "{}: {stderr}", input.display());
        (out, detected(&report))
    };
    let (reference, found) = process(&upright);
    assert!(found >= 40, "upright: {found} of 50 frames detected");
    for input in [&flipped, &portrait] {
        let (out, n) = process(input);
        assert!(
            n + 2 >= found,
            "{}: {n} frames detected, upright {found}",
            input.display()
        );
        let v = stream(&probe(&out), "video").cloned().unwrap();
        assert_eq!(
            (v["width"].as_i64(), v["height"].as_i64()),
            (Some(1280), Some(720))
        );
        assert!(
            v["side_data_list"].is_null(),
            "no display matrix on the upright output: {v}"
        );
        let diff = frame_difference(&out, &reference, 25, d);
        assert!(
            diff < 3.0,
            "{}: differs from upright by {diff}",
            input.display()
        );
    }
}

// Case 6: a 320x180 thumbnail track first, the 1280x720 video second, and a subtitle track.
// The big one is processed (as ffmpeg picks), the summary names it, `--stream N` picks another,
// and what is not kept is named in a warning.
#[test]
fn the_largest_video_stream_is_processed_and_named_and_stream_picks_another() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let srt = d.join("subs.srt");
    std::fs::write(&srt, "1\n00:00:00,000 --> 00:00:01,500\nspeed 88 km/h\n").unwrap();
    let multi = d.join("multi.mp4");
    let sample = sample_clip();
    ffmpeg(&[
        "-i",
        sample.to_str().unwrap(),
        "-i",
        srt.to_str().unwrap(),
        "-t",
        "1",
        "-filter_complex",
        "[0:v]scale=320:180[thumb]",
        "-map",
        "[thumb]",
        "-map",
        "0:v",
        "-map",
        "0:a",
        "-map",
        "1",
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        "-c:a",
        "copy",
        "-c:s",
        "mov_text",
        multi.to_str().unwrap(),
    ]);
    let summary_of = |extra: &[&str]| {
        let summary = d.join("s.json");
        let out = d.join("multi.lanes.mp4");
        let args = [&["--summary", summary.to_str().unwrap()], extra].concat();
        let (code, stderr) = run(&multi, &out, &args);
        let s: serde_json::Value = match code {
            Some(0) => serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap(),
            _ => serde_json::Value::Null,
        };
        (code, stderr, s)
    };
    let (code, stderr, s) = summary_of(&[]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(s["video_stream"], "stream 1: h264 1280x720", "{s}");
    assert_eq!(s["width"], 1280);
    assert!(
        stderr.contains("stream 0: h264 320x180 not (choose with --stream N)"),
        "{stderr}"
    );
    assert!(
        stderr.contains("stream 3: subtitle mov_text not kept"),
        "{stderr}"
    );

    let (code, stderr, s) = summary_of(&["--stream", "0"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(s["video_stream"], "stream 0: h264 320x180", "{s}");
    assert_eq!(s["width"], 320);

    let (code, stderr, _) = summary_of(&["--stream", "2"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("stream 2 is not a video stream") && stderr.contains("stream 2: audio aac"),
        "{stderr}"
    );
}
