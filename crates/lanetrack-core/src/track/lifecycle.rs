//! The tracker's `acquiring → tracking → coasting → lost` state machine: starting a track from
//! a plausible pair, moving between states after each frame's measurement, and losing it.

use super::model::{self, State};
use super::observation::{LineObservation, RawGeometry};
use super::output::{LineVerdict, TrackStatus};
use super::side::PerSide;
use super::step::{is_plausible, mark_lines, FrameReport};
use super::tracker::Tracker;
use crate::track::ekf::Gaussian;

impl Tracker {
    /// Start a track from a plausible pair: the state straight from the fits, with a wide `P`.
    pub(super) fn try_start(
        &mut self,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
        report: &mut FrameReport,
    ) -> bool {
        let (Some(l), Some(r)) = (left, right) else {
            mark_lines(report, left, right, PerSide::both(LineVerdict::Unused));
            return false;
        };
        let g = RawGeometry::from_pair(&l.fit, &r.fit, &self.scale);
        let width_ok =
            (self.config.min_lane_width_m..=self.config.max_lane_width_m).contains(&g.width_m);
        let x = State::from([
            g.centre_m,
            g.slope,
            g.second_derivative,
            0.0,
            g.width_m,
            0.0,
        ]);
        if !width_ok || !is_plausible(&x) {
            mark_lines(report, left, right, PerSide::both(LineVerdict::Unused));
            return false;
        }
        let i = &self.config.initial;
        let sigma = State::from([
            i.centre_m,
            i.slope,
            i.curvature_per_m,
            i.curvature_rate_per_m2,
            i.width_m,
            i.pitch_per_m,
        ]);
        self.belief = Some(Gaussian {
            x,
            P: model::Covariance::from_diagonal(&sigma.component_mul(&sigma)),
        });
        self.status = TrackStatus::Acquiring;
        self.consecutive_accepted = 0;
        mark_lines(report, left, right, PerSide::both(LineVerdict::Accepted));
        true
    }

    /// Move between states after this frame's measurement; returns whether the frame's lines
    /// ended up used (an unconfirmed track may be restarted from a frame that rejected it).
    pub(super) fn advance_state_machine(
        &mut self,
        accepted: bool,
        now: f64,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
        report: &mut FrameReport,
    ) -> bool {
        if accepted {
            self.last_accepted = now;
            self.contradictions = 0;
            self.consecutive_accepted = self.consecutive_accepted.saturating_add(1);
            self.status = match self.status {
                TrackStatus::Acquiring | TrackStatus::Lost
                    if self.consecutive_accepted < self.config.confirm_frames =>
                {
                    TrackStatus::Acquiring
                }
                _ => TrackStatus::Tracking,
            };
            return true;
        }
        self.consecutive_accepted = 0;
        match self.status {
            TrackStatus::Tracking => self.status = TrackStatus::Coasting,
            TrackStatus::Coasting if now - self.last_accepted > self.config.coast_timeout_s => {
                self.lose();
            }
            TrackStatus::Coasting if !self.belief_holds_the_car() => {
                // The prediction has drifted until the car is outside the lane it predicts: it
                // is no longer the car's lane (a lane change is relabelled from measurements,
                // which this frame had none of), so it is not drawn as one.
                self.lose();
            }
            TrackStatus::Acquiring if self.belief.is_some() => {
                // An unconfirmed track that the next frame contradicts was probably started from
                // a bad pair: drop it and start again from this frame if it can.
                self.belief = None;
                if self.try_start(left, right, report) {
                    self.last_accepted = now;
                    self.consecutive_accepted = 1;
                    return true;
                }
            }
            _ => {}
        }
        false
    }

    /// Whether the car is between the believed lane's two lines (or there is no belief).
    fn belief_holds_the_car(&self) -> bool {
        self.belief
            .as_ref()
            .is_none_or(|b| b.x[model::CENTRE].abs() <= 0.5 * b.x[model::WIDTH])
    }

    /// The road shows the lane ends (a crosswalk): drop the track at once rather
    /// than coast it across the junction; the next frames acquire the lane after it afresh.
    pub fn end_lane(&mut self) {
        self.lose();
    }

    pub(super) fn lose(&mut self) {
        self.belief = None;
        self.status = TrackStatus::Lost;
        self.consecutive_accepted = 0;
        self.challenger = None;
        self.nis_ratio = 1.0;
        self.contradictions = 0;
    }
}
