//! The run's camera model: given, or loaded from its file, and scaled to the video's size.

use std::path::PathBuf;

use super::error::RunError;
use crate::camera::CameraModel;
use crate::video::VideoInfo;

/// Where the camera model comes from.
pub(super) enum CameraSource {
    Model(CameraModel),
    File(PathBuf),
}

/// The camera model for a video of `info`'s size, scaled from the size it was calibrated at
/// (said in `warnings`); `None` without one.
///
/// # Errors
/// The camera file cannot be read, or the model cannot be scaled to the video.
pub(super) fn load(
    source: Option<CameraSource>,
    info: &VideoInfo,
    warnings: &mut Vec<String>,
) -> Result<Option<CameraModel>, RunError> {
    let Some(source) = source else {
        return Ok(None);
    };
    let (model, name) = match source {
        CameraSource::Model(m) => (m, "camera".to_string()),
        CameraSource::File(p) => {
            let m = CameraModel::load(&p).map_err(|e| RunError::CameraFile(Box::new(e)))?;
            (m, p.display().to_string())
        }
    };
    let (model, warning) = model
        .scaled_to(info.width as u32, info.height as u32)
        .map_err(|source| RunError::CameraSize {
            camera: name.clone(),
            source: Box::new(source),
        })?;
    if let Some(w) = warning {
        warnings.push(format!("{name}: {w}"));
    }
    Ok(Some(model))
}
