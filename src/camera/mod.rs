//! The pinhole + Brown–Conrady camera model, its files, and the undistortion map.

mod model;

pub use model::CameraModel;
