//! The pinhole + Brown–Conrady camera model, its files, and the undistortion map.

mod error;
mod file;
mod model;
mod undistort;

pub use error::{CameraError, Warning};
pub use file::{parse_camera_text, write_atomically, CameraFile, CAMERA_FILE_VERSION};
pub use model::{udacity_reference, CameraModel, MAX_ABS_DISTORTION};
pub use undistort::undistort_remap;
