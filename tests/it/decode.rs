//! The decoder's two ways out: FFmpeg's own picture read in place (`next_decoded`, what the
//! pipeline uses) and the packed copy (`next_frame`) must be the same frames at the same times,
//! and both the frames the ffmpeg CLI decodes.

use crate::common::*;
use lanetrack::frame::{Planes, Yuv420};
use lanetrack::video::{DecodedFrame, VideoReader};

/// Every row of `p` equals the packed frame's.
fn assert_same(p: &Planes<'_>, f: &Yuv420, what: &str) {
    assert_eq!((p.width(), p.height()), (f.width, f.height), "{what}: size");
    assert_eq!(p.color(), f.color, "{what}: colour");
    let (cw, ch) = (f.chroma_width(), f.chroma_height());
    for ((plane, stride), packed, w, h) in [
        (p.y(), &f.y, f.width, f.height),
        (p.u(), &f.u, cw, ch),
        (p.v(), &f.v, cw, ch),
    ] {
        for r in 0..h {
            assert_eq!(
                &plane[r * stride..r * stride + w],
                &packed[r * w..(r + 1) * w],
                "{what}: row {r}"
            );
        }
    }
}

/// The ffmpeg CLI's decoding of a 4:2:0 `path`, one packed frame per chunk.
fn cli_frames(path: &std::path::Path, dir: &std::path::Path) -> Vec<u8> {
    let raw = dir.join("raw.yuv");
    let (p, r) = (path.to_str().unwrap(), raw.to_str().unwrap());
    ffmpeg(&["-i", p, "-fps_mode", "passthrough", "-f", "rawvideo", r]);
    std::fs::read(&raw).unwrap()
}

/// Decode `path` both ways; returns the frame count and the widest luma padding seen. With
/// `cli`, the frames are also checked against the ffmpeg CLI's.
fn compare(path: &std::path::Path, cli: Option<&[u8]>) -> (usize, usize) {
    let mut copying = VideoReader::open(path).unwrap();
    let mut in_place = VideoReader::open(path).unwrap();
    let mut packed = Yuv420::new(0, 0, Default::default());
    let mut decoded = DecodedFrame::new();
    let (mut frames, mut padding) = (0, 0);
    loop {
        let a = copying.next_frame(&mut packed, &mut |_| {}).unwrap();
        let b = in_place.next_decoded(&mut decoded, &mut |_| {}).unwrap();
        assert_eq!(a, b, "{}: frame {frames} time", path.display());
        if a.is_none() {
            break;
        }
        let p = decoded.planes().expect("a decoded picture");
        let what = format!("{} frame {frames}", path.display());
        assert_same(&p, &packed, &what);
        if let Some(raw) = cli {
            let n = packed.y.len() + 2 * packed.u.len();
            let want = raw
                .chunks_exact(n)
                .nth(frames)
                .expect("as many frames as the CLI");
            assert!(
                want == [&packed.y[..], &packed.u, &packed.v].concat(),
                "{what} vs CLI"
            );
        }
        padding = padding.max(p.y().1 - p.width());
        frames += 1;
    }
    decoded.release();
    assert!(
        decoded.planes().is_none(),
        "released frames hold no picture"
    );
    (frames, padding)
}

#[test]
fn decoding_in_place_gives_the_planes_the_copy_gives() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The sample as it is (4:2:0, 1280 wide: FFmpeg's rows need no padding).
    let sample = sample_clip();
    assert_eq!(compare(&sample, Some(&cli_frames(&sample, d))).0, 125);
    let one_s = ["-t", "1", "-an", "-c:v", "libx264", "-preset", "ultrafast"];
    // 998 wide: FFmpeg pads the rows, the in-place view must skip the padding.
    let padded = from_sample(
        d,
        "padded.mp4",
        &[&["-vf", "scale=998:562"], &one_s[..]].concat(),
    );
    let (frames, padding) = compare(&padded, Some(&cli_frames(&padded, d)));
    assert_eq!(frames, 25);
    assert!(padding > 0, "expected padded rows at 998 px");
    // 4:4:4: converted to 4:2:0 by the reader, the same way on both paths.
    let yuv444 = from_sample(
        d,
        "yuv444.mp4",
        &[&["-pix_fmt", "yuv444p"], &one_s[..]].concat(),
    );
    assert_eq!(compare(&yuv444, None).0, 25);
}

/// A clip with B-frames and a single keyframe (x264's defaults, as the bench's larger clips):
/// the automatic view's sampler reads it through instead of seeking.
fn b_frame_clip(dir: &std::path::Path) -> std::path::PathBuf {
    from_sample(
        dir,
        "bframes.mp4",
        &[
            "-an", "-c:v", "libx264", "-preset", "veryfast", "-g", "1000",
        ],
    )
}

#[test]
fn decoding_only_wanted_frames_gives_them_as_a_full_decode_does() {
    let dir = tempfile::tempdir().unwrap();
    let clip = b_frame_clip(dir.path());
    let mut full = VideoReader::open_with_threads(&clip, 2).unwrap();
    let mut packed = Yuv420::new(0, 0, Default::default());
    let mut all = std::collections::BTreeMap::new();
    while let Some(t) = full.next_frame(&mut packed, &mut |_| {}).unwrap() {
        all.insert(t.pts, packed.clone());
    }
    assert_eq!(all.len(), 125);
    // Every fifth frame wanted, as the sampler asks for on a 25 fps clip; frame threads too.
    let wanted = |t: Option<f64>| t.is_none_or(|t| ((t * 25.0).round() as i64) % 5 == 0);
    let mut sparse = VideoReader::open_with_threads(&clip, 2).unwrap();
    sparse.decode_only(Some(Box::new(wanted)));
    let mut decoded = DecodedFrame::new();
    let mut got = Vec::new();
    while let Some(t) = sparse.next_decoded(&mut decoded, &mut |_| {}).unwrap() {
        let p = decoded.planes().expect("a decoded picture");
        let want = all.get(&t.pts).expect("a frame a full decode also gives");
        assert_same(&p, want, &format!("frame at {} s", t.pts_s));
        got.push(t.pts_s);
    }
    for k in 0..25 {
        let t = k as f64 * 0.2;
        assert!(
            got.iter().any(|g| (g - t).abs() < 0.01),
            "the wanted frame at {t} s was not decoded"
        );
    }
    // The non-reference frames in between were skipped (x264 veryfast: about half of them).
    assert!(got.len() < 100, "{} of 125 frames decoded", got.len());
    assert!(sparse.damage().is_empty(), "{:?}", sparse.damage());
}

#[test]
fn the_index_gives_the_keyframes() {
    let dir = tempfile::tempdir().unwrap();
    let sample = VideoReader::open(&sample_clip()).unwrap();
    assert_eq!(sample.indexed_keyframes(), Some(5));
    let one = VideoReader::open(&b_frame_clip(dir.path())).unwrap();
    assert_eq!(one.indexed_keyframes(), Some(1));
    // MPEG-TS has no index: only reading it would tell.
    let ts = from_sample(
        dir.path(),
        "sample.ts",
        &["-t", "1", "-an", "-c:v", "copy", "-f", "mpegts"],
    );
    assert_eq!(VideoReader::open(&ts).unwrap().indexed_keyframes(), None);
}

#[test]
fn a_clip_read_through_is_sampled_every_fifth_of_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let clip = b_frame_clip(dir.path());
    let plan = lanetrack::view::SamplePlan::default();
    let sampled = lanetrack::view::sample_video(&clip, &plan, None, None).unwrap();
    assert!(!sampled.spread, "one keyframe: read through");
    let times: Vec<f64> = sampled.samples.iter().map(|s| s.pts_s).collect();
    let grid: Vec<f64> = (0..24).map(|k| k as f64 * 0.2).collect();
    assert_eq!(times.len(), grid.len(), "{times:?}");
    for (t, g) in times.iter().zip(&grid) {
        assert!((t - g).abs() < 0.01, "sampled at {times:?}");
    }
}

/// A keyframe a second: x264's B-frames, as an encoder set for seeking (dashcams) gives them.
fn keyframe_a_second_clip(dir: &std::path::Path) -> std::path::PathBuf {
    from_sample(
        dir,
        "gop25.mp4",
        &[
            "-an",
            "-c:v",
            "libx264",
            "-preset",
            "veryfast",
            "-g",
            "25",
            "-keyint_min",
            "25",
            "-sc_threshold",
            "0",
        ],
    )
}

#[test]
fn skipping_to_a_keyframe_then_decodes_the_frames_after_it() {
    let dir = tempfile::tempdir().unwrap();
    let clip = keyframe_a_second_clip(dir.path());
    let mut r = VideoReader::open_with_threads(&clip, 1).unwrap();
    let mut f = DecodedFrame::new();
    let first = r.next_decoded(&mut f, &mut |_| {}).unwrap().unwrap();
    assert!(first.pts_s.abs() < 0.01, "{first:?}");
    r.skip_to_keyframe_after(first.pts_s + 0.02);
    // The next keyframe, then the frames that follow it, one after another: a decoder that
    // reorders frames (these B-frames) must not have lost them while it waited to give the
    // keyframe.
    let times: Vec<f64> = (0..6)
        .map(|_| r.next_decoded(&mut f, &mut |_| {}).unwrap().unwrap().pts_s)
        .collect();
    for (k, t) in times.iter().enumerate() {
        assert!((t - (1.0 + 0.04 * k as f64)).abs() < 0.005, "{times:?}");
    }
}

#[test]
fn a_clip_with_a_keyframe_a_second_is_sampled_from_each_keyframe_on() {
    let dir = tempfile::tempdir().unwrap();
    let clip = keyframe_a_second_clip(dir.path());
    let plan = lanetrack::view::SamplePlan::default();
    let sampled = lanetrack::view::sample_video(&clip, &plan, None, None).unwrap();
    assert!(sampled.spread, "five keyframes: spread over the clip");
    let times: Vec<f64> = sampled.samples.iter().map(|s| s.pts_s).collect();
    // Five landings (one per keyframe, none taken twice), each giving five frames three apart.
    let want: Vec<f64> = (0..5)
        .flat_map(|k| (0..5).map(move |i| k as f64 + 0.12 * i as f64))
        .collect();
    assert_eq!(times.len(), want.len(), "sampled at {times:?}");
    for (t, w) in times.iter().zip(&want) {
        assert!((t - w).abs() < 0.005, "sampled at {times:?}");
    }
    // The landings and, between the frames taken, only the frames they are predicted from:
    // decoding every frame from each keyframe to its last frame taken would be 5 x 13; x264's
    // non-reference B-frames need no decoding.
    assert!(sampled.decoded <= 50, "{} frames decoded", sampled.decoded);
}
