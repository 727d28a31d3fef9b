//! Bad generator settings, and the longest video the generator accepts (which a message names):
//! a leaf of its own, so that the scenario names parse into it without importing the module
//! root that builds the generator.

use thiserror::Error;

/// Bad generator settings.
#[derive(Debug, Error, PartialEq)]
pub enum SynthError {
    #[error("unknown scenario {0:?} (expected one of: straight, gentle, sharp, shadows, worn, dropout, lane-change, noise, blur, night, double-yellow, curvy)")]
    UnknownScenario(String),
    #[error("invalid frame count {0} (expected 1..={MAX_FRAMES})")]
    Frames(u32),
    #[error("invalid frame rate {0} fps (expected 1..=240)")]
    Fps(f64),
    #[error("invalid camera height {0} m (expected 0.3..=5)")]
    Height(f64),
    #[error("invalid camera pitch {0} rad (expected -0.5..=0.5)")]
    Pitch(f64),
    #[error("invalid camera yaw {0} rad (expected -0.3..=0.3)")]
    Yaw(f64),
    #[error("invalid sensor noise {0} code values (expected 0..=20)")]
    SensorNoise(f32),
    #[error("invalid image size {0}x{1} (expected 16..=8192 each)")]
    ImageSize(u32, u32),
    #[error("invalid camera intrinsics: fx {0}, fy {1} (expected finite and > 0)")]
    Focal(f64, f64),
}

/// Longest video the generator accepts (one hour at 60 fps): the road is tabulated ahead of time.
pub const MAX_FRAMES: u32 = 216_000;
