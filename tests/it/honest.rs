//! Issue 17: never confidently wrong. Pictures with no road give no lane and no warning; on
//! real footage the lane shown green is backed by recent accepted measurements, warnings stay
//! off while the car keeps its lane, and the filtered offset is smooth. Full-length footage lives
//! in ../shared/data; those tests skip, saying so, without it.

use std::path::Path;

use lanetrack::report::FrameRecord;
use lanetrack::track::TrackStatus;
use lanetrack::{Pipeline, RunSummary, WarpMode};

use crate::common::{ffmpeg, shared_data};

fn run(input: &Path, warp: Option<WarpMode>) -> (Vec<FrameRecord>, RunSummary) {
    let mut recs = Vec::new();
    let mut p = Pipeline::new(input).threads(2);
    if let Some(w) = warp {
        p = p.warp_mode(w);
    }
    let done = p.on_frame(|r| recs.push(r.clone())).run().unwrap();
    (recs, done)
}

fn shown(r: &FrameRecord) -> bool {
    r.status.is_some_and(TrackStatus::shows_lane)
}

fn green(r: &FrameRecord) -> bool {
    r.status == Some(TrackStatus::Tracking)
}

/// Frames with a departure warning that starts there (a warning held over frames counts once).
fn warnings(recs: &[FrameRecord]) -> usize {
    recs.windows(2)
        .filter(|w| w[1].departure.is_some() && w[0].departure != w[1].departure)
        .count()
        + usize::from(recs.first().is_some_and(|r| r.departure.is_some()))
}

/// A clip made by the ffmpeg CLI from a lavfi source graph.
fn lavfi_clip(dir: &Path, name: &str, graph: &str) -> std::path::PathBuf {
    let out = dir.join(name);
    ffmpeg(&[
        "-f",
        "lavfi",
        "-i",
        graph,
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        "-pix_fmt",
        "yuv420p",
        out.to_str().unwrap(),
    ]);
    out
}

/// No road at all: pure grey noise and all-black frames (the issue's own commands) show no
/// lane, raise no warning, and the summary says that no lane was found.
#[test]
fn noise_and_black_frames_show_no_lane_and_say_so() {
    let dir = tempfile::tempdir().unwrap();
    for (name, graph) in [
        (
            "noise.mp4",
            "color=c=gray:s=1280x720:r=25:d=3,noise=alls=60:allf=t",
        ),
        ("black.mp4", "color=c=black:s=1280x720:r=25:d=3"),
    ] {
        let clip = lavfi_clip(dir.path(), name, graph);
        let (recs, done) = run(&clip, None);
        assert_eq!(recs.len(), 75, "{name}");
        let shown_frames = recs.iter().filter(|r| shown(r)).count();
        assert!(
            shown_frames as f64 <= 0.02 * recs.len() as f64,
            "{name}: a lane shown on {shown_frames} of {} frames",
            recs.len()
        );
        assert_eq!(warnings(&recs), 0, "{name}: a departure warning");
        let lane = done.summary.lane.as_ref().expect("lane summary");
        assert!(!lane.lane_found, "{name}: the summary claims a lane");
        assert!(
            lane.one_line().contains("no lane found"),
            "{name}: {}",
            lane.one_line()
        );
    }
}

/// The winding road: the car never leaves its lane, so at most one warning; the lane drawn is
/// not thrown across the road (|offset| > 1 m on at most 2 % of the frames that show one).
#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn winding_road_keeps_warnings_off_and_the_offset_near_the_ego_lane() {
    let Some(input) = shared_data(
        "harder_challenge_video_first9.6s.mp4",
        "winding_road_keeps_warnings_off_and_the_offset_near_the_ego_lane",
    ) else {
        return;
    };
    let (recs, _) = run(&input, None);
    let w = warnings(&recs);
    assert!(w <= 1, "{w} departure warnings");
    let far = recs
        .iter()
        .filter(|r| shown(r) && r.offset_m.is_some_and(|o| o.abs() > 1.0))
        .count();
    assert!(
        far as f64 <= 0.02 * recs.len() as f64,
        "{far} of {} frames show |offset| > 1 m",
        recs.len()
    );
}

/// Green only on a recent accepted measurement: with the built-in view (not made for this
/// mount), the frames shown green are at most the detected ones plus 0.5 s of coasting after
/// each, and every green frame had a measurement accepted within 0.5 s.
#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn green_needs_an_accepted_measurement_within_half_a_second() {
    let Some(input) = shared_data(
        "challenge_video_first6s.mp4",
        "green_needs_an_accepted_measurement_within_half_a_second",
    ) else {
        return;
    };
    let (recs, _) = run(&input, Some(WarpMode::Config));
    let mut allowed = 0usize;
    let mut last_detected: Option<f64> = None;
    for r in &recs {
        if r.detected {
            last_detected = Some(r.pts_s);
        }
        if last_detected.is_some_and(|t| r.pts_s - t <= 0.5 + 1e-6) {
            allowed += 1;
        }
        if green(r) {
            let since = r
                .since_accepted_s
                .expect("green without any accepted measurement");
            assert!(
                since <= 0.5 + 1e-6,
                "green {since:.2} s after the last accepted one"
            );
        }
    }
    let greens = recs.iter().filter(|r| green(r)).count();
    assert!(
        greens <= allowed,
        "{greens} frames green, {allowed} detected or within 0.5 s after"
    );
    assert_eq!(warnings(&recs), 0);
}

/// The highway: the filtered offset moves less than half a centimetre from frame to frame
/// (median), the lane is never lost and nearly every frame is detected.
#[test]
#[cfg_attr(
    not(shared_data),
    ignore = "needs ../shared/data, the footage that is not in the repo"
)]
fn highway_offset_is_smooth_and_never_lost() {
    let Some(input) = shared_data(
        "project_video.mp4",
        "highway_offset_is_smooth_and_never_lost",
    ) else {
        return;
    };
    let (recs, _) = run(&input, None);
    let detected = recs.iter().filter(|r| r.detected).count() as f64 / recs.len() as f64;
    assert!(detected >= 0.98, "detected {detected:.3}");
    assert!(recs.iter().all(|r| r.status != Some(TrackStatus::Lost)));
    let offsets: Vec<f64> = recs.iter().filter_map(|r| r.offset_m).collect();
    let mut steps: Vec<f64> = offsets.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    steps.sort_by(f64::total_cmp);
    let median = steps[steps.len() / 2];
    assert!(median < 0.005, "median offset step {median:.4} m");
}
