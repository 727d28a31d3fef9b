//! Bad input, odd formats and hostile outputs: each processes correctly or fails with one clear
//! line naming the file, exit 1, no panic, nothing half-written at the target.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::common::*;

fn run(input: &Path, output: &Path) -> (Option<i32>, String) {
    run_with(input, output, &[])
}

fn run_with(input: &Path, output: &Path, extra: &[&str]) -> (Option<i32>, String) {
    run_status(input, output, extra)
}

fn video_frames(path: &Path) -> u64 {
    stream(&probe(path), "video").unwrap()["nb_read_frames"]
        .as_str()
        .unwrap()
        .parse()
        .unwrap()
}

/// Succeeds, writes the expected number of frames, decodes cleanly.
fn assert_processes(input: &Path, frames: u64) {
    let out = input.with_extension("out.mp4");
    let (code, stderr) = run(input, &out);
    assert_eq!(code, Some(0), "{}: {stderr}", input.display());
    assert_eq!(video_frames(&out), frames, "{}", input.display());
    assert!(decode_errors(&out).is_empty(), "{}", input.display());
}

/// Fails with one line naming the file and containing `why`; nothing at the target.
fn assert_fails(input: &Path, why: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.mp4");
    let (code, stderr) = run(input, &out);
    assert_eq!(code, Some(1), "{}: {stderr}", input.display());
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains(&*input.file_name().unwrap().to_string_lossy()),
        "{stderr}"
    );
    assert!(stderr.contains(why), "expected {why:?}: {stderr}");
    assert!(!stderr.contains("panicked"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn unusual_formats_and_sizes_process_correctly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let one_s = ["-t", "1", "-an"];
    let cases: Vec<(PathBuf, u64)> = vec![
        (
            from_sample(
                d,
                "ten_bit.mp4",
                &[
                    &one_s[..],
                    &[
                        "-pix_fmt",
                        "yuv420p10le",
                        "-c:v",
                        "libx264",
                        "-preset",
                        "ultrafast",
                    ],
                ]
                .concat(),
            ),
            25,
        ),
        (
            from_sample(
                d,
                "yuv444.mp4",
                &[
                    &one_s[..],
                    &[
                        "-pix_fmt",
                        "yuv444p",
                        "-c:v",
                        "libx264",
                        "-preset",
                        "ultrafast",
                    ],
                ]
                .concat(),
            ),
            25,
        ),
        (
            from_sample(
                d,
                "gray.mkv",
                &[&one_s[..], &["-pix_fmt", "gray", "-c:v", "ffv1"]].concat(),
            ),
            25,
        ),
        (
            from_sample(
                d,
                "fps60.mp4",
                &[
                    &one_s[..],
                    &["-r", "60", "-c:v", "libx264", "-preset", "ultrafast"],
                ]
                .concat(),
            ),
            60,
        ),
        (
            from_sample(
                d,
                "hd1080.mp4",
                &[
                    &one_s[..],
                    &[
                        "-vf",
                        "scale=1920:1080",
                        "-c:v",
                        "libx264",
                        "-preset",
                        "ultrafast",
                    ],
                ]
                .concat(),
            ),
            25,
        ),
        (
            from_sample(
                d,
                "portrait.mp4",
                &[
                    &one_s[..],
                    &[
                        "-vf",
                        "transpose=1",
                        "-c:v",
                        "libx264",
                        "-preset",
                        "ultrafast",
                    ],
                ]
                .concat(),
            ),
            25,
        ),
        (
            from_sample(
                d,
                "tiny1.mkv",
                &[&one_s[..], &["-vf", "scale=1:1", "-c:v", "ffv1"]].concat(),
            ),
            25,
        ),
        (
            from_sample(
                d,
                "tiny2.mp4",
                &[
                    &one_s[..],
                    &["-vf", "scale=2:2", "-pix_fmt", "yuv444p", "-c:v", "libx264"],
                ]
                .concat(),
            ),
            25,
        ),
        (from_sample(d, "still.png", &["-frames:v", "1"]), 1),
    ];
    for (input, frames) in cases {
        assert_processes(&input, frames);
    }
}

#[test]
fn resolution_change_mid_stream_is_scaled_to_the_first_size() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = from_sample(
        d,
        "a.ts",
        &["-t", "1", "-an", "-c:v", "libx264", "-preset", "ultrafast"],
    );
    let b = from_sample(
        d,
        "b.ts",
        &[
            "-ss",
            "1",
            "-t",
            "1",
            "-an",
            "-vf",
            "scale=640:360",
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
        ],
    );
    let both = d.join("change.ts");
    let mut bytes = std::fs::read(a).unwrap();
    bytes.extend(std::fs::read(b).unwrap());
    std::fs::write(&both, bytes).unwrap();
    let out = d.join("change.mp4");
    let (code, stderr) = run(&both, &out);
    assert_eq!(code, Some(0), "{stderr}");
    let p = probe(&out);
    let v = stream(&p, "video").unwrap();
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(1280), Some(720))
    );
    assert_eq!(video_frames(&out), 50);
}

#[test]
fn corrupt_bytes_mid_stream_are_reported_with_their_position_and_the_rest_processed() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(sample_clip()).unwrap();
    let n = bytes.len();
    // Deterministic garbage over 20 kB a third of the way in (inside the media data).
    let mut x = 0x2545_f491_u32;
    for b in &mut bytes[n / 3..n / 3 + 20_000] {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        *b = x as u8;
    }
    let input = dir.path().join("corrupt.mp4");
    std::fs::write(&input, bytes).unwrap();
    let out = dir.path().join("corrupt.out.mp4");
    let (code, stderr) = run(&input, &out);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stderr.contains("warning") && stderr.contains("corrupt.mp4") && stderr.contains("byte "),
        "{stderr}"
    );
    let frames = video_frames(&out);
    assert!((115..=125).contains(&frames), "{frames} frames");
}

#[test]
fn garbage_inputs_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut x = 12345u64;
    let random: Vec<u8> = (0..200_000)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 56) as u8
        })
        .collect();
    std::fs::write(d.join("random.mp4"), &random).unwrap();
    assert_fails(&d.join("random.mp4"), "cannot open as video");
    // A JPEG named .mp4 is a still image to FFmpeg, which probes content, not names: it works.
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/test_images/test1.jpg"),
        d.join("photo.mp4"),
    )
    .unwrap();
    assert_processes(&d.join("photo.mp4"), 1);
}

#[test]
fn truncated_files_at_10_50_90_percent() {
    let dir = tempfile::tempdir().unwrap();
    let fast = from_sample(
        dir.path(),
        "fast.mp4",
        &["-c", "copy", "-movflags", "+faststart"],
    );
    let bytes = std::fs::read(&fast).unwrap();
    // Decoder frame threads change where a bad packet's error surfaces (on a later send, the
    // end-of-stream one included), so the cut is tried with each thread count.
    for (pct, threads) in [(10, "0"), (10, "1"), (10, "2"), (50, "0"), (90, "2")] {
        let cut = dir.path().join(format!("cut{pct}.mp4"));
        std::fs::write(&cut, &bytes[..bytes.len() * pct / 100]).unwrap();
        let out = dir.path().join(format!("cut{pct}.out.mp4"));
        let threads: &[&str] = match threads {
            "0" => &[],
            t => &["--threads", t],
        };
        let (code, stderr) = run_with(&cut, &out, threads);
        assert_eq!(code, Some(1), "{pct}% {threads:?}: {stderr}");
        assert!(
            stderr.contains(&format!("cut{pct}.mp4")) && stderr.contains("truncated"),
            "{pct}%: {stderr}"
        );
        assert!(!stderr.contains("panicked"));
        let frames = video_frames(&out);
        assert!(frames > 0 && frames < 125, "{pct}%: {frames} frames kept");
        assert!(
            decode_errors(&out).is_empty(),
            "{pct}%: kept output decodes cleanly"
        );
    }
}

#[test]
fn unreadable_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("secret.mp4");
    std::fs::copy(sample_clip(), &input).unwrap();
    let out = dir.path().join("o.mp4");
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&input, std::fs::Permissions::from_mode(0o000)).unwrap();
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o777)).unwrap();
    // Root reads anything: drop to `nobody` for the run when we are root.
    // SAFETY: geteuid has no preconditions.
    let bin = assert_cmd::cargo::cargo_bin("lanetrack");
    let mut cmd = if unsafe { libc::geteuid() } == 0 {
        let mut c = std::process::Command::new("setpriv");
        c.args(["--reuid=65534", "--regid=65534", "--clear-groups"])
            .arg(&bin);
        c
    } else {
        std::process::Command::new(&bin)
    };
    let o = cmd
        .arg("run")
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("secret.mp4") && stderr.contains("ermission denied"),
        "{stderr}"
    );
    assert!(!out.exists());
}

#[test]
fn hostile_outputs_fail_cleanly_and_leave_the_input_alone() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("in.mp4");
    std::fs::copy(sample_clip(), &input).unwrap();
    let before = std::fs::read(&input).unwrap();

    // Output equal to the input.
    let o = lanetrack()
        .arg("run")
        .arg(&input)
        .arg("-o")
        .arg(&input)
        .arg("--quiet")
        .assert()
        .code(2);
    assert!(String::from_utf8_lossy(&o.get_output().stderr).contains("overwrite the input"));

    // A directory that does not exist.
    let (code, stderr) = run(&input, &d.join("no/such/dir/o.mp4"));
    assert_eq!(code, Some(1));
    assert!(
        stderr.contains("o.mp4") && stderr.contains("cannot write"),
        "{stderr}"
    );

    // A full disk, simulated by a file-size limit.
    let target = d.join("full.mp4");
    let o = std::process::Command::new("bash")
        .arg("-c")
        .arg(format!(
            "ulimit -f 400; exec '{}' run '{}' -o '{}' --quiet",
            assert_cmd::cargo::cargo_bin("lanetrack").display(),
            input.display(),
            target.display()
        ))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("full.mp4") && stderr.contains("File too large"),
        "{stderr}"
    );
    assert!(!target.exists());
    let names: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["in.mp4".to_string()], "only the input is left");
    assert_eq!(std::fs::read(&input).unwrap(), before, "input untouched");
}

#[test]
fn decode_stage_fault_is_reported_too() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.mp4");
    let a = lanetrack()
        .env("LANETRACK_FAULT", "decode:12")
        .arg("run")
        .arg(sample_clip())
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .timeout(Duration::from_secs(60))
        .assert()
        .code(1);
    assert!(String::from_utf8_lossy(&a.get_output().stderr).contains("stage decode at frame 12"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn huge_8000x8000_frames_are_processed() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.mp4");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "testsrc=size=8000x8000:rate=5",
        "-frames:v",
        "2",
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        big.to_str().unwrap(),
    ]);
    assert_processes(&big, 2);
}
