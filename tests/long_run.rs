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
    // After the allocator has settled (run 2), later runs must not keep growing: a generous
    // 40 MB of slack for allocator fragmentation, far below one leaked run's frames.
    let settled = rss[1];
    let last = *rss.last().unwrap();
    assert!(
        last <= settled + 40 * 1024,
        "RSS grew from {settled} kB to {last} kB over 10 runs: {rss:?}"
    );
}
