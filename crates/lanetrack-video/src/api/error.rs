//! [`RunError`]: why a run could not start or did not finish.

use std::path::PathBuf;

use crate::camera::CameraError;
use crate::config::ConfigFileError;
use crate::detector::DetectorError;
use crate::output::OutputError;
use crate::pipeline::PipelineError;
use crate::plot::PlotError;
use crate::report::ReportError;
use crate::video::{InputDamage, VideoError};
use crate::view::VideoViewError;

/// Why a run could not start or did not finish. Each variant names the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Setting(#[from] lanetrack_core::range::SettingError),
    #[error("{}: output would overwrite the input", .0.display())]
    OutputIsInput(PathBuf),
    #[error(transparent)]
    Config(#[from] ConfigFileError),
    #[error(transparent)]
    Video(#[from] VideoError),
    #[error(transparent)]
    Output(#[from] OutputError),
    // Camera errors are boxed: they are large and rare, and would make every `Result` big.
    #[error(transparent)]
    CameraFile(Box<CameraError>),
    #[error("{camera}: camera does not fit the video: {source}")]
    CameraSize {
        camera: String,
        #[source]
        source: Box<CameraError>,
    },
    #[error("set up lane processing for {}: {source}", input.display())]
    Processing {
        input: PathBuf,
        #[source]
        source: DetectorError,
    },
    #[error("processing {}: {source}", input.display())]
    Pipeline {
        input: PathBuf,
        #[source]
        source: PipelineError,
    },
    #[error("{}: cannot sample the video for its view: {source}", input.display())]
    View {
        input: PathBuf,
        #[source]
        source: VideoViewError,
    },
    /// The input opened but not one frame decoded (a broken index, say): an MP4 without a
    /// frame is not a playable video, so nothing is written.
    #[error("{}: no video frame could be decoded{}", input.display(), first_damage(.damage))]
    NoFrames {
        input: PathBuf,
        damage: Vec<InputDamage>,
    },
    #[error(transparent)]
    Report(#[from] ReportError),
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// " (the first damage met)", or nothing.
fn first_damage(damage: &[InputDamage]) -> String {
    damage
        .first()
        .map(|d| format!(" ({})", d.message))
        .unwrap_or_default()
}
