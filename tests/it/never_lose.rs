//! Issue 35: mishaps that lost a user's data. Outputs that were inputs, live inputs that stall,
//! signals that deleted the recording, `--skip-existing` fooled by a reused file name, and
//! manifests read against the wrong folder. Each test is named after the mishap it pins.

use std::path::Path;
use std::process::Command;

use crate::common::*;

fn bin() -> Command {
    Command::new(assert_cmd::cargo::cargo_bin("lanetrack"))
}

#[test]
fn side_outputs_naming_an_input_overwrote_it_with_exit_0() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = d.join("in.mp4");
    std::fs::copy(sample_clip(), &input).unwrap();
    let camera = d.join("cam.toml");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/udacity_camera.toml"),
        &camera,
    )
    .unwrap();
    let config = d.join("my.toml");
    std::fs::write(&config, "# settings\n").unwrap();
    std::fs::hard_link(&input, d.join("hard.jsonl")).unwrap();
    std::os::unix::fs::symlink(&camera, d.join("soft.png")).unwrap();
    let manifest = d.join("list.txt");
    std::fs::write(&manifest, format!("{}\n", input.display())).unwrap();
    let before = |p: &Path| std::fs::read(p).unwrap();
    let (video, cam, cfg, list) = (
        before(&input),
        before(&camera),
        before(&config),
        before(&manifest),
    );
    let cases: Vec<(Vec<&str>, &str, &str)> = vec![
        (
            vec!["in.mp4", "-o", "out.mp4", "--summary", "in.mp4"],
            "--summary in.mp4",
            "in.mp4",
        ),
        (
            vec![
                "in.mp4",
                "-o",
                "out.mp4",
                "--camera",
                "cam.toml",
                "--summary",
                "cam.toml",
            ],
            "--summary cam.toml",
            "--camera cam.toml",
        ),
        (
            vec![
                "in.mp4",
                "-o",
                "out.mp4",
                "--summary",
                "my.toml",
                "--config",
                "my.toml",
            ],
            "--summary my.toml",
            "--config my.toml",
        ),
        (
            vec![
                "in.mp4",
                "-o",
                "out.mp4",
                "--config",
                "./my.toml",
                "--save-warp",
                "my.toml",
            ],
            "--save-warp my.toml",
            "my.toml",
        ),
        // A hard link and a symlink are the file they lead to.
        (
            vec!["in.mp4", "-o", "out.mp4", "--report", "hard.jsonl"],
            "hard.jsonl",
            "in.mp4",
        ),
        (
            vec![
                "in.mp4", "-o", "out.mp4", "--camera", "cam.toml", "--plot", "soft.png",
            ],
            "soft.png",
            "cam.toml",
        ),
        // A batch: its summary over its manifest.
        (
            vec![
                "--inputs-from",
                "list.txt",
                "-o",
                "out",
                "--batch-summary",
                "list.txt",
            ],
            "--batch-summary list.txt",
            "list.txt",
        ),
    ];
    for (args, out, input_named) in cases {
        let o = bin()
            .arg("run")
            .args(&args)
            .current_dir(d)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(out) && stderr.contains(input_named),
            "{args:?}: names both: {stderr}"
        );
        assert!(
            !d.join("out.mp4").exists() && !d.join("out").exists(),
            "{args:?}"
        );
    }
    assert!(before(&input) == video && before(&camera) == cam);
    assert!(before(&config) == cfg && before(&manifest) == list);
}
