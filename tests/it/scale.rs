//! `lanetrack run --shard/--inputs-from/--skip-existing` on local files: which files each shard
//! runs, the per-shard batch summary, what a rerun skips, and the usage errors (exit 2).
//! Object storage is exercised by scripts/it-scale.sh against a real S3 API.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::common::*;
use serde_json::Value;

/// Every variable `--shard auto` reads, so the machine's own (a test run inside a Slurm job)
/// cannot leak in.
const SCHEDULER_VARS: &[&str] = &[
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_TASK_COUNT",
    "JOB_COMPLETION_INDEX",
    "AWS_BATCH_JOB_ARRAY_INDEX",
    "AWS_BATCH_JOB_ARRAY_SIZE",
];

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("JSON")
}

/// `n` one-frame clips `c0.mp4`… in `dir`.
fn clips(dir: &Path, n: usize) -> Vec<PathBuf> {
    let first = from_sample(
        dir,
        "c0.mp4",
        &[
            "-frames:v",
            "1",
            "-an",
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
        ],
    );
    let mut all = vec![first.clone()];
    for i in 1..n {
        let p = dir.join(format!("c{i}.mp4"));
        std::fs::copy(&first, &p).unwrap();
        all.push(p);
    }
    all
}

fn run(extra: &[&str], env: &[(&str, &str)]) -> assert_cmd::assert::Assert {
    let mut cmd = lanetrack();
    cmd.arg("run")
        .args(["--quiet", "--no-video", "--jobs", "1", "--threads", "1"])
        .args(extra)
        .timeout(Duration::from_secs(300));
    for v in SCHEDULER_VARS {
        cmd.env_remove(v);
    }
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.assert()
}

/// The file names (`c3.mp4`) of a batch summary's entries with `status`.
fn files_with(summary: &Value, status: &str) -> BTreeSet<String> {
    summary["files"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["status"] == status)
        .map(|f| {
            Path::new(f["input"].as_str().unwrap())
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect()
}

fn names(v: &[&str]) -> BTreeSet<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn manifest_shards_take_every_nth_line_and_together_cover_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let inputs = clips(d, 5);
    let manifest = d.join("list.txt");
    let mut text = String::from("# five clips\n\n");
    for p in &inputs {
        text.push_str(&format!("{}\n", p.display()));
    }
    std::fs::write(&manifest, text).unwrap();
    let out = d.join("out");
    for i in 0..2 {
        run(
            &[
                "--inputs-from",
                manifest.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--shard",
                &format!("{i}/2"),
            ],
            &[],
        )
        .success();
    }
    let s0 = read_json(&out.join("batch-0-of-2.json"));
    let s1 = read_json(&out.join("batch-1-of-2.json"));
    // Lines 0, 2, 4 and 1, 3 (comment and blank lines take no position).
    assert_eq!(
        files_with(&s0, "ok"),
        names(&["c0.mp4", "c2.mp4", "c4.mp4"])
    );
    assert_eq!(files_with(&s1, "ok"), names(&["c1.mp4", "c3.mp4"]));
    assert_eq!(s0["shard"]["index"], 0);
    assert_eq!(s1["shard"]["count"], 2);
    assert_eq!(s0["shard"]["source"], "explicit");
    assert_eq!(s0["shard"]["assigned_by"], "position");
    assert_eq!(s0["shard"]["batch_files"], 5);
    for i in 0..5 {
        assert_eq!(
            read_json(&out.join(format!("c{i}.summary.json")))["frames"],
            1
        );
    }
    assert!(!out.join("batch.json").exists());
}

#[test]
fn name_shards_of_a_directory_are_disjoint_cover_it_and_follow_the_fixed_hash() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("in");
    std::fs::create_dir(&d).unwrap();
    let inputs = clips(&d, 6);
    let out = dir.path().join("out");
    let mut seen = BTreeSet::new();
    for i in 0..3u32 {
        run(
            &[
                d.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--shard",
                &format!("{i}/3"),
            ],
            &[],
        )
        .success();
        let s = read_json(&out.join(format!("batch-{i}-of-3.json")));
        assert_eq!(s["shard"]["assigned_by"], "name");
        let ran = files_with(&s, "ok");
        for f in &ran {
            // The library's documented assignment, not whatever the listing order gave.
            let key = lanetrack::shard::InputKey::Name(f);
            assert_eq!(lanetrack::shard::Shard::of(key, 3), i, "{f}");
            assert!(seen.insert(f.clone()), "{f} ran in two shards");
        }
    }
    let all: BTreeSet<String> = inputs
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(seen, all);
}

#[test]
fn shard_auto_takes_slurm_and_kubernetes_variables() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let inputs = clips(d, 4);
    let manifest = d.join("list.txt");
    let lines: Vec<String> = inputs.iter().map(|p| p.display().to_string()).collect();
    std::fs::write(&manifest, lines.join("\n")).unwrap();
    let out = d.join("out");
    let m = manifest.to_str().unwrap();
    let o = out.to_str().unwrap();
    run(
        &["--inputs-from", m, "-o", o, "--shard", "auto"],
        &[
            ("SLURM_ARRAY_TASK_ID", "11"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ],
    )
    .success();
    let s = read_json(&out.join("batch-1-of-2.json"));
    assert_eq!(s["shard"]["source"], "slurm");
    assert_eq!(files_with(&s, "ok"), names(&["c1.mp4", "c3.mp4"]));

    run(
        &[
            "--inputs-from",
            m,
            "-o",
            o,
            "--shard",
            "auto",
            "--shard-count",
            "4",
        ],
        &[("JOB_COMPLETION_INDEX", "2")],
    )
    .success();
    let s = read_json(&out.join("batch-2-of-4.json"));
    assert_eq!(s["shard"]["source"], "kubernetes");
    assert_eq!(files_with(&s, "ok"), names(&["c2.mp4"]));
}

#[test]
fn skip_existing_skips_finished_files_and_redoes_stopped_ones() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("in");
    std::fs::create_dir(&d).unwrap();
    clips(&d, 2);
    let out = dir.path().join("out");
    let args = [d.to_str().unwrap(), "-o", out.to_str().unwrap()];
    run(&args, &[]).success();
    let report = out.join("c0.jsonl");
    let first = std::fs::metadata(&report).unwrap().modified().unwrap();

    let mut again = args.to_vec();
    again.push("--skip-existing");
    let assert = run(&again, &[]).success();
    let s = read_json(&out.join("batch.json"));
    assert_eq!(files_with(&s, "skipped"), names(&["c0.mp4", "c1.mp4"]));
    assert_eq!(s["totals"]["skipped"], 2);
    assert_eq!(s["totals"]["frames"], 0);
    assert!(s["files"][0]["skipped_because"]
        .as_str()
        .unwrap()
        .contains("c0.summary.json exists"));
    assert_eq!(
        std::fs::metadata(&report).unwrap().modified().unwrap(),
        first,
        "a skipped file's outputs are left alone"
    );
    drop(assert);

    // A stopped run's summary says so: it is no completion marker. A missing one is none either.
    let marker = out.join("c0.summary.json");
    let mut v = read_json(&marker);
    v["interrupted"] = Value::Bool(true);
    std::fs::write(&marker, serde_json::to_string(&v).unwrap()).unwrap();
    std::fs::remove_file(out.join("c1.summary.json")).unwrap();
    run(&again, &[]).success();
    let s = read_json(&out.join("batch.json"));
    assert_eq!(files_with(&s, "ok"), names(&["c0.mp4", "c1.mp4"]));
    assert_eq!(read_json(&marker)["interrupted"], false);
}

#[test]
fn a_shard_with_no_files_succeeds_with_an_empty_summary() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let inputs = clips(d, 1);
    let out = d.join("out");
    // One input over three shards by position: shards 1 and 2 have nothing to do.
    let manifest = d.join("list.txt");
    std::fs::write(&manifest, format!("{}\n", inputs[0].display())).unwrap();
    run(
        &[
            "--inputs-from",
            manifest.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--shard",
            "2/3",
        ],
        &[],
    )
    .success();
    let s = read_json(&out.join("batch-2-of-3.json"));
    assert_eq!(s["totals"]["files"], 0);
    assert_eq!(s["shard"]["batch_files"], 1);
}

#[test]
fn bad_shard_values_are_usage_errors_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let inputs = clips(d, 1);
    let input = inputs[0].to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let manifest = d.join("list.txt");
    std::fs::write(&manifest, format!("{input}\n")).unwrap();
    let m = manifest.to_str().unwrap();
    // Arguments, environment, what the message must say.
    type Case<'a> = (Vec<&'a str>, Vec<(&'a str, &'a str)>, &'a str);
    let cases: Vec<Case> = vec![
        (vec![input, "-o", o, "--shard", "2/2"], vec![], "index 2"),
        (vec![input, "-o", o, "--shard", "0/0"], vec![], "count 0"),
        (vec![input, "-o", o, "--shard", "x"], vec![], "expected I/N"),
        (
            vec![input, "-o", o, "--shard", "auto"],
            vec![],
            "no scheduler variable",
        ),
        (
            vec![input, "-o", o, "--shard", "auto"],
            vec![("JOB_COMPLETION_INDEX", "0")],
            "--shard-count",
        ),
        (
            vec![input, "-o", o, "--shard", "auto", "--shard-count", "2"],
            vec![("JOB_COMPLETION_INDEX", "5")],
            "index 5",
        ),
        (
            vec![input, "-o", o, "--shard", "auto"],
            vec![
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
                ("AWS_BATCH_JOB_ARRAY_INDEX", "1"),
            ],
            "more than one scheduler",
        ),
        (
            vec![input, "-o", o, "--shard", "0/2", "--shard-count", "2"],
            vec![],
            "--shard-count is for --shard auto",
        ),
        (
            vec!["--inputs-from", m, input, "-o", o],
            vec![],
            "--inputs-from takes the place",
        ),
    ];
    for (args, env, expect) in cases {
        let a = run(&args, &env).code(2);
        let stderr = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
        assert!(stderr.contains(expect), "{args:?} {env:?}: {stderr}");
    }
    assert!(!out.exists(), "a usage error wrote nothing");

    let empty = d.join("empty.txt");
    std::fs::write(&empty, "# nothing yet\n").unwrap();
    let a = run(&["--inputs-from", empty.to_str().unwrap(), "-o", o], &[]).code(2);
    let stderr = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(stderr.contains("names no input"), "{stderr}");
}
