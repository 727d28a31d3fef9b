//! Why a detector could not be set up: a leaf of its own, so that each detector's file returns
//! it without importing the module root that dispatches to them.

use crate::hough::HoughError;
use crate::lane::LaneError;
use crate::track::TrackerError;

/// Why a detector could not be set up for a video.
#[derive(Debug, thiserror::Error)]
pub enum DetectorError {
    #[error(transparent)]
    Lane(#[from] LaneError),
    #[error(transparent)]
    Tracker(#[from] TrackerError),
    #[error(transparent)]
    Hough(#[from] HoughError),
}
