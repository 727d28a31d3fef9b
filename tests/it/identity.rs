//! Byte identity with recorded outputs: `lanetrack run` on the bundled sample (both detectors,
//! JSON Lines and CSV) and on the full project video (with and without a camera) must write the
//! same reports, the same summaries once timings are removed, and the same decoded video frames
//! as the binary the fixtures in golden/identity/ were recorded with (the same runs by hand, for
//! any binary: golden/identity/by-hand.sh). Restructuring the code must not change a single output byte.
//!
//! `REGENERATE=1 cargo test --release --locked --test it identity::` rewrites the fixtures from
//! the current binary; do that only for a change that is meant to alter the output, and say so in
//! the commit. Each case's outputs stay in `target/tmp/identity/<case>/` for a diff.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

use crate::common::{lanetrack, shared_data};

/// Where the fixtures live.
fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/it/golden/identity")
}

fn regenerate() -> bool {
    std::env::var_os("REGENERATE").is_some_and(|v| v == "1")
}

/// One recorded run: its name (the stem of every output and fixture) and its inputs.
struct Case {
    name: &'static str,
    /// Input and flags before the output flags; empty = the bundled sample.
    inputs: Vec<OsString>,
    /// `jsonl` or `csv`.
    report_ext: &'static str,
    video: bool,
    /// Keep the whole frame list as a fixture (a diff names the first frame that changed), or
    /// only its hash (the project video's 1260 lines).
    frame_list: bool,
}

impl Case {
    fn sample(name: &'static str, flags: &[&str], report_ext: &'static str, video: bool) -> Case {
        Case {
            name,
            inputs: flags.iter().map(OsString::from).collect(),
            report_ext,
            video,
            frame_list: true,
        }
    }

    fn project(name: &'static str, input: PathBuf, camera: bool) -> Case {
        let mut inputs = vec![input.into_os_string()];
        if camera {
            inputs.push("--camera".into());
            inputs.push(
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("assets/udacity_camera.toml")
                    .into_os_string(),
            );
        }
        Case {
            name,
            inputs,
            report_ext: "jsonl",
            video: true,
            frame_list: false,
        }
    }

    fn report(&self) -> String {
        format!("{}.{}", self.name, self.report_ext)
    }

    /// Run the current binary as the fixtures' README says, in a fresh `target/tmp` folder.
    fn run(&self) -> PathBuf {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("identity")
            .join(self.name);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut cmd = lanetrack();
        cmd.current_dir(&dir)
            // The overlay's throughput figure is the one measured thing drawn on the video.
            .env("LANETRACK_FIXED_FPS", "25")
            .args(["run", "--threads", "2", "-q"])
            .args(&self.inputs);
        if self.video {
            // Lossless (x264's --crf 0), so the decoded frames are the drawn ones: at any other
            // rate x264's choices depend on the CPU's instruction set (the same binary wrote
            // three different frames of the sample on two machines), and the fixtures are
            // about lanetrack's pictures, not the encoder's.
            cmd.args(["-o", &format!("{}.mp4", self.name), "--crf", "0"]);
        } else {
            cmd.arg("--no-video");
        }
        cmd.args(["--report", &self.report()])
            .args(["--summary", &format!("{}.summary.json", self.name)])
            .timeout(std::time::Duration::from_secs(1800))
            .assert()
            .success();
        dir
    }

    /// Run, then compare every output with its fixture (or rewrite the fixtures).
    fn check(&self) {
        let dir = self.run();
        let golden = golden_dir();
        let mut hashes = vec![(sha256(&dir.join(self.report())), self.report())];
        let summary = summary_without_timings(&dir.join(format!("{}.summary.json", self.name)));
        let summary_file = golden.join(format!("{}.summary.json", self.name));
        let frames = if self.video {
            let list = frame_list(&dir.join(format!("{}.mp4", self.name)));
            let list_file = dir.join(format!("{}.framemd5", self.name));
            std::fs::write(&list_file, &list).unwrap();
            hashes.push((sha256(&list_file), format!("{}.framemd5", self.name)));
            Some(list)
        } else {
            None
        };
        // `sha256sum` format, so `sha256sum -c` in the outputs' folder checks them by hand too.
        let hash_text: String = hashes.iter().map(|(h, f)| format!("{h}  {f}\n")).collect();
        let hash_file = golden.join(format!("{}.sha256", self.name));
        let list_fixture = golden.join(format!("{}.framemd5", self.name));

        if regenerate() {
            std::fs::write(&hash_file, &hash_text).unwrap();
            let pretty = serde_json::to_string_pretty(&summary).unwrap() + "\n";
            std::fs::write(&summary_file, pretty).unwrap();
            if let (Some(list), true) = (&frames, self.frame_list) {
                std::fs::write(&list_fixture, list).unwrap();
            }
            eprintln!("REGENERATE: rewrote the {} fixtures", self.name);
            return;
        }

        // The frame list first: when it differs, the first changed frame is the useful news.
        if let (Some(list), true) = (&frames, self.frame_list) {
            let want = read(&list_fixture);
            if let Some((i, (got, want))) = list
                .lines()
                .zip(want.lines())
                .enumerate()
                .find(|(_, (g, w))| g != w)
            {
                panic!(
                    "{}: decoded frame {i} differs from the recording ({}):\n  got  {got}\n  want {want}",
                    self.name,
                    dir.display()
                );
            }
            assert_eq!(
                list.lines().count(),
                want.lines().count(),
                "{}: frame count",
                self.name
            );
        }
        let want_summary: Value = serde_json::from_str(&read(&summary_file)).unwrap();
        assert!(
            summary == want_summary,
            "{}: the summary (timings removed) differs from {}:\n{}",
            self.name,
            summary_file.display(),
            serde_json::to_string_pretty(&summary).unwrap()
        );
        assert_eq!(
            hash_text,
            read(&hash_file),
            "{}: report or frame hashes differ from {} (outputs in {})",
            self.name,
            hash_file.display(),
            dir.display()
        );
    }
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e} (REGENERATE=1 writes the fixtures)", path.display()))
}

/// SHA-256 of a file, hex, from coreutils' `sha256sum` (no hashing crate needed for a test).
fn sha256(path: &Path) -> String {
    let out = Command::new("sha256sum")
        .arg(path)
        .output()
        .expect("sha256sum");
    assert!(out.status.success(), "sha256sum {}", path.display());
    String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .next()
        .expect("sha256sum prints a hash")
        .to_owned()
}

/// One MD5 line per decoded video frame (ffmpeg's `framemd5`), without the `#` header, which
/// names the libavformat version rather than anything in the file.
fn frame_list(video: &Path) -> String {
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-i"])
        .arg(video)
        .args(["-map", "0:v", "-f", "framemd5", "-"])
        .output()
        .expect("ffmpeg CLI");
    assert!(
        out.status.success(),
        "ffmpeg framemd5 {}: {}",
        video.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// The summary with what is measured in time removed (`wall_s`, `fps`, each stage's
/// `ms_per_frame` and `busy_s`, the automatic view's `estimate_s`) and the input and output paths cut to their file names (the
/// input's folder is wherever the checkout is), and `input_file` (see below). Everything else
/// must be identical.
fn summary_without_timings(path: &Path) -> Value {
    let mut v: Value = serde_json::from_str(&read(path)).unwrap();
    let top = v.as_object_mut().expect("summary is an object");
    top.remove("wall_s").expect("summary has wall_s");
    top.remove("fps").expect("summary has fps");
    // Milliseconds measured on the clock, like the stage times.
    top.remove("latency").expect("summary has latency");
    for stage in top["stages"].as_object_mut().expect("stages").values_mut() {
        let stage = stage.as_object_mut().expect("a stage is an object");
        stage
            .remove("ms_per_frame")
            .expect("stage has ms_per_frame");
        stage.remove("busy_s").expect("stage has busy_s");
    }
    if let Some(Value::Object(w)) = top.get_mut("warp") {
        w.remove("estimate_s");
    }
    // The input file's identity (canonical path, modification time) is wherever and whenever
    // the checkout is; only its size is a fact about the input.
    let bytes = top
        .remove("input_file")
        .expect("summary has input_file")
        .get("bytes")
        .and_then(Value::as_u64);
    assert!(
        bytes.is_some_and(|b| b > 0),
        "input_file names the input's size"
    );
    for key in ["input", "output"] {
        if let Some(Value::String(p)) = top.get(key) {
            let name = Path::new(p).file_name().unwrap().to_string_lossy();
            top.insert(key.into(), Value::String(name.into_owned()));
        }
    }
    v
}

#[test]
fn sample_birdseye_video_report_summary() {
    Case::sample("sample", &[], "jsonl", true).check();
}

#[test]
fn sample_hough_video_report_summary() {
    Case::sample("sample-hough", &["--detector", "hough"], "jsonl", true).check();
}

#[test]
fn sample_csv_report_without_video() {
    Case::sample("sample-csv", &[], "csv", false).check();
}

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn project_video_with_camera() {
    let Some(input) = shared_data("project_video.mp4", "identity::project_video_with_camera")
    else {
        return;
    };
    Case::project("project-camera", input, true).check();
}

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn project_video_without_camera() {
    let Some(input) = shared_data(
        "project_video.mp4",
        "identity::project_video_without_camera",
    ) else {
        return;
    };
    Case::project("project-nocamera", input, false).check();
}
