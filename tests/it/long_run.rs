//! Many runs in one process: memory stays flat and every run's report is identical.

use crate::common;

use std::path::Path;

use lanetrack::Pipeline;

/// Resident set size of this process, kB (Linux).
fn rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

fn one_run(input: &Path, camera: &Path, report: &Path) -> u64 {
    let done = Pipeline::new(input)
        .camera_file(camera)
        .threads(2)
        .report(report)
        .run()
        .unwrap();
    done.summary.frames
}

/// Set in the child process that does the measuring (see below).
const ALONE_ENV: &str = "LANETRACK_TEST_LONG_RUN_ALONE";

#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn ten_runs_in_one_process_keep_memory_flat_and_reports_identical() {
    // This binary holds every integration test, and the harness runs them on threads of one
    // process: their allocations would show in this process's RSS, and `mallopt` below must come
    // before any other thread exists. So the measurement runs in a fresh copy of this binary that
    // runs only this test; here we start it and check that it ran and passed.
    if std::env::var_os(ALONE_ENV).is_none() {
        let name = format!(
            "{}::ten_runs_in_one_process_keep_memory_flat_and_reports_identical",
            module_path!().split_once("::").map_or("", |(_, m)| m)
        );
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args([name.as_str(), "--exact", "--nocapture", "--test-threads=1"])
            .env(ALONE_ENV, "1")
            // A skip notice from the child must be seen, as it would be from this process.
            .stderr(std::process::Stdio::inherit())
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && stdout.contains("1 passed"),
            "the test run alone failed ({}):\n{stdout}",
            out.status
        );
        return;
    }
    let input = common::shared_data(
        "project_video.mp4",
        "ten_runs (full clip; using the bundled sample instead)",
    )
    .unwrap_or_else(common::sample_clip);
    let camera = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/udacity_camera.toml");
    // glibc gives threads their own malloc arenas (up to eight per core), and which runs'
    // threads land in new ones depends on timing: RSS then creeps up over the first runs for no
    // fault of ours (76 → 141 MB over ten runs was seen, passing and failing the bound below
    // by luck). Two arenas take that noise out, so what growth is left is ours.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only tunes the allocator; called before this test starts any thread, in a
    // process that runs no other test (see above).
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 2);
    }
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
    // A leak grows with every run (one run's tables or frames are 10+ MB, so six runs add 60+
    // MB); without it RSS wanders by what the last run happened to leave freed but mapped (with
    // two arenas: 45..78 MB, no trend). So compare the middle of runs 2-4 with that of 8-10.
    println!("RSS after each run (kB): {rss:?}");
    let median = |s: &[u64]| {
        let mut s = s.to_vec();
        s.sort_unstable();
        s[s.len() / 2]
    };
    let (early, late) = (median(&rss[1..4]), median(&rss[7..10]));
    assert!(
        late <= early + 25 * 1024,
        "RSS grew from a median {early} kB (runs 2-4) to {late} kB (runs 8-10): {rss:?}"
    );
}
