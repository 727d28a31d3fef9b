//! The camera's view of the road: estimating the bird's-eye warp of a camera from its pictures
//! (`estimate`), for `calibrate-warp` today and for every detector that needs a view it was not
//! given. The warp itself ([`crate::lane::BirdsEyeWarp`]) and its `[warp]` settings stay with the
//! lane finder, which is built on them; this module only depends on them and on the
//! straight-line finder ([`crate::hough`]), never the other way.

pub mod auto;
mod bend;
mod bonnet;
mod consensus;
mod dashes;
pub mod estimate;
pub mod luma;
pub mod moves;
mod ridge;
mod types;

pub use auto::{
    AutoWarp, AutoWarpOptions, FirstPass, LengthSource, LumaSample, VanishingPoint, ViewError,
    ViewEstimator,
};
pub use dashes::DASH_PROFILE_ROWS;
pub use estimate::{StraightRoadError, WarpEstimate};
pub use moves::Move;
pub use types::HFOV_DEG_RANGE;
