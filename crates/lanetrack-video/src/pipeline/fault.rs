//! Test-only fault injection: make a named stage fail or panic at a given frame, or make it slow
//! from a frame on.
//!
//! With the `test-hooks` feature, `LANETRACK_FAULT=STAGE:FRAME[:panic|:slowMS]` (e.g.
//! `worker:10`, `track:5:panic`, `track:0:slow80`: every frame from 0 on takes 80 ms more in
//! `track`, which is how the tests make a run fall behind a live input) is read when a run is
//! planned; without it the variable is ignored. The check is a single comparison per frame when
//! unset.

use super::error::PipelineError;

/// Environment variable read by [`Fault::from_env`].
pub const FAULT_ENV: &str = "LANETRACK_FAULT";

#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Fault {
    pub stage: String,
    pub frame: u64,
    pub panic: bool,
    /// Instead of failing, sleep this long on every frame from `frame` on.
    pub slow_ms: Option<u64>,
}

impl Fault {
    /// Parse [`FAULT_ENV`]; malformed values are ignored (this is a test hook, not a user knob).
    pub(crate) fn from_env() -> Option<Fault> {
        if cfg!(feature = "test-hooks") {
            Self::parse(&std::env::var(FAULT_ENV).ok()?)
        } else {
            None
        }
    }

    pub(crate) fn parse(s: &str) -> Option<Fault> {
        let mut parts = s.split(':');
        let stage = parts.next()?.to_string();
        let frame = parts.next()?.parse().ok()?;
        let how = parts.next();
        let panic = how == Some("panic");
        let slow_ms = match how.and_then(|h| h.strip_prefix("slow")) {
            Some(ms) => Some(ms.parse().ok()?),
            None => None,
        };
        Some(Fault {
            stage,
            frame,
            panic,
            slow_ms,
        })
    }
}

/// Fail (or panic) if `fault` targets this stage and frame.
pub(super) fn check(
    fault: &Option<Fault>,
    stage: &'static str,
    frame: u64,
) -> Result<(), PipelineError> {
    match fault {
        Some(f) if !stage.starts_with(f.stage.as_str()) => Ok(()),
        Some(Fault {
            slow_ms: Some(ms),
            frame: from,
            ..
        }) => {
            if frame >= *from {
                std::thread::sleep(std::time::Duration::from_millis(*ms));
            }
            Ok(())
        }
        Some(f) if f.frame == frame => {
            if f.panic {
                panic!("injected panic in stage {stage} at frame {frame}");
            }
            Err(PipelineError::Injected { stage, frame })
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_stage_frame_and_panic() {
        assert_eq!(
            Fault::parse("track:5:panic"),
            Some(Fault {
                stage: "track".into(),
                frame: 5,
                panic: true,
                slow_ms: None,
            })
        );
        assert_eq!(Fault::parse("track:3:slow40").unwrap().slow_ms, Some(40));
        assert_eq!(Fault::parse("track:3:slowly"), None);
        assert_eq!(Fault::parse("worker:x"), None);
    }

    #[test]
    fn fires_only_at_its_stage_and_frame() {
        let f = Fault::parse("worker:3");
        assert!(check(&f, "worker", 2).is_ok());
        assert!(check(&f, "render", 3).is_ok());
        assert!(matches!(
            check(&f, "worker", 3),
            Err(PipelineError::Injected { frame: 3, .. })
        ));
    }

    #[test]
    fn a_slow_stage_waits_from_its_frame_on_and_never_fails() {
        let f = Fault::parse("track:2:slow30");
        let t = std::time::Instant::now();
        assert!(check(&f, "track", 1).is_ok());
        assert!(t.elapsed() < std::time::Duration::from_millis(30));
        assert!(check(&f, "track", 5).is_ok());
        assert!(t.elapsed() >= std::time::Duration::from_millis(30));
        assert!(check(&f, "worker", 5).is_ok());
    }
}
