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
        format!("invalid thread count 0 (expected 1 to {MAX_THREADS})")
    );
}

#[test]
fn missing_input_names_the_file() {
    let e = Pipeline::new("/nonexistent/x.mp4").run().unwrap_err();
    assert!(e.to_string().contains("/nonexistent/x.mp4"), "{e}");
}
