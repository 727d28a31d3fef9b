//! The benchmarks' stills with no set-up (`synth --tusimple`/`--culane`, `eval --tusimple`/
//! `--culane`): a set's one view on mounts nobody tuned for, CULane's F1 against a hand
//! computation, and predictions files that score back to the figures `eval` printed.

use crate::common;

use std::path::Path;

use serde_json::Value;

/// A distortion-free pinhole camera file of `w x h`, focal `f`.
fn pinhole(path: &Path, w: u32, h: u32, f: f64) {
    let text = format!(
        "version = 1\nfx = {f}\nfy = {f}\ncx = {}\ncy = {}\nk1 = 0.0\nk2 = 0.0\np1 = 0.0\n\
         p2 = 0.0\nk3 = 0.0\nimage_width = {w}\nimage_height = {h}\n",
        f64::from(w) / 2.0,
        f64::from(h) / 2.0
    );
    std::fs::write(path, text).unwrap();
}

/// `synth` stills of `gentle` in `mode` (`--tusimple` or `--culane`) at `dir` through a
/// pinhole `(w, h, f)` at `(height, pitch, yaw)`: 10 stills half a second apart.
fn synth_stills(dir: &Path, mode: &str, cam: (u32, u32, f64), mount: (f64, f64, f64)) {
    let cam_path = dir.with_extension("cam.toml");
    pinhole(&cam_path, cam.0, cam.1, cam.2);
    common::lanetrack()
        .args(["synth", mode])
        .arg(dir)
        .args([
            "--scenario",
            "gentle",
            "--frames",
            "10",
            "--fps",
            "2",
            "--camera",
        ])
        .arg(&cam_path)
        .args(["--camera-height", &mount.0.to_string()])
        .args(["--camera-pitch", &mount.1.to_string()])
        .args(["--camera-yaw", &mount.2.to_string()])
        .assert()
        .success();
}

/// `eval` with `args` and no camera or config; the JSON summary and what it printed.
fn eval(args: &[&std::ffi::OsStr], json: &Path) -> (Value, String) {
    let out = common::lanetrack()
        .arg("eval")
        .args(args)
        .arg("--json")
        .arg(json)
        .assert()
        .success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).to_string();
    let v = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    (v, stdout)
}

/// Three mounts spread over the automatic-view grid (`scripts/stills_mounts.sh` scores all 72):
/// each size, each focal length, both heights, pitches and yaws. No camera, no config: the
/// set's view is estimated from its pictures together, and it scores as the exact view would.
#[test]
fn a_labelled_set_is_one_camera_on_mounts_nobody_tuned_for() {
    let tmp = tempfile::tempdir().unwrap();
    let mounts = [
        ((960, 540, 800.0), (1.1, 0.0, -0.03)),
        ((1280, 720, 1200.0), (1.8, 0.0, 0.03)),
        ((1920, 1080, 1600.0), (1.1, 0.0, 0.03)),
    ];
    for (i, (cam, mount)) in mounts.into_iter().enumerate() {
        let ts = tmp.path().join(format!("t{i}"));
        synth_stills(&ts, "--tusimple", cam, mount);
        let labels = ts.join("label_data.json");
        let (s, stdout) = eval(
            &[
                "--tusimple".as_ref(),
                labels.as_os_str(),
                "--images".as_ref(),
                ts.as_os_str(),
            ],
            &tmp.path().join("t.json"),
        );
        assert!(
            stdout.contains("view of the set: one for its 10 pictures"),
            "{stdout}"
        );
        let (acc, fp) = (
            s["tusimple"]["accuracy"].as_f64().unwrap(),
            s["tusimple"]["fp"].as_f64().unwrap(),
        );
        assert!(
            acc >= 0.95 && fp <= 0.05,
            "{cam:?} {mount:?}: accuracy {acc}, FP {fp}"
        );
        // The built-in Udacity view was made for another camera: without the set's view the
        // pictures are not measured at all.
        let (c, _) = eval(
            &[
                "--tusimple".as_ref(),
                labels.as_os_str(),
                "--images".as_ref(),
                ts.as_os_str(),
                "--view".as_ref(),
                "config".as_ref(),
            ],
            &tmp.path().join("c.json"),
        );
        assert!(
            c["tusimple"]["accuracy"].as_f64().unwrap() < acc - 0.5,
            "{c}"
        );

        let cs = tmp.path().join(format!("c{i}"));
        synth_stills(&cs, "--culane", cam, mount);
        let list = cs.join("list/test.txt");
        let (s, stdout) = eval(
            &[
                "--culane".as_ref(),
                list.as_os_str(),
                "--images".as_ref(),
                cs.as_os_str(),
            ],
            &tmp.path().join("c.json"),
        );
        assert!(stdout.contains("one per folder"), "{stdout}");
        let f1 = s["culane"]["f1"].as_f64().unwrap();
        assert!(f1 >= 0.95, "{cam:?} {mount:?}: CULane F1 {f1}");
    }
}

/// Each picture's own view stays available, and says so; on these stills it finds less than
/// the set's (one picture shows no bonnet and no dash period).
#[test]
fn a_per_picture_view_is_kept_on_request() {
    let tmp = tempfile::tempdir().unwrap();
    let ts = tmp.path().join("t");
    synth_stills(&ts, "--tusimple", (960, 540, 800.0), (1.1, 0.0, -0.03));
    let labels = ts.join("label_data.json");
    let (s, stdout) = eval(
        &[
            "--tusimple".as_ref(),
            labels.as_os_str(),
            "--images".as_ref(),
            ts.as_os_str(),
            "--view".as_ref(),
            "per-picture".as_ref(),
        ],
        &tmp.path().join("p.json"),
    );
    assert!(stdout.contains("each picture's own"), "{stdout}");
    assert_eq!(s["view"], "per-picture");
    assert_eq!(s["per_image"].as_array().unwrap().len(), 10);
    // Every miss has its reason in the per-picture table.
    for p in s["per_image"].as_array().unwrap() {
        assert!(p["detected"] == true || p["rejection"].is_string(), "{p}");
    }
}

/// The fixture's README works the figures out by hand: F1 0.5 over both pictures, and on the
/// list of `b` alone; `b` in both lists counts once in the whole.
#[test]
fn culane_f1_is_the_hand_computed_value_on_a_two_picture_fixture() {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/it/culane_two");
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    for name in ["a", "b"] {
        let dir = root.join("drive/clip");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(
            fixture.join(format!("drive/clip/{name}.lines.txt")),
            dir.join(format!("{name}.lines.txt")),
        )
        .unwrap();
        image::RgbImage::new(200, 100)
            .save(dir.join(format!("{name}.png")))
            .unwrap();
    }
    let (s, stdout) = eval(
        &[
            "--culane".as_ref(),
            fixture.join("list/test.txt").as_os_str(),
            "--culane".as_ref(),
            fixture.join("list/test_b.txt").as_os_str(),
            "--images".as_ref(),
            root.as_os_str(),
            "--score-predictions".as_ref(),
            fixture.join("predicted").as_os_str(),
        ],
        &root.join("s.json"),
    );
    let c = &s["culane"];
    assert_eq!(
        (&c["counts"]["tp"], &c["counts"]["fp"], &c["counts"]["fn"]),
        (&2.into(), &3.into(), &1.into()),
        "{s}"
    );
    assert!((c["precision"].as_f64().unwrap() - 0.4).abs() < 1e-12);
    assert!((c["recall"].as_f64().unwrap() - 2.0 / 3.0).abs() < 1e-12);
    assert!((c["f1"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    let b = &s["lists"][1]["culane"];
    assert_eq!(s["lists"][1]["images"], 1);
    assert!((b["precision"].as_f64().unwrap() - 1.0 / 3.0).abs() < 1e-12);
    assert!((b["f1"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    assert!(stdout.contains("F1 0.500"), "{stdout}");
}

/// `--predictions` in the benchmarks' own formats, scored back by `--score-predictions`, give
/// the figures `eval` printed.
#[test]
fn predictions_files_score_back_to_the_printed_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let ts = tmp.path().join("t");
    synth_stills(&ts, "--tusimple", (960, 540, 800.0), (1.8, 0.0, 0.03));
    let labels = ts.join("label_data.json");
    let preds = tmp.path().join("pred.json");
    let (s, _) = eval(
        &[
            "--tusimple".as_ref(),
            labels.as_os_str(),
            "--images".as_ref(),
            ts.as_os_str(),
            "--predictions".as_ref(),
            preds.as_os_str(),
        ],
        &tmp.path().join("s.json"),
    );
    for line in std::fs::read_to_string(&preds).unwrap().lines() {
        let p: Value = serde_json::from_str(line).unwrap();
        let rows = p["h_samples"].as_array().unwrap().len();
        for lane in p["lanes"].as_array().unwrap() {
            let xs = lane.as_array().unwrap();
            assert_eq!(xs.len(), rows, "one x per row");
            assert!(xs
                .iter()
                .all(|x| x.as_f64() == Some(-2.0) || x.as_f64() >= Some(0.0)));
        }
        assert!(
            p["run_time"].is_number(),
            "the official script needs run_time"
        );
    }
    let (back, _) = eval(
        &[
            "--tusimple".as_ref(),
            labels.as_os_str(),
            "--images".as_ref(),
            ts.as_os_str(),
            "--score-predictions".as_ref(),
            preds.as_os_str(),
        ],
        &tmp.path().join("b.json"),
    );
    assert_eq!(back["accuracy"], s["tusimple"]["accuracy"]);
    assert_eq!(back["counts"], s["tusimple"]["counts"]);
    assert!(s["tusimple"]["accuracy"].as_f64().unwrap() > 0.9, "{s}");

    let cs = tmp.path().join("c");
    synth_stills(&cs, "--culane", (960, 540, 800.0), (1.8, 0.0, 0.03));
    let list = cs.join("list/test.txt");
    let pred_dir = tmp.path().join("cpred");
    let (s, _) = eval(
        &[
            "--culane".as_ref(),
            list.as_os_str(),
            "--images".as_ref(),
            cs.as_os_str(),
            "--predictions".as_ref(),
            pred_dir.as_os_str(),
        ],
        &tmp.path().join("s.json"),
    );
    assert!(pred_dir
        .join("driver_synth/gentle/00000.lines.txt")
        .is_file());
    let (back, _) = eval(
        &[
            "--culane".as_ref(),
            list.as_os_str(),
            "--images".as_ref(),
            cs.as_os_str(),
            "--score-predictions".as_ref(),
            pred_dir.as_os_str(),
        ],
        &tmp.path().join("b.json"),
    );
    assert_eq!(back["culane"]["counts"], s["culane"]["counts"]);
}

/// A CULane label that cannot be read names its file and line, and nothing is written.
#[test]
fn bad_culane_labels_are_named_with_their_line() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    std::fs::create_dir_all(root.join("d")).unwrap();
    image::RgbImage::new(64, 32)
        .save(root.join("d/a.png"))
        .unwrap();
    std::fs::write(root.join("d/a.lines.txt"), "1 2 3 4\n5 6 7\n").unwrap();
    let list = root.join("list.txt");
    std::fs::write(&list, "/d/a.png\n").unwrap();
    let json = root.join("s.json");
    common::lanetrack()
        .args(["eval", "--culane"])
        .arg(&list)
        .arg("--images")
        .arg(root)
        .arg("--json")
        .arg(&json)
        .assert()
        .failure()
        .stderr(predicates::str::contains("a.lines.txt line 2"));
    assert!(!json.exists());
    std::fs::remove_file(root.join("d/a.lines.txt")).unwrap();
    common::lanetrack()
        .args(["eval", "--culane"])
        .arg(&list)
        .arg("--images")
        .arg(root)
        .assert()
        .failure()
        .stderr(predicates::str::contains("a.lines.txt"));
}
