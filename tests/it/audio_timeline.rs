//! Issue 35: the output's audio keeps the input's timeline. Audio that MP4 cannot carry (PCM,
//! ADPCM, FLAC) is encoded again as AAC; its sounds must stay at their times across holes and
//! from the start, and the audio must end with the last video frame however the run ends.
//! The inputs are made with ffmpeg: a quiet 200 Hz hum with loud 1 kHz beeps at 2, 5 and 7 s,
//! so a beep's onset is unmistakable and a hole (no samples at all) is told from silence.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common::*;

/// Sample rate the outputs are decoded at for the checks.
const RATE: usize = 48_000;
/// Where the beeps start (seconds).
const BEEPS_S: [f64; 3] = [2.0, 5.0, 7.0];
/// The hole cut out of the inputs that have one (seconds).
const HOLE_S: (f64, f64) = (3.0, 4.0);
/// How far a beep may land from its time.
const TOLERANCE_S: f64 = 0.020;

/// 8 s of the hum with the beeps (commas escaped for the filter graph).
const BEEPS_EXPR: &str = "aevalsrc=0.05*sin(2*PI*200*t)+0.5*sin(2*PI*1000*t)*\
    (between(t\\,2\\,2.1)+between(t\\,5\\,5.1)+between(t\\,7\\,7.1)):s=48000:d=8";

/// `dir/name`: 8 s of a small test picture with the beeps as `audio_codec`; with `hole`, the
/// samples of [`HOLE_S`] are removed (the timestamps after it are kept, as a recorder that
/// paused its audio writes them).
fn beeps_input(dir: &Path, name: &str, video_codec: &str, audio_codec: &str, hole: bool) -> String {
    let out = dir.join(name);
    let mut args = vec![
        "-f",
        "lavfi",
        "-i",
        "testsrc2=size=320x240:rate=25:duration=8",
        "-f",
        "lavfi",
        "-i",
        BEEPS_EXPR,
    ];
    if hole {
        args.extend(["-af", "aselect=not(between(t\\,3\\,4))"]);
    }
    args.extend(["-c:v", video_codec, "-c:a", audio_codec]);
    if video_codec == "libx264" {
        args.extend(["-preset", "ultrafast"]);
    }
    args.push(out.to_str().unwrap());
    ffmpeg(&args);
    out.to_str().unwrap().to_string()
}

/// The first audio stream of `path` as mono samples at [`RATE`], placed by their timestamps
/// (`aresample=async=1` fills a gap between packets with silence, as a player waits through
/// it), or as the decoder hands them out one after the other (`timed` false).
fn decoded_audio(path: &Path, timed: bool) -> Vec<f32> {
    let mut cmd = Command::new("ffmpeg");
    cmd.args(["-v", "error", "-nostdin", "-i"])
        .arg(path)
        .args(["-map", "0:a:0"]);
    if timed {
        cmd.args(["-af", "aresample=async=1:first_pts=0"]);
    }
    let out = cmd
        .args(["-ac", "1", "-ar", &RATE.to_string(), "-f", "s16le", "-"])
        .stderr(Stdio::piped())
        .output()
        .expect("ffmpeg");
    assert!(
        out.status.success(),
        "decode {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
        .chunks_exact(2)
        .map(|b| f32::from(i16::from_le_bytes([b[0], b[1]])) / 32768.0)
        .collect()
}

/// Loudest sample of each millisecond.
fn envelope_ms(samples: &[f32]) -> Vec<f32> {
    samples
        .chunks(RATE / 1000)
        .map(|c| c.iter().fold(0.0f32, |m, s| m.max(s.abs())))
        .collect()
}

/// Times (seconds) where a beep starts: the envelope rises above a quarter of full scale (the
/// hum stays at 0.05, a beep reaches 0.5) after at least 100 ms below it.
fn beep_onsets(envelope: &[f32]) -> Vec<f64> {
    let mut onsets = Vec::new();
    let mut quiet_ms = usize::MAX;
    for (ms, &e) in envelope.iter().enumerate() {
        if e > 0.25 {
            if quiet_ms >= 100 {
                onsets.push(ms as f64 / 1000.0);
            }
            quiet_ms = 0;
        } else {
            quiet_ms = quiet_ms.saturating_add(1);
        }
    }
    onsets
}

/// The loudest millisecond between `from` and `to` seconds.
fn loudest(envelope: &[f32], (from, to): (f64, f64)) -> f32 {
    let ms = |s: f64| ((s * 1000.0) as usize).min(envelope.len());
    envelope[ms(from)..ms(to)]
        .iter()
        .fold(0.0, |m, &e| m.max(e))
}

#[test]
fn re_encoded_audio_drifted_after_a_hole_and_lost_its_start() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // (input, video codec, audio codec, hole, copied into MP4 unchanged)
    let cases = [
        ("pcm_hole.mkv", "libx264", "pcm_s16le", true, false),
        ("flac_hole.mkv", "libx264", "flac", true, false),
        // 64 samples a packet: 750 packets a second, the densest audio dashcams write.
        ("ima4.mov", "libx264", "adpcm_ima_qt", false, false),
        ("ms.avi", "mpeg4", "adpcm_ms", false, false),
        ("pcm.mov", "libx264", "pcm_s16le", false, false),
        ("opus_hole.mkv", "libx264", "libopus", true, true),
    ];
    let mut failures = Vec::new();
    for (name, vcodec, acodec, hole, copied) in cases {
        let input = beeps_input(d, name, vcodec, acodec, hole);
        let out = d.join(format!("{name}.mp4"));
        run_cmd(Path::new(&input), &out, &["--warp", "config"]).success();
        let env = envelope_ms(&decoded_audio(&out, true));
        let onsets = beep_onsets(&env);
        let off: Vec<String> = onsets
            .iter()
            .zip(BEEPS_S)
            .map(|(got, want)| format!("{:+.3}", got - want))
            .collect();
        let placed = onsets.len() == BEEPS_S.len()
            && onsets
                .iter()
                .zip(BEEPS_S)
                .all(|(got, want)| (got - want).abs() <= TOLERANCE_S);
        if !placed {
            failures.push(format!("{name}: beeps at {onsets:?} (off by {off:?})"));
        }
        // The hum is there before the hole and after it, and nothing in it.
        let (hum_before, hum_after) = (loudest(&env, (1.0, 1.9)), loudest(&env, (4.2, 4.9)));
        if hum_before < 0.03 || hum_after < 0.03 {
            failures.push(format!(
                "{name}: hum missing ({hum_before:.3} before 2 s, {hum_after:.3} after 4 s)"
            ));
        }
        if hole {
            // 0.1 s in from each side: ffmpeg's FLAC encoder packs 96 ms a frame, so the
            // input's own last frame before the hole runs into it.
            let inside = loudest(&env, (HOLE_S.0 + 0.1, HOLE_S.1 - 0.1));
            if inside > 0.01 {
                failures.push(format!("{name}: the hole holds sound ({inside:.3})"));
            }
        }
        if !copied {
            // Encoded again, the hole is real silence, not a jump in the timestamps: decoded
            // without regard to them the sound is as long and as placed.
            let plain = envelope_ms(&decoded_audio(&out, false));
            let plain_onsets = beep_onsets(&plain);
            if plain_onsets.len() != onsets.len()
                || plain_onsets
                    .iter()
                    .zip(&onsets)
                    .any(|(a, b)| (a - b).abs() > 0.005)
            {
                failures.push(format!(
                    "{name}: untimed decode has beeps at {plain_onsets:?}, timed at {onsets:?}"
                ));
            }
        }
        eprintln!("{name}: beeps off by {off:?} s");
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Seconds of the first `kind` stream of `path`, as ffprobe gives it.
fn duration(path: &Path, kind: &str) -> f64 {
    num(&stream(&probe(path), kind).unwrap()["duration"])
}

/// The audio ends where the last frame does (its time plus one frame step), give or take one
/// packet: a copied packet is kept whole, and AAC's is 21 ms at 48 kHz, 23 ms at 44.1 kHz.
/// (ffprobe's video duration is no measure of this: the MP4's last frame is one tick long.)
fn assert_audio_ends_with_video(out: &Path, what: &str) {
    let t = frame_times(out);
    let [.., before, last] = t[..] else {
        panic!("{what}: {} frames", t.len());
    };
    let (v, a) = (last + (last - before), duration(out, "audio"));
    assert!(
        (a - v).abs() < 0.025,
        "{what}: video ends at {v:.3} s, audio at {a:.3} s"
    );
}

#[test]
fn audio_ran_a_second_past_the_last_frame_after_an_interrupt_or_an_early_end() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let s = sample_clip();
    let s = s.to_str().unwrap();
    // A file whose video stops at 3 s while its audio goes on to 5 s, as a dashcam file cut off
    // by power loss can hold: the audio copied (AAC) and encoded again (PCM).
    for (name, acodec) in [("cut.mp4", "copy"), ("cut.mov", "pcm_s16le")] {
        let input = d.join(name);
        ffmpeg(&[
            "-t",
            "3",
            "-i",
            s,
            "-i",
            s,
            "-map",
            "0:v",
            "-map",
            "1:a",
            "-c:v",
            "copy",
            "-c:a",
            acodec,
            input.to_str().unwrap(),
        ]);
        assert!(
            duration(&input, "audio") > 4.9,
            "the test input's audio runs on"
        );
        let out = d.join(format!("{name}.out.mp4"));
        run_cmd(&input, &out, &["--warp", "config"]).success();
        assert_audio_ends_with_video(&out, name);
    }
    // Ctrl-C in the middle of a 20 s file, PCM audio.
    let input = d.join("long.mov");
    ffmpeg(&[
        "-stream_loop",
        "3",
        "-i",
        s,
        "-c:v",
        "copy",
        "-c:a",
        "pcm_s16le",
        input.to_str().unwrap(),
    ]);
    let out = d.join("long.mp4");
    let child = Command::new(assert_cmd::cargo::cargo_bin("lanetrack"))
        .args(["run", "--warp", "config", "--quiet"])
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .arg("--report")
        .arg(d.join("long.jsonl"))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    assert!(wait_for_first_report_line(d, Duration::from_secs(120)));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    let frames = frame_times(&out).len();
    assert!(
        frames < 450,
        "interrupted before the end: {frames} frames of 500"
    );
    assert_audio_ends_with_video(&out, "interrupted");
}
