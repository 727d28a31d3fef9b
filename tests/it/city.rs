//! City streets: a crosswalk's bars are not a lane's lines, and the lane ends at one.

use crate::common::*;

/// The shared downtown clip (footage rights unknown: never in the repo). By eye its car drives
/// onto a crosswalk at about frame 95, across the junction, and over the far side's crosswalk
/// until about frame 170; before the crosswalk check, the line search took bars at the two ends
/// of the view for the lane's lines and the track was shown across the junction.
#[test]
fn no_lane_is_shown_across_the_city_crosswalk() {
    let Some(clip) = shared_data(
        "../roads/seattlestreet_first17s.mp4",
        "city::no_lane_is_shown_across_the_city_crosswalk",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r.jsonl");
    lanetrack()
        .args([
            "run",
            clip.to_str().unwrap(),
            "--no-video",
            "--quiet",
            "--report",
        ])
        .arg(&report)
        .assert()
        .success();
    let records = read_jsonl(&report);
    let over: Vec<&serde_json::Value> = records[95..=170].iter().collect();
    let shown: Vec<u64> = over
        .iter()
        .filter(|r| matches!(r["status"].as_str(), Some("tracking" | "coasting")))
        .map(|r| r["frame"].as_u64().unwrap())
        .collect();
    assert!(
        shown.is_empty(),
        "a lane shown over the crosswalk on frames {shown:?}"
    );
    let named = over
        .iter()
        .filter(|r| {
            r["rejection"]
                .as_str()
                .is_some_and(|s| s.contains("crosswalk"))
        })
        .count();
    // The other frames fail other checks once the track has ended (no pair a lane wide).
    assert!(
        named >= over.len() / 4,
        "the crosswalk named on {named} of {} frames",
        over.len()
    );
}
