//! [`RunPlan`]: a [`Pipeline`](super::Pipeline) validated once (by `Pipeline::plan`). Every setting is checked here (each range through
//! the core's `range` module), the config and the camera file are loaded, the detector and
//! whether the view is estimated are decided, and FFmpeg's thread counts are settled, so that
//! [`RunPlan::execute`] only executes. Nothing is opened or created until then.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use lanetrack_core::range::Expected;

use crate::camera::CameraModel;
use crate::config::Config;
use crate::hough::DetectorKind;
use crate::pipeline::{Fault, OutputView, Progress};
use crate::report::FrameSink;
use crate::video::EncodeSettings;
use crate::view::AutoWarpOptions;

/// What [`Pipeline::read_timeout`](super::Pipeline::read_timeout) accepts, seconds: up to a day (a feed silent for longer is
/// not coming back).
pub const READ_TIMEOUT_S_RANGE: Expected = Expected::left_open(0.0, 86_400.0);

/// A run checked and ready: made by [`Pipeline::plan`](super::Pipeline::plan), consumed by
/// [`RunPlan::execute`].
pub struct RunPlan<'a> {
    pub(super) input: PathBuf,
    pub(super) output: Option<PathBuf>,
    pub(super) report: Option<PathBuf>,
    pub(super) plot: Option<PathBuf>,
    /// Loaded, at the size it was calibrated at (scaled to the video once that is open), with
    /// the name its warnings use.
    pub(super) camera: Option<(CameraModel, String)>,
    pub(super) config: Config,
    pub(super) detector: DetectorKind,
    /// The view is estimated from the video (else the config's is used as it is).
    pub(super) estimate_view: bool,
    pub(super) auto_opts: AutoWarpOptions,
    pub(super) threads: usize,
    pub(super) cpu_limit: Option<usize>,
    /// FFmpeg's decoding threads; 0 for its automatic count.
    pub(super) decode_threads: usize,
    /// No video is written and nothing bounds the run, so decoding gets extra frame threads.
    pub(super) numbers_only: bool,
    pub(super) encode: EncodeSettings,
    pub(super) debug_view: bool,
    pub(super) view: OutputView,
    pub(super) stream: Option<usize>,
    pub(super) sinks: Vec<Box<dyn FrameSink + 'a>>,
    pub(super) stop: Option<&'a AtomicBool>,
    pub(super) read_timeout: Option<Duration>,
    pub(super) progress: Option<&'a dyn Progress>,
    pub(super) fault: Option<Fault>,
    /// Frames handed on no faster than their timestamps ([`Pipeline::realtime`](super::Pipeline::realtime)).
    pub(super) realtime: bool,
    /// A dropped stream URL is opened again.
    pub(super) reconnect: bool,
}

impl<'a> RunPlan<'a> {
    /// Worker threads the run uses.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Whether the bird's-eye view is estimated from the video before the first frame.
    pub fn estimates_view(&self) -> bool {
        self.estimate_view
    }

    /// The detector that runs.
    pub fn detector(&self) -> DetectorKind {
        self.detector
    }
}
