//! Issue 35: chapters and the timecode were dropped from the output (the recording time and the
//! language tags already carried over: `carried.rs`). Inputs made with ffmpeg from the sample;
//! the output read back with ffprobe.

use std::path::Path;
use std::process::Command;

use crate::common::*;

/// (start s, end s, title) of every chapter of `path`.
fn chapters(path: &Path) -> Vec<(f64, f64, String)> {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-show_chapters", "-of", "json"])
        .arg(path)
        .output()
        .expect("ffprobe");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("ffprobe JSON");
    v["chapters"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|c| {
                    (
                        num(&c["start_time"]),
                        num(&c["end_time"]),
                        c["tags"]["title"].as_str().unwrap_or("").to_string(),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn chapters_and_timecode_were_dropped() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let meta = d.join("chapters.txt");
    std::fs::write(
        &meta,
        ";FFMETADATA1\n[CHAPTER]\nTIMEBASE=1/1000\nSTART=0\nEND=2000\ntitle=Parking\n\
         [CHAPTER]\nTIMEBASE=1/1000\nSTART=2000\nEND=5000\ntitle=Highway\n",
    )
    .unwrap();
    let want = vec![
        (0.0, 2.0, "Parking".to_string()),
        (2.0, 5.0, "Highway".to_string()),
    ];
    // A dashcam's MOV with a timecode track, and an MKV (chapters only: it has no timecode).
    for (name, timecode) in [("in.mov", true), ("in.mkv", false)] {
        let mut args = vec![
            "-i",
            meta.to_str().unwrap(),
            "-map",
            "0",
            "-map_chapters",
            "1",
            "-c",
            "copy",
        ];
        if timecode {
            args.extend(["-timecode", "01:02:03:04"]);
        }
        // from_sample puts the sample first: the metadata file is input 1.
        let input = from_sample(d, name, &args);
        assert_eq!(chapters(&input), want, "the test input has its chapters");
        let out = d.join(format!("{name}.mp4"));
        run_cmd(&input, &out, &["--warp", "config"]).success();
        assert_eq!(chapters(&out), want, "{name}");
        if timecode {
            let p = probe(&out);
            let v = stream(&p, "video").unwrap();
            assert_eq!(v["tags"]["timecode"], "01:02:03:04", "{name}: {v}");
        }
    }
}
