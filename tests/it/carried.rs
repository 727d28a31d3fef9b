//! Issue 35: what the output carries over from the input, checked on files made with ffmpeg
//! from the sample: the stream processed (as `av_find_best_stream` picks it), the pixels' shape
//! (SAR, so anamorphic video is not squeezed), the recording time and the language tags.

use std::path::Path;

use crate::common::*;

fn summary_of(input: &Path, dir: &Path) -> serde_json::Value {
    let summary = dir.join("s.json");
    run_cmd(
        input,
        &dir.join("o.mp4"),
        &[
            "--no-video",
            "--warp",
            "config",
            "--summary",
            summary.to_str().unwrap(),
        ],
    )
    .success();
    serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap()
}

#[test]
fn an_unflagged_one_frame_cover_track_was_processed_instead_of_the_video() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let still = d.join("still.png");
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        "testsrc=size=1920x1080:rate=1",
        "-frames:v",
        "1",
        still.to_str().unwrap(),
    ]);
    let s = sample_clip();
    let cover = d.join("cover.mp4");
    // A 1920x1080 still first (not flagged as a cover picture), the 640x360 video second and
    // the file's default video track.
    ffmpeg(&[
        "-loop",
        "1",
        "-framerate",
        "25",
        "-t",
        "0.04",
        "-i",
        still.to_str().unwrap(),
        "-i",
        s.to_str().unwrap(),
        "-t",
        "2",
        "-filter_complex",
        "[1:v]scale=640:360[v]",
        "-map",
        "0:v",
        "-map",
        "[v]",
        "-map",
        "1:a",
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        "-pix_fmt",
        "yuv420p",
        "-c:a",
        "copy",
        "-disposition:v:0",
        "0",
        "-disposition:v:1",
        "default",
        cover.to_str().unwrap(),
    ]);
    let p = probe(&cover);
    assert_eq!(
        p["streams"][0]["width"], 1920,
        "the test file's still comes first"
    );
    let sum = summary_of(&cover, d);
    assert_eq!(sum["video_stream"], "stream 1: h264 640x360", "{sum}");
    assert_eq!(sum["frames"], 50, "{sum}");
}

#[test]
fn anamorphic_video_was_squeezed_and_recording_time_and_languages_dropped() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = from_sample(
        d,
        "anamorphic.mp4",
        &[
            "-t",
            "1",
            "-vf",
            "scale=1440:1080,setsar=4/3",
            "-c:v",
            "libx264",
            "-preset",
            "ultrafast",
            "-c:a",
            "copy",
            "-metadata",
            "creation_time=2026-12-01T08:30:00.000000Z",
            "-metadata:s:a:0",
            "language=fra",
            "-metadata:s:v:0",
            "language=deu",
        ],
    );
    let ip = probe(&input);
    assert_eq!(stream(&ip, "video").unwrap()["sample_aspect_ratio"], "4:3");
    let out = d.join("out.mp4");
    run_cmd(&input, &out, &["--warp", "config"]).success();
    let p = probe(&out);
    let v = stream(&p, "video").unwrap();
    assert_eq!(v["sample_aspect_ratio"], "4:3", "{v}");
    assert_eq!(v["display_aspect_ratio"], "16:9", "{v}");
    assert_eq!(v["tags"]["language"], "deu", "{v}");
    let a = stream(&p, "audio").unwrap();
    assert_eq!(a["tags"]["language"], "fra", "{a}");
    assert_eq!(
        p["format"]["tags"]["creation_time"], "2026-12-01T08:30:00.000000Z",
        "{}",
        p["format"]
    );
}

#[test]
fn joined_mpegts_segments_failed_with_non_monotonic_dts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let seg = from_sample(d, "seg.ts", &["-c", "copy", "-f", "mpegts"]);
    // `cat seg.ts seg.ts > joined.ts`: the second copy's timestamps start again.
    let bytes = std::fs::read(&seg).unwrap();
    let joined = d.join("joined.ts");
    std::fs::write(&joined, [bytes.as_slice(), bytes.as_slice()].concat()).unwrap();
    let out = d.join("out.mp4");
    let a = run_cmd(&joined, &out, &["--warp", "config"]).success();
    let stderr = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(
        stderr.contains("timestamps jump back by 5.000 s"),
        "{stderr}"
    );
    assert!(decode_errors(&out).is_empty());
    // One continuous output with every frame: 250 frames a frame step apart.
    let t = frame_times(&out);
    assert_eq!(t.len(), 250, "{stderr}");
    for w in t.windows(2) {
        assert!(
            (w[1] - w[0] - 0.04).abs() < 0.002,
            "gap {:.3} s at {:.3} s",
            w[1] - w[0],
            w[0]
        );
    }
    // The audio goes on with it (both copies' audio, in sync within a packet).
    let p = probe(&out);
    let (v, au) = (stream(&p, "video").unwrap(), stream(&p, "audio").unwrap());
    let (vd, ad) = (num(&v["duration"]), num(&au["duration"]));
    assert!(
        (vd - 10.0).abs() < 0.05 && (ad - vd).abs() < 0.1,
        "video {vd} s, audio {ad} s"
    );
}
