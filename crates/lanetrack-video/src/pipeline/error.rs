//! Everything that can end a run, ranked so that the root cause wins: a leaf of its own, so that
//! the stages' shared state (`shared`) and the fault injector (`fault`) return it without
//! importing the module root that runs them.

use crate::video::VideoError;

/// Everything that can end a run.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Video(#[from] VideoError),
    #[error("writing the report failed: {0}")]
    Report(std::io::Error),
    #[error("injected fault in stage {stage} at frame {frame}")]
    Injected { stage: &'static str, frame: u64 },
    #[error("internal error: stage {stage} panicked: {message}")]
    Panic {
        stage: &'static str,
        message: String,
    },
    #[error("internal error: frame {0} never reached the tracker")]
    LostFrame(u64),
    /// A stage stopped because another one failed; never the root cause.
    #[error("aborted")]
    Aborted,
}

impl PipelineError {
    /// Higher is more likely the root cause (gifski's `combine_res` idea).
    pub(super) fn rank(&self) -> u8 {
        match self {
            PipelineError::Aborted => 0,
            PipelineError::LostFrame(_) => 1,
            _ => 2,
        }
    }
}
