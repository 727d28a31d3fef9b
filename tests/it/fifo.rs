//! Issue 35: a FIFO given as the input (`mkfifo f; lanetrack run f`). FFmpeg's file protocol
//! opened it with a blocking open(2), which waits for a writer and which neither FFmpeg's
//! interrupt callback nor a signal ends: Ctrl-C and `--timeout` did nothing while nobody wrote.
//! Once a writer has sent frames and stalls, Ctrl-C must keep them.

use std::io::Write;
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::Duration;

use crate::never_lose::{
    assert_stopped_keeping_the_sample, bin, sample_ts, send_signal, wait_until_stalled, wait_within,
};

fn mkfifo(path: &Path) {
    let status = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .unwrap();
    assert!(status.success());
}

/// `lanetrack run FIFO` into `d` with `extra` flags.
fn spawn_on_fifo(d: &Path, fifo: &Path, extra: &[&str]) -> Child {
    bin()
        .arg("run")
        .arg(fifo)
        .args(["--warp", "config", "--quiet", "-o"])
        .arg(d.join("x.mp4"))
        .arg("--report")
        .arg(d.join("x.jsonl"))
        .args(extra)
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Whatever is in `d` besides `keep`: an output or a temporary left behind.
fn left_in(d: &Path, keep: &[&str]) -> Vec<String> {
    std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

#[test]
fn a_fifo_nobody_wrote_to_could_not_be_stopped_by_ctrl_c() {
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let fifo = d.join("f");
        mkfifo(&fifo);
        let mut child = spawn_on_fifo(d, &fifo, &[]);
        // Long enough to be waiting for the writer (the process starts in a few ms).
        std::thread::sleep(Duration::from_secs(1));
        assert!(child.try_wait().unwrap().is_none(), "SIG{sig}: ended alone");
        send_signal(&child, sig);
        // Nobody ever opens the FIFO for writing: only our own wait can end.
        let (status, stderr) =
            wait_within(&mut child, Duration::from_secs(10), "FIFO without a writer");
        assert_eq!(status, Some(code), "SIG{sig}: {stderr}");
        assert!(
            stderr.contains("interrupted before the first frame; no output written"),
            "SIG{sig}: {stderr}"
        );
        assert!(stderr.contains("stopped while opening it"), "{stderr}");
        assert_eq!(left_in(d, &["f"]), Vec::<String>::new(), "SIG{sig}");
    }
}

#[test]
fn a_fifo_nobody_wrote_to_ignored_the_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fifo = d.join("f");
    mkfifo(&fifo);
    let mut child = spawn_on_fifo(d, &fifo, &["--timeout", "2"]);
    let (status, stderr) = wait_within(
        &mut child,
        Duration::from_secs(30),
        "FIFO without a writer, --timeout 2",
    );
    assert_eq!(status, Some(1), "{stderr}");
    let named = format!(
        "{}: no data came for 2 s while opening it (--timeout)",
        fifo.display()
    );
    assert!(stderr.contains(&named), "{stderr}");
    assert_eq!(left_in(d, &["f"]), Vec::<String>::new());
}

#[test]
fn a_fifo_whose_writer_stalled_lost_the_frames_to_ctrl_c() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ts = sample_ts(d);
    let fifo = d.join("f");
    mkfifo(&fifo);
    let mut child = spawn_on_fifo(d, &fifo, &[]);
    // The writer comes after lanetrack is waiting, sends the whole sample and then holds the
    // FIFO open without sending more, as a camera that stopped sending does.
    let bytes = std::fs::read(&ts).unwrap();
    let writer_fifo = fifo.clone();
    let (tx, all_sent) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(500));
        let mut w = std::fs::OpenOptions::new()
            .write(true)
            .open(writer_fifo)
            .unwrap();
        w.write_all(&bytes).unwrap();
        let _ = tx.send(());
        std::thread::sleep(Duration::from_secs(300));
        drop(w);
    });
    all_sent.recv_timeout(Duration::from_secs(300)).unwrap();
    wait_until_stalled(d);
    send_signal(&child, "INT");
    // Everything the writer sent (the whole 5 s sample) is in the video and the report.
    assert_stopped_keeping_the_sample(&mut child, d, "stalled FIFO after SIGINT");
}
