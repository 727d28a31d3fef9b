//! Property-based fuzzing of the two file parsers users hand us: the config TOML and camera files.
//! Whatever the bytes, they return a value or an error naming the file; they never panic.

use std::path::Path;

use lanetrack::camera::parse_camera_text;
use lanetrack::config::Config;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

const CAMERA_TOML: &str = include_str!("../../assets/udacity_camera.toml");

/// A valid file with one random edit: a byte replaced, a range cut out, or text inserted.
fn mutate(base: &str, pos: usize, len: usize, insert: &str, kind: u8) -> String {
    let b = base.as_bytes();
    let pos = pos % b.len();
    let end = (pos + len).min(b.len());
    let mut out = b[..pos].to_vec();
    match kind % 3 {
        0 => out.extend_from_slice(insert.as_bytes()),
        1 => {}
        _ => {
            out.extend_from_slice(insert.as_bytes());
            out.extend_from_slice(&b[pos..end]);
        }
    }
    out.extend_from_slice(&b[end..]);
    String::from_utf8_lossy(&out).into_owned()
}

proptest! {
    // 512 cases per run by default; PROPTEST_CASES=N for a longer hunt.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(512),
        // Saved failing cases live beside this file (fuzz_parsers.proptest-regressions). Named
        // here because the default, a tree parallel to the nearest main.rs, would move them to
        // tests/proptest-regressions/ now that this file is a module of tests/it/main.rs.
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        .. ProptestConfig::default()
    })]

    #[test]
    fn config_parser_never_panics(text in ".{0,400}") {
        if let Err(e) = Config::from_toml_str(&text, Path::new("fuzz.toml")) {
            prop_assert!(e.to_string().contains("fuzz.toml"));
        }
    }

    #[test]
    fn mutated_default_config_never_panics(pos in 0usize..4000, len in 0usize..40, insert in "[a-z_=\\[\\]\\. 0-9\"\\-\n]{0,20}", kind in 0u8..3) {
        let text = mutate(&Config::default_toml(), pos, len, &insert, kind);
        if let Err(e) = Config::from_toml_str(&text, Path::new("fuzz.toml")) {
            prop_assert!(e.to_string().contains("fuzz.toml"));
        }
    }

    #[test]
    fn camera_parser_never_panics(text in ".{0,400}") {
        let _ = parse_camera_text(Path::new("fuzz.yaml"), &text);
    }

    #[test]
    fn mutated_camera_file_never_panics_and_rejects_nonsense(pos in 0usize..2000, len in 0usize..30, insert in "[a-z_=\\[\\] \\.0-9\\-\n]{0,16}|nan|inf|1e308", kind in 0u8..3) {
        let text = mutate(CAMERA_TOML, pos, len, &insert, kind);
        // Parse, then validate, as `CameraModel::load` does (parsing alone keeps any number).
        let loaded = parse_camera_text(Path::new("fuzz.toml"), &text)
            .and_then(|c| c.validate("fuzz.toml").map(|()| c));
        match loaded {
            Ok(cam) => {
                // Anything accepted is usable: finite, positive focal lengths.
                prop_assert!(cam.fx.is_finite() && cam.fx > 0.0 && cam.fy.is_finite() && cam.fy > 0.0);
                prop_assert!(cam.k1.is_finite() && cam.k2.is_finite() && cam.k3.is_finite());
            }
            Err(e) => prop_assert!(e.to_string().contains("fuzz.toml"), "{e}"),
        }
    }
}
