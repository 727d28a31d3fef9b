//! Test-only fault injection: make a named stage fail or panic at a given frame.
//!
//! With the `test-hooks` feature, `LANETRACK_FAULT=STAGE:FRAME[:panic]` (e.g. `worker:10`,
//! `track:5:panic`) is read when a run is planned; without it the variable is ignored. The check
//! is a single comparison per frame when unset.

use super::error::PipelineError;

/// Environment variable read by [`Fault::from_env`].
pub const FAULT_ENV: &str = "LANETRACK_FAULT";

#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Fault {
    pub stage: String,
    pub frame: u64,
    pub panic: bool,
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
        let panic = parts.next() == Some("panic");
        Some(Fault {
            stage,
            frame,
            panic,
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
        Some(f) if f.frame == frame && stage.starts_with(f.stage.as_str()) => {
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
                panic: true
            })
        );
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
}
