//! The run's camera model: given, or loaded from its file (when the run is planned), and
//! scaled to the video's size (once it is open).

use std::path::PathBuf;

use super::error::RunError;
use crate::camera::CameraModel;
use crate::video::VideoInfo;

/// Where the camera model comes from.
pub(super) enum CameraSource {
    Model(CameraModel),
    /// A model with the name (its file) that messages use.
    Named(CameraModel, String),
    File(PathBuf),
}

/// `model` (named `name` in messages) for a video of `info`'s size, scaled from the size it was
/// calibrated at (said in `warnings`).
///
/// # Errors
/// The model cannot be scaled to the video.
pub(super) fn scaled(
    model: CameraModel,
    name: &str,
    info: &VideoInfo,
    warnings: &mut Vec<String>,
) -> Result<Option<CameraModel>, RunError> {
    let (model, warning) = model
        .scaled_to(info.width as u32, info.height as u32)
        .map_err(|source| RunError::CameraSize {
            camera: name.to_string(),
            source: Box::new(source),
        })?;
    if let Some(w) = warning {
        warnings.push(format!("{name}: {w}"));
    }
    Ok(Some(model))
}
