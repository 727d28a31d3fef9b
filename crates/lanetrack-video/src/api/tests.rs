//! The builder's checks made before anything is opened.

use super::*;

/// The builder's handle must be movable to a thread (the CLI runs several at once).
#[test]
fn pipeline_is_send() {
    fn send<T: Send>() {}
    send::<Pipeline<'static>>();
}

#[test]
fn bad_thread_count_is_refused_before_opening_anything() {
    let e = Pipeline::new("/nonexistent.mp4")
        .threads(0)
        .run()
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("invalid threads 0 (expected 1 <= x <= {MAX_THREADS})")
    );
}

#[test]
fn every_range_is_checked_when_the_run_is_planned() {
    let plan = |p: Pipeline<'static>| p.plan().err().map(|e| e.to_string());
    let input = || Pipeline::new("/nonexistent.mp4");
    assert_eq!(
        plan(input().cpu_limit(Some(0))).as_deref(),
        Some("invalid cpu_limit 0 (expected 1 <= x <= 256)")
    );
    assert_eq!(
        plan(input().fov_deg(10.0)).as_deref(),
        Some("invalid fov_deg 10 (expected 20 <= x <= 170)")
    );
    let forever = std::time::Duration::from_secs(100_000);
    assert_eq!(
        plan(input().read_timeout(Some(forever))).as_deref(),
        Some("invalid read_timeout 100000 (expected 0 < x <= 86400)")
    );
    // Nothing is opened while planning: a missing input is only found by executing.
    assert_eq!(plan(input().threads(2).fov_deg(90.0)), None);
}

#[test]
fn the_plan_decides_the_view_from_the_config() {
    let given = Config {
        warp_src_given: true,
        ..Config::default()
    };
    let planned = |p: Pipeline<'static>| p.plan().expect("plan");
    assert!(planned(Pipeline::new("x.mp4")).estimates_view());
    assert!(!planned(Pipeline::new("x.mp4").config(given.clone())).estimates_view());
    let forced = Pipeline::new("x.mp4")
        .config(given)
        .warp_mode(WarpMode::Auto);
    assert!(planned(forced).estimates_view());
    let hough = Pipeline::new("x.mp4").detector(Some(DetectorKind::Hough));
    assert!(!planned(hough).estimates_view());
}

#[test]
fn a_missing_config_file_fails_the_plan() {
    let e = Pipeline::new("x.mp4")
        .config_file("/nonexistent/settings.toml")
        .plan()
        .err()
        .expect("a missing config is refused");
    assert!(e.to_string().contains("/nonexistent/settings.toml"), "{e}");
}

#[test]
fn missing_input_names_the_file() {
    let e = Pipeline::new("/nonexistent/x.mp4").run().unwrap_err();
    assert!(e.to_string().contains("/nonexistent/x.mp4"), "{e}");
}
