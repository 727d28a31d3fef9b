//! Many runs in one process: memory stays flat and every run's report is identical.

mod common;

use std::path::Path;

use lanetrack::camera::CameraModel;
use lanetrack::config::Config;
use lanetrack::pipeline::{self, NoProgress, Processing, RunOptions};
use lanetrack::report::JsonLines;
use lanetrack::video::VideoReader;

/// Resident set size of this process, kB (Linux).
fn rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

fn one_run(input: &Path, camera: &CameraModel, report: &Path) -> u64 {
    let reader = VideoReader::open(input).unwrap();
    let info = reader.info().clone();
    let cfg = Config::default();
    let processing = Processing::new(&info, Some(camera), &cfg.lane, &cfg.tracker).unwrap();
    let file: Box<dyn std::io::Write + Send> = Box::new(std::io::BufWriter::new(
        std::fs::File::create(report).unwrap(),
    ));
    let mut jl = JsonLines::new(file);
    let opts = RunOptions {
        threads: 2,
        stop: None,
        fault: None,
    };
    let r = pipeline::run(reader, None, &processing, Some(&mut jl), &opts, &NoProgress).unwrap();
    jl.into_inner().unwrap();
    r.frames
}

#[test]
fn ten_runs_in_one_process_keep_memory_flat_and_reports_identical() {
    let input = common::shared_data(
        "project_video.mp4",
        "ten_runs (full clip; using the bundled sample instead)",
    )
    .unwrap_or_else(common::sample_clip);
    let camera = CameraModel::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/udacity_camera.toml"),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut first: Option<Vec<u8>> = None;
    let mut rss = Vec::new();
    for i in 0..10 {
        let report = dir.path().join(format!("r{i}.jsonl"));
        let frames = one_run(&input, &camera, &report);
        assert!(frames >= 125);
        rss.push(rss_kb());
        let bytes = std::fs::read(&report).unwrap();
        match &first {
            None => first = Some(bytes),
            Some(f) => assert!(f == &bytes, "run {i} report differs from run 0"),
        }
    }
    // A leak grows with every run (one run's tables or frames are 10+ MB); glibc's per-thread
    // malloc arenas instead fill up over the first few runs, by how threads happened to
    // interleave, and then stay (seen under load: 76, 94, 104, 120, 128, 128, 137, 137, 137,
    // 137 MB). So: the last five runs may add at most 20 MB, and the whole series 80 MB.
    let (settled, last) = (rss[4], *rss.last().unwrap());
    assert!(
        last <= settled + 20 * 1024 && last <= rss[1] + 80 * 1024,
        "RSS grew from {settled} kB (run 5) to {last} kB (run 10): {rss:?}"
    );
}
