//! Reports, summary statistics, plots and the lane departure warning, end to end through the real
//! binary on the bundled sample, a blacked-out copy of it, and synthetic drives with truth.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::common::*;
use predicates::str::contains;
use serde_json::Value;

/// `lanetrack run INPUT --no-video --quiet` plus `args`.
fn run(input: &Path, args: &[&std::ffi::OsStr]) {
    lanetrack()
        .arg("run")
        .arg(input)
        .args(["--no-video", "--quiet"])
        .args(args)
        .timeout(Duration::from_secs(600))
        .assert()
        .success();
}

fn os(p: &Path) -> &std::ffi::OsStr {
    p.as_os_str()
}

/// The sample with its picture black from 1.5 s to 4.5 s: the tracker coasts for its 2 s
/// timeout, then the lane is lost for about a second, then found again.
fn blacked_out(dir: &Path) -> PathBuf {
    from_sample(
        dir,
        "black.mp4",
        &[
            "-vf",
            "drawbox=x=0:y=0:w=iw:h=ih:color=black:t=fill:enable='between(t,1.5,4.5)'",
            "-an",
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
        ],
    )
}

/// The JSON value a CSV cell stands for, by column: `left_fit_b` is `left_fit[1]`,
/// `vanishing_point_y` is `vanishing_point[1]`.
fn json_for<'a>(line: &'a Value, column: &str) -> &'a Value {
    if let Some(v) = line.get(column) {
        return v;
    }
    // The JSON leaves `dropped` out when it is false; the CSV always has the column.
    static FALSE: Value = Value::Bool(false);
    if column == "dropped" {
        return &FALSE;
    }
    let (base, idx) = column.rsplit_once('_').expect("array column");
    let i = ["a", "b", "c"]
        .iter()
        .position(|s| *s == idx)
        .or_else(|| ["x", "y"].iter().position(|s| *s == idx))
        .unwrap();
    match &line[base] {
        Value::Null => &Value::Null,
        arr => &arr[i],
    }
}

#[test]
fn csv_and_jsonl_reports_hold_the_same_values() {
    let dir = tempfile::tempdir().unwrap();
    let clip = blacked_out(dir.path());
    let (jsonl, csv_path) = (dir.path().join("r.jsonl"), dir.path().join("r.csv"));
    run(&clip, &[os("--report".as_ref()), os(&jsonl)]);
    run(&clip, &[os("--report".as_ref()), os(&csv_path)]);

    let lines = read_jsonl(&jsonl);
    let mut rd = csv::Reader::from_path(&csv_path).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header, lanetrack::report::CSV_COLUMNS);
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), lines.len());
    assert!(lines.len() > 100);
    let mut compared = [0usize; 2]; // [null cells, valued cells]
    for (line, row) in lines.iter().zip(&rows) {
        for (column, cell) in header.iter().zip(row.iter()) {
            let want = json_for(line, column);
            let same = match want {
                Value::Null => cell.is_empty(),
                Value::Bool(b) => cell == b.to_string(),
                Value::String(s) => cell == s,
                Value::Number(n) => cell.parse::<f64>().ok() == n.as_f64(),
                other => panic!("{column}: unexpected JSON {other}"),
            };
            assert!(
                same,
                "frame {}: {column}: CSV {cell:?}, JSON {want}",
                line["frame"]
            );
            compared[usize::from(!want.is_null())] += 1;
        }
        // Every JSON field is in the CSV, except the arrays the CSV leaves out.
        for key in line.as_object().unwrap().keys() {
            assert!(
                header
                    .iter()
                    .any(|c| c == key || c.starts_with(&format!("{key}_")))
                    || lanetrack::report::CSV_OMITTED.contains(&key.as_str()),
                "{key} missing from the CSV"
            );
        }
    }
    // The clip has lost frames (null fits) and tracked ones: both kinds of cell were compared.
    assert!(compared[0] > 100 && compared[1] > 1000, "{compared:?}");
}

/// Percentile as the summary defines it (linear between closest ranks), computed here afresh.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    let rank = p / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (rank.floor() as usize, rank.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (rank - lo as f64)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn summary_statistics_agree_with_the_report_and_the_plot_shades_the_lost_stretch() {
    let dir = tempfile::tempdir().unwrap();
    for (name, clip) in [
        ("sample", sample_clip()),
        ("black", blacked_out(dir.path())),
    ] {
        let report = dir.path().join(format!("{name}.jsonl"));
        let summary = dir.path().join(format!("{name}.json"));
        let png = dir.path().join(format!("{name}.png"));
        run(
            &clip,
            &[
                os("--report".as_ref()),
                os(&report),
                os("--summary".as_ref()),
                os(&summary),
                os("--plot".as_ref()),
                os(&png),
            ],
        );
        let lines = read_jsonl(&report);
        let s: Value = serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap();
        let lane = &s["lane"];
        let n = lines.len();
        assert_eq!(lane["frames"], n as u64);

        let detected = lines.iter().filter(|l| l["detected"] == true).count();
        assert_eq!(lane["detected_frames"], detected as u64);
        assert!(close(
            num(&lane["detection_rate"]),
            detected as f64 / n as f64
        ));

        let mut offsets: Vec<f64> = lines
            .iter()
            .filter_map(|l| l["offset_m"].as_f64())
            .collect();
        offsets.sort_by(f64::total_cmp);
        let o = &lane["offset_m"];
        assert_eq!(o["frames"], offsets.len() as u64);
        assert!(close(
            num(&o["mean"]),
            offsets.iter().sum::<f64>() / offsets.len() as f64
        ));
        for p in [5.0, 50.0, 95.0] {
            assert!(
                close(num(&o[format!("p{p}")]), percentile(&offsets, p)),
                "p{p}"
            );
        }
        let mut radii: Vec<f64> = lines
            .iter()
            .filter_map(|l| l["radius_m"].as_f64().map(f64::abs))
            .collect();
        radii.sort_by(f64::total_cmp);
        assert!(close(
            num(&lane["radius_m"]["p50"]),
            percentile(&radii, 50.0)
        ));

        // Time per state: each frame lasts until the next one (the last as long as the one
        // before it).
        let pts: Vec<f64> = lines.iter().map(|l| num(&l["pts_s"])).collect();
        let dur = |i: usize| {
            if i + 1 < n {
                pts[i + 1] - pts[i]
            } else {
                pts[i] - pts[i - 1]
            }
        };
        let total: f64 = (0..n).map(dur).sum();
        assert!(close(num(&lane["duration_s"]), total));
        for state in ["acquiring", "tracking", "coasting", "lost"] {
            let idx: Vec<usize> = (0..n).filter(|&i| lines[i]["status"] == state).collect();
            let st = &lane["states"][state];
            assert_eq!(st["frames"], idx.len() as u64, "{state}");
            let secs: f64 = idx.iter().map(|&i| dur(i)).sum();
            assert!(close(num(&st["seconds"]), secs), "{state}");
            assert!(close(num(&st["fraction"]), secs / total), "{state}");
        }

        // Longest stretch without a lane (neither tracking nor coasting), found here by scanning
        // the statuses.
        let no_lane =
            |i: usize| !(lines[i]["status"] == "tracking" || lines[i]["status"] == "coasting");
        let mut best: Option<(usize, usize)> = None; // (start, len)
        let mut i = 0;
        while i < n {
            if no_lane(i) {
                let start = i;
                while i < n && no_lane(i) {
                    i += 1;
                }
                if best.is_none_or(|(_, len)| i - start > len) {
                    best = Some((start, i - start));
                }
            } else {
                i += 1;
            }
        }
        let img = image::open(&png).unwrap().to_rgb8();
        assert_eq!(
            img.dimensions(),
            (lanetrack::plot::PLOT_WIDTH, lanetrack::plot::PLOT_HEIGHT)
        );
        // The plot's shading colour for lost stretches.
        let shaded = img.pixels().filter(|p| p.0 == [250, 200, 200]).count();
        let Some((start, len)) = best else {
            panic!("{name}: no stretch without a lane, not even while the first lane is confirmed");
        };
        let l = &lane["longest_no_lane"];
        assert_eq!(l["frames"], len as u64, "{name}");
        assert_eq!(l["start_frame"], lines[start]["frame"], "{name}");
        assert!(close(num(&l["start_s"]), pts[start]));
        let secs: f64 = (start..start + len).map(dur).sum();
        assert!(close(num(&l["seconds"]), secs));
        assert_eq!(lane["lane_found"], true, "{name}");
        match name {
            "sample" => {
                // Only the first frames, while the first lane is confirmed.
                assert_eq!(start, 0);
                assert!(len <= 5, "{len} frames without a lane");
                assert_eq!(shaded, 0, "nothing lost, nothing shaded");
            }
            "black" => {
                // Lost from the 2 s coast timeout to the picture's return at 4.5 s, and
                // acquiring until the lane there is confirmed.
                assert!((0.5..1.7).contains(&secs), "no lane for {secs} s");
                // Three panels shaded over about a fifth of the 5 s: thousands of pixels.
                assert!(shaded > 10_000, "{shaded} shaded pixels");
            }
            other => panic!("unexpected case {other}"),
        }
    }
}

#[test]
fn svg_plot_holds_the_three_series_and_the_shading() {
    let dir = tempfile::tempdir().unwrap();
    let clip = blacked_out(dir.path());
    let svg = dir.path().join("p.svg");
    run(&clip, &[os("--plot".as_ref()), os(&svg)]);
    let text = std::fs::read_to_string(&svg).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("the SVG is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(
        root.attribute("width"),
        Some(lanetrack::plot::PLOT_WIDTH.to_string().as_str())
    );
    let series = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some("#1450B4"))
        .count();
    // Offset (split where the lane was lost), radius (likewise) and confidence.
    assert!(series >= 5, "{series} series lines");
    let shading = doc
        .descendants()
        .filter(|n| n.has_tag_name("rect") && n.attribute("fill") == Some("#FAC8C8"))
        .count();
    assert_eq!(shading, 3, "one lost stretch shaded in each panel");
    for label in ["offset (m, + right)", "|radius| (m, log)", "confidence"] {
        assert!(
            doc.descendants()
                .any(|n| n.text().map(str::trim) == Some(label)),
            "axis label {label}"
        );
    }
}

#[test]
fn unknown_report_or_plot_extension_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    for (flag, name, expect) in [
        ("--report", "r.json", ".jsonl, .csv"),
        ("--plot", "p.jpg", ".png, .svg"),
    ] {
        lanetrack()
            .args(["run", "--no-video", flag])
            .arg(dir.path().join(name))
            .assert()
            .code(2)
            .stderr(contains(name))
            .stderr(contains(expect));
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// Render a synthetic drive at 640x360 (a quarter of the pixels of the default, same camera),
/// run it, and return its report and truth.
fn synthetic(dir: &Path, scenario: &str, frames: u32) -> (Vec<Value>, Vec<Value>) {
    let cam = dir.join("quarter.camera.toml");
    if !cam.exists() {
        let camera = lanetrack::synth::udacity_camera()
            .scaled_to(640, 360)
            .unwrap()
            .0;
        lanetrack::camera::CameraFile::from_model(camera)
            .save(&cam)
            .unwrap();
    }
    let video = dir.join(format!("{scenario}.mp4"));
    lanetrack()
        .args(["synth", "--scenario", scenario, "--frames"])
        .arg(frames.to_string())
        .arg("--camera")
        .arg(&cam)
        .arg("-o")
        .arg(&video)
        .timeout(Duration::from_secs(600))
        .assert()
        .success();
    let report = dir.join(format!("{scenario}.jsonl"));
    let camera = dir.join(format!("{scenario}.camera.toml"));
    let config = dir.join(format!("{scenario}.config.toml"));
    run(
        &video,
        &[
            os("--camera".as_ref()),
            os(&camera),
            os("--config".as_ref()),
            os(&config),
            os("--report".as_ref()),
            os(&report),
        ],
    );
    (
        read_jsonl(&report),
        read_jsonl(&dir.join(format!("{scenario}.truth.jsonl"))),
    )
}

#[test]
fn departure_warning_fires_before_a_lane_change_crosses_and_not_on_a_straight() {
    let dir = tempfile::tempdir().unwrap();
    let vehicle_half = lanetrack::departure::DepartureConfig::default().vehicle_width_m / 2.0;

    // lane-change: from lane 0 into lane 1 (to the right) between 2 s and 6 s.
    let (report, truth) = synthetic(dir.path(), "lane-change", 150);
    assert_eq!(report.len(), truth.len());
    // The truth's crossing: the vehicle's right edge over the right line.
    let crossing = truth
        .iter()
        .position(|t| num(&t["offset_m"]) + vehicle_half >= num(&t["lane_width_m"]) / 2.0)
        .expect("the truth crosses the line");
    let first = report
        .iter()
        .position(|r| !r["departure"].is_null())
        .expect("a departure warning");
    assert_eq!(report[first]["departure"], "right");
    let lead_s = num(&truth[crossing]["pts_s"]) - num(&report[first]["pts_s"]);
    eprintln!(
        "lane-change: warning at {:.2} s, edge crosses at {:.2} s ({lead_s:.2} s ahead)",
        num(&report[first]["pts_s"]),
        num(&truth[crossing]["pts_s"])
    );
    // Ahead of the crossing by at least a few frames, and not absurdly early (the lane change
    // starts at 2 s, the edge crosses at about 3.3 s).
    assert!((0.2..1.5).contains(&lead_s), "lead {lead_s} s");
    // The warning is on through the crossing itself.
    assert_eq!(report[crossing]["departure"], "right");
    assert!(
        report.iter().all(|r| r["departure"] != "left"),
        "no left warning while moving right"
    );

    // straight: weaving a little inside the lane, never near a line.
    let (report, _) = synthetic(dir.path(), "straight", 150);
    let trusted = report
        .iter()
        .filter(|r| r["status"] == "tracking" || r["status"] == "coasting")
        .count();
    assert!(
        trusted > 120,
        "the warning was active ({trusted} trusted frames)"
    );
    let warned: Vec<&Value> = report
        .iter()
        .filter(|r| !r["departure"].is_null())
        .collect();
    assert!(
        warned.is_empty(),
        "warnings on a straight: {:?}",
        warned[0]["frame"]
    );
}

#[test]
fn a_failed_run_leaves_no_csv_report_summary_or_plot() {
    let dir = tempfile::tempdir().unwrap();
    for plot in ["p.png", "p.svg"] {
        lanetrack()
            .env(lanetrack_video::hooks::FAULT_ENV, "track:30")
            .args(["run", "--no-video", "--quiet", "--report"])
            .arg(dir.path().join("r.csv"))
            .arg("--summary")
            .arg(dir.path().join("s.json"))
            .arg("--plot")
            .arg(dir.path().join(plot))
            .arg(sample_clip())
            .timeout(Duration::from_secs(300))
            .assert()
            .code(1)
            .stderr(contains("frame 30"));
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "files left behind: {left:?}");
    }
}
