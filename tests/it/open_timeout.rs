//! Issue 35: `--timeout` while the input is being opened. A live input that sends nothing at all
//! (a pipe nobody writes to, a stream whose sender is not running) was ended by the timeout
//! with FFmpeg's own words, "Immediate exit requested", which name neither the input nor the
//! timeout.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn a_stalled_open_ended_by_the_timeout_said_immediate_exit_requested() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.mp4");
    // stdin is a pipe this test holds open and never writes to.
    let mut child = Command::new(assert_cmd::cargo::cargo_bin("lanetrack"))
        .args([
            "run",
            "-",
            "--warp",
            "config",
            "--quiet",
            "--timeout",
            "2",
            "-o",
        ])
        .arg(&out)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let _held_open = child.stdin.take();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("still opening 60 s later");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("-: no data came for 2 s while opening it (--timeout)"),
        "names the input and the timeout: {stderr}"
    );
    assert!(!stderr.contains("Immediate exit"), "{stderr}");
    assert!(!out.exists());
}
