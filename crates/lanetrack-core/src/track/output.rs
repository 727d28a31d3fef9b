//! What the tracker answers: each frame's [`TrackOutput`] (state, confidence, filtered fits and
//! the numbers read from them), each line's verdict, and why a tracker cannot be built.

use serde::{Deserialize, Serialize};

use super::observation::ScaleError;
use super::side::PerSide;
use crate::range::RangeError;

/// Why a [`Tracker`](super::Tracker) cannot be built.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum TrackerError {
    #[error("tracker configuration")]
    Config(#[from] RangeError),
    #[error("bird's-eye scale")]
    Scale(#[from] ScaleError),
}

/// Where the track is in its life. The one spelling of each state: the report's `status`, the
/// CSV column and the overlay text all use [`TrackStatus::name`] (or serde, which agrees).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackStatus {
    /// No confirmed lane yet: waiting for a plausible pair, or confirming one.
    Acquiring,
    /// Measurements are being accepted.
    Tracking,
    /// No accepted measurement lately: the estimate is a prediction whose covariance grows.
    Coasting,
    /// The track was given up; the caller should search the whole image.
    Lost,
}

impl TrackStatus {
    /// `acquiring`, `tracking`, `coasting` or `lost`, as the report spells it.
    /// Whether a lane is shown in this state: green while `tracking` (a measurement accepted
    /// this frame), amber while `coasting` (a prediction, for at most `coast_timeout_s`). An
    /// `acquiring` track is not confirmed yet and a `lost` one is gone: neither is drawn.
    pub fn shows_lane(self) -> bool {
        matches!(self, TrackStatus::Tracking | TrackStatus::Coasting)
    }

    pub fn name(self) -> &'static str {
        match self {
            TrackStatus::Acquiring => "acquiring",
            TrackStatus::Tracking => "tracking",
            TrackStatus::Coasting => "coasting",
            TrackStatus::Lost => "lost",
        }
    }
}

impl std::fmt::Display for TrackStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What became of one line's fit this frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LineVerdict {
    /// The lane finder gave no fit.
    Absent,
    /// The fit was unusable before any comparison: non-finite numbers, too few pixels, or a line
    /// far outside the view.
    Invalid,
    /// Inside the gate and folded into the estimate (or used to start a track).
    Accepted,
    /// Outside the gate: reported, not averaged in.
    Rejected,
    /// Valid, but there was no track to compare it with and it could not start one alone.
    Unused,
}

/// One line's fate, with its Mahalanobis distance from the prediction when one was computed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LineReport {
    pub verdict: LineVerdict,
    pub innovation: Option<f64>,
}

/// The direction of a detected lane change: the car moved into the lane on this side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LaneChange {
    Left,
    Right,
}

/// The tracker's answer for one frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackOutput {
    pub pts_s: f64,
    pub status: TrackStatus,
    /// 0 (no idea) to 1 (sure): recent acceptance times a factor from the lateral uncertainty.
    pub confidence: f64,
    /// At least one line was accepted this frame.
    pub measurement_accepted: bool,
    /// Mahalanobis distance `√(yᵀS⁻¹y)` of all valid lines together from the prediction
    /// (relabelled, on a lane-change frame); `None` when there was no prediction or no valid line.
    /// Its square is chi-square with 3 (one line) or 6 (two) degrees of freedom.
    pub innovation: Option<f64>,
    pub left: LineReport,
    pub right: LineReport,
    /// Set on the frame where the track was relabelled onto a neighbouring lane.
    pub lane_change: Option<LaneChange>,
    /// The filtered boundaries' `[a, b, c]`, bird's-eye px.
    pub fit: Option<PerSide<[f64; 3]>>,
    /// Signed radius of the lane centre at the car, metres, positive = bending right; its
    /// magnitude is capped at [`MAX_RADIUS_M`](super::MAX_RADIUS_M) so that a straight road stays a finite number.
    pub radius_m: Option<f64>,
    /// Signed curvature at the car, 1/m, positive = bending right.
    pub curvature_per_m: Option<f64>,
    /// Car offset from the lane centre, metres, positive = car right of centre.
    pub offset_m: Option<f64>,
    pub lane_width_m: Option<f64>,
    /// Standard deviation of the lane-centre position at the car, metres.
    pub offset_sigma_m: Option<f64>,
    /// Seconds since a measurement was last accepted (`None` before the first).
    pub since_accepted_s: Option<f64>,
    /// The track was started again this frame from the second hypothesis (see
    /// `TrackerConfig::switch_frames`).
    pub restarted: bool,
}
