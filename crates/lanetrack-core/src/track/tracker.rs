//! The per-frame tracker: validation of the lane finder's fits, gating, the EKF step, lane-change
//! relabelling and the `acquiring → tracking → coasting → lost` state machine (what it answers
//! is in `output.rs`).
//!
//! The state machine is in `lifecycle.rs` and what the parts of a step hand each other in
//! `step.rs`; both work on the tracker's state, which its fields leave to the `track` module.

#![allow(non_snake_case)] // P as in the formulas.

use super::config::TrackerConfig;
use super::ekf::{self, Gaussian, Innovation};
use super::model::{
    self, curvature_at_car, fits_of, shifted_to_neighbour, LaneTransition, LineModel, PairModel,
    Side, CENTRE, N, WIDTH,
};
use super::observation::{BirdsEyeScale, LaneObservation, LineObservation, RawGeometry};
use super::output::{LaneChange, LineVerdict, TrackOutput, TrackStatus, TrackerError};
use super::side::PerSide;
use super::step::{is_plausible, mark_lines, FrameReport, Gated};

/// Radii beyond this are reported as this: the road is straight for any drawing purpose.
pub const MAX_RADIUS_M: f64 = 100_000.0;

/// Lateral standard deviation at which the covariance factor of `confidence` is one half.
const CONFIDENCE_SIGMA_M: f64 = 0.25;

/// Beyond this lateral standard deviation a narrow search around the prediction would be no
/// narrower than the whole image, so [`Tracker::wants_full_search`] says yes.
const NARROW_SEARCH_MAX_SIGMA_M: f64 = 0.6;

/// How far one frame's checked lane may differ from the last to agree with it as the same
/// second hypothesis: a frame's lateral motion and measurement noise, well below a lane width
/// or a double line's spacing.
const CHALLENGER_CENTRE_M: f64 = 0.3;
const CHALLENGER_WIDTH_M: f64 = 0.3;
const CHALLENGER_SLOPE: f64 = 0.05;

/// The most the gate widens for an overconfident filter.
const MAX_GATE_SCALE: f64 = 4.0;
/// Weight of each accepted line in the normalised-innovation average: about the last 20 lines.
const NIS_AVERAGE_WEIGHT: f64 = 0.05;

/// The interval assumed when timestamps repeat or go backwards (25 fps), so that the acceptance
/// average still moves.
const NOMINAL_FRAME_S: f64 = 0.04;

/// A fit whose column at any measurement row is more than this many view widths outside the view
/// is not a lane line of this road, whatever its gate says.
const MAX_OUTSIDE_WIDTHS: f64 = 2.0;

/// The lane tracker. Feed it every frame in order with [`Tracker::step`].
#[derive(Clone, Debug)]
pub struct Tracker {
    pub(super) config: TrackerConfig,
    pub(super) scale: BirdsEyeScale,
    pub(super) transition: LaneTransition,
    pub(super) belief: Option<Gaussian<N>>,
    pub(super) status: TrackStatus,
    /// Latest timestamp seen; out-of-order or non-finite timestamps do not move it.
    pub(super) now: Option<f64>,
    pub(super) last_accepted: f64,
    pub(super) consecutive_accepted: u32,
    /// Exponential average of "a line was accepted", in `[0, 1]`.
    pub(super) acceptance: f64,
    /// The second hypothesis: the checked lane the track keeps rejecting, while it agrees with
    /// itself from frame to frame.
    pub(super) challenger: Option<Challenger>,
    /// Exponential average of accepted lines' normalised innovation squared (`d² / 3`): about 1
    /// while the filter's noise model is right, higher while it is overconfident. The gate
    /// widens by it (up to [`MAX_GATE_SCALE`]), so a filter that underrates its own error
    /// does not lock itself out.
    pub(super) nis_ratio: f64,
    /// Frames since the last accepted one whose checked lines the gate rejected.
    pub(super) contradictions: u32,
}

/// A checked lane that the gate rejected, and for how many frames in a row it has agreed with
/// itself.
#[derive(Clone, Copy, Debug)]
pub(super) struct Challenger {
    geometry: RawGeometry,
    frames: u32,
}

impl Tracker {
    /// # Errors
    /// [`TrackerError`] if the configuration or the scale fails validation.
    pub fn new(config: TrackerConfig, scale: BirdsEyeScale) -> Result<Tracker, TrackerError> {
        config.validate()?;
        scale.validate()?;
        Ok(Tracker {
            config,
            scale,
            transition: LaneTransition {
                speed_mps: config.speed_mps,
                noise: config.process,
            },
            belief: None,
            status: TrackStatus::Acquiring,
            now: None,
            last_accepted: f64::NEG_INFINITY,
            consecutive_accepted: 0,
            acceptance: 0.0,
            challenger: None,
            nis_ratio: 1.0,
            contradictions: 0,
        })
    }

    pub fn status(&self) -> TrackStatus {
        self.status
    }

    /// The current belief (state and covariance), if there is a track.
    pub fn belief(&self) -> Option<&Gaussian<N>> {
        self.belief.as_ref()
    }

    /// True when the caller should search the whole bird's-eye image rather than a band around
    /// [`Tracker::search_seed`]: there is no track, or it has become too uncertain.
    pub fn wants_full_search(&self) -> bool {
        match &self.belief {
            None => true,
            Some(b) => b.P[(CENTRE, CENTRE)].sqrt() > NARROW_SEARCH_MAX_SIGMA_M,
        }
    }

    /// The predicted fits at `pts_s`, to seed a narrow search of that frame, or
    /// `None` when a full search is wanted. Does not change the tracker.
    pub fn search_seed(&self, pts_s: f64) -> Option<PerSide<[f64; 3]>> {
        if self.wants_full_search() {
            return None;
        }
        let belief = self.belief.as_ref()?;
        let dt = self.interval_to(pts_s).min(self.config.coast_timeout_s);
        let predicted = ekf::predict(belief, &self.transition, dt);
        let (l, r) = fits_of(&predicted.x, &self.scale);
        Some(PerSide::new(l, r))
    }

    /// Forget the track (e.g. after a seek).
    pub fn reset(&mut self) {
        self.belief = None;
        self.status = TrackStatus::Acquiring;
        self.now = None;
        self.consecutive_accepted = 0;
        self.acceptance = 0.0;
        self.challenger = None;
        self.nis_ratio = 1.0;
        self.contradictions = 0;
    }

    /// Seconds from the latest timestamp to `pts_s`; zero when that is not a forward step.
    fn interval_to(&self, pts_s: f64) -> f64 {
        match self.now {
            Some(now) if pts_s.is_finite() && pts_s > now => pts_s - now,
            _ => 0.0,
        }
    }

    /// Advance to `pts_s` and fold in this frame's observation.
    ///
    /// Timestamps are used for their intervals: a repeated, backwards or non-finite timestamp is
    /// treated as no time passing, and a gap longer than `coast_timeout_s` loses the track
    /// without predicting across it.
    pub fn step(&mut self, pts_s: f64, obs: &LaneObservation) -> TrackOutput {
        let dt = self.interval_to(pts_s);
        if pts_s.is_finite() && self.now.is_none_or(|now| pts_s > now) {
            self.now = Some(pts_s);
        }
        let now = self.now.unwrap_or(0.0);

        if self.belief.is_some() && now - self.last_accepted > self.config.coast_timeout_s {
            self.lose();
        }
        if let Some(b) = &self.belief {
            self.belief = Some(ekf::predict(b, &self.transition, dt));
        }

        let left = obs.left.filter(|l| self.usable(l));
        let right = obs.right.filter(|r| self.usable(r));
        let mut report = FrameReport::new(obs, &left, &right);

        let mut accepted = match self.belief {
            Some(prior) => self.correct(prior, &left, &right, &mut report),
            None => false,
        };
        if accepted {
            self.challenger = None;
        } else if self.belief.is_some() && self.challenger_wins(&left, &right) {
            // The lane the finder keeps checking and the gate keeps refusing has agreed with
            // itself long enough: the track, not the measurements, is wrong.
            let frames = self.challenger.map_or(0, |c| c.frames);
            if self.restart_from(&left, &right, &mut report) {
                accepted = true;
                // Already confirmed by the frames it agreed over.
                self.consecutive_accepted = frames.max(self.config.confirm_frames);
            }
        } else if self.belief.is_some() && self.contradicted(now, &left, &right) {
            // An old prediction that checked measurements keep refusing: give it up and start
            // again from this frame's pair, unconfirmed (not drawn until the next frames agree).
            accepted = self.restart_from(&left, &right, &mut report);
        }
        let accepted =
            accepted || (self.belief.is_none() && self.try_start(&left, &right, &mut report));

        let accepted = self.advance_state_machine(accepted, now, &left, &right, &mut report);

        let alpha = 1.0 - (-effective_dt(dt) / self.config.acceptance_time_constant_s).exp();
        self.acceptance += alpha * (f64::from(u8::from(accepted)) - self.acceptance);

        self.output(pts_s, accepted, report)
    }

    /// Gate each line against the prediction, try a lane change if nothing fits, and update.
    /// Returns whether any line was accepted.
    fn correct(
        &mut self,
        prior: Gaussian<N>,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
        report: &mut FrameReport,
    ) -> bool {
        let mut gated = self.gate(&prior, left, right);
        let mut prior = prior;
        if left.is_some() || right.is_some() {
            if gated.accepted() == 0 {
                if let Some((side, shifted, shifted_gates)) = self.lane_change(&prior, left, right)
                {
                    prior = shifted;
                    gated = shifted_gates;
                    report.lane_change = Some(match side {
                        Side::Left => LaneChange::Left,
                        Side::Right => LaneChange::Right,
                    });
                }
            }
            report.innovation = self.joint_innovation(&prior, left, right);
        }
        report.left.innovation = gated.innovation.left.map(|g| g.d2.sqrt());
        report.right.innovation = gated.innovation.right.map(|g| g.d2.sqrt());

        let use_left = left.filter(|_| gated.ok.left);
        let use_right = right.filter(|_| gated.ok.right);
        let posterior = match (use_left, use_right) {
            (Some(l), Some(r)) => {
                let pair = PairModel {
                    left: self.line_model(Side::Left, &l),
                    right: self.line_model(Side::Right, &r),
                };
                ekf::innovation(&prior, &pair, &pair.z(&l.fit, &r.fit))
                    .and_then(|inn| ekf::update(&prior, &inn))
            }
            (Some(line), None) | (None, Some(line)) => {
                let side = if use_left.is_some() {
                    Side::Left
                } else {
                    Side::Right
                };
                let m = self.line_model(side, &line);
                ekf::innovation(&prior, &m, &m.z(&line.fit))
                    .and_then(|inn| ekf::update(&prior, &inn))
            }
            (None, None) => {
                mark_lines(report, left, right, PerSide::both(LineVerdict::Rejected));
                self.belief = Some(prior);
                return false;
            }
        };
        match posterior.ok().filter(|p| is_plausible(&p.x)) {
            Some(p) => {
                self.belief = Some(p);
                for g in gated.accepted_innovations() {
                    self.nis_ratio += NIS_AVERAGE_WEIGHT * (g.d2 / 3.0 - self.nis_ratio);
                }
                let v = |ok| {
                    if ok {
                        LineVerdict::Accepted
                    } else {
                        LineVerdict::Rejected
                    }
                };
                mark_lines(report, left, right, gated.ok.map(v));
                true
            }
            None => {
                // The update itself failed (numbers out of range): keep the prediction, and do
                // not keep a relabelling that nothing confirmed.
                report.lane_change = None;
                mark_lines(report, left, right, PerSide::both(LineVerdict::Rejected));
                false
            }
        }
    }

    /// Follow the second hypothesis with this frame's rejected pair; true once it has agreed
    /// with itself for `switch_frames` frames in a row.
    fn challenger_wins(
        &mut self,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
    ) -> bool {
        let (Some(l), Some(r)) = (left, right) else {
            self.challenger = None;
            return false;
        };
        if self.config.switch_frames == 0 {
            return false;
        }
        let g = RawGeometry::from_pair(&l.fit, &r.fit, &self.scale);
        let agrees = |c: &Challenger| {
            (g.centre_m - c.geometry.centre_m).abs() <= CHALLENGER_CENTRE_M
                && (g.width_m - c.geometry.width_m).abs() <= CHALLENGER_WIDTH_M
                && (g.slope - c.geometry.slope).abs() <= CHALLENGER_SLOPE
        };
        let frames = match self.challenger {
            Some(c) if agrees(&c) => c.frames + 1,
            _ => 1,
        };
        self.challenger = Some(Challenger {
            geometry: g,
            frames,
        });
        frames >= self.config.switch_frames
    }

    /// Drop the track and start it again from this frame's pair (`restarted` in the report when
    /// it could); returns whether it started.
    fn restart_from(
        &mut self,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
        report: &mut FrameReport,
    ) -> bool {
        self.challenger = None;
        self.belief = None;
        let started = self.try_start(left, right, report);
        report.restarted = started;
        started
    }

    /// Count this frame's rejected checked lines; true when the track has gone
    /// `contradicted_after_s` without an accepted measurement and this is at least the second
    /// contradicting frame since then.
    fn contradicted(
        &mut self,
        now: f64,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
    ) -> bool {
        if left.is_none() && right.is_none() {
            return false;
        }
        self.contradictions = self.contradictions.saturating_add(1);
        self.contradictions >= 2 && now - self.last_accepted >= self.config.contradicted_after_s
    }

    /// The gate in force: the configured bound, widened while the accepted innovations say the
    /// filter is overconfident.
    fn gate_bound(&self) -> f64 {
        self.config.gate_chi2 * self.nis_ratio.clamp(1.0, MAX_GATE_SCALE)
    }

    /// Each present line's innovation against `prior`, and whether it passes the gate.
    fn gate(
        &self,
        prior: &Gaussian<N>,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
    ) -> Gated {
        let one = |side, line: &Option<LineObservation>| {
            line.and_then(|l| {
                let m = self.line_model(side, &l);
                ekf::innovation(prior, &m, &m.z(&l.fit)).ok()
            })
        };
        let left = one(Side::Left, left);
        let right = one(Side::Right, right);
        let bound = self.gate_bound();
        let ok = |g: &Option<Innovation<N, 3>>| g.is_some_and(|g| g.d2 <= bound);
        Gated {
            ok: PerSide::new(ok(&left), ok(&right)),
            innovation: PerSide::new(left, right),
        }
    }

    /// If the lines that miss the current lane fit a neighbouring one, the car has changed lanes:
    /// return that side with the relabelled prior and its gates. The hypothesis must explain every
    /// valid line, so a lone outlier that happens to lie a lane width away needs a second line
    /// to agree before it can move the track — unless it is the only line there is.
    fn lane_change(
        &self,
        prior: &Gaussian<N>,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
    ) -> Option<(Side, Gaussian<N>, Gated)> {
        let valid = usize::from(left.is_some()) + usize::from(right.is_some());
        [Side::Left, Side::Right]
            .into_iter()
            .filter_map(|side| {
                let (x, G) = shifted_to_neighbour(&prior.x, side);
                let shifted = Gaussian {
                    x,
                    P: ekf::symmetrised(&(G * prior.P * G.transpose())),
                };
                let gated = self.gate(&shifted, left, right);
                (gated.accepted() == valid).then_some((side, shifted, gated))
            })
            .min_by(|a, b| a.2.total_d2().total_cmp(&b.2.total_d2()))
    }

    /// Mahalanobis distance of all valid lines together (for the report only).
    fn joint_innovation(
        &self,
        prior: &Gaussian<N>,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
    ) -> Option<f64> {
        let d2 = match (left, right) {
            (Some(l), Some(r)) => {
                let pair = PairModel {
                    left: self.line_model(Side::Left, l),
                    right: self.line_model(Side::Right, r),
                };
                ekf::innovation(prior, &pair, &pair.z(&l.fit, &r.fit))
                    .ok()?
                    .d2
            }
            (Some(l), None) => {
                let m = self.line_model(Side::Left, l);
                ekf::innovation(prior, &m, &m.z(&l.fit)).ok()?.d2
            }
            (None, Some(r)) => {
                let m = self.line_model(Side::Right, r);
                ekf::innovation(prior, &m, &m.z(&r.fit)).ok()?.d2
            }
            (None, None) => return None,
        };
        Some(d2.sqrt())
    }

    fn usable(&self, line: &LineObservation) -> bool {
        let m = &self.config.measurement;
        if (line.pixels as f64) < m.min_pixels as f64 * self.scale.pixel_count_scale()
            || !line.residual_px.is_finite()
            || line.residual_px < 0.0
            || !line.fit.iter().all(|c| c.is_finite())
        {
            return false;
        }
        let w = self.scale.width_px as f64;
        let (lo, hi) = (-MAX_OUTSIDE_WIDTHS * w, (1.0 + MAX_OUTSIDE_WIDTHS) * w);
        model::measurement_rows(&self.scale)
            .iter()
            .all(|&y| (lo..=hi).contains(&line.x_at(y)))
    }

    fn line_model(&self, side: Side, line: &LineObservation) -> LineModel {
        LineModel::new(side, &self.scale, &self.config.measurement, line)
    }

    fn output(&self, pts_s: f64, accepted: bool, report: FrameReport) -> TrackOutput {
        let estimate = self.belief.as_ref();
        let fits = estimate.map(|b| fits_of(&b.x, &self.scale));
        let sigma = estimate.map(|b| b.P[(CENTRE, CENTRE)].max(0.0).sqrt());
        let confidence = match sigma {
            Some(s) => {
                let r = s / CONFIDENCE_SIGMA_M;
                (self.acceptance / (1.0 + r * r)).clamp(0.0, 1.0)
            }
            None => 0.0,
        };
        let curvature = estimate.map(|b| curvature_at_car(&b.x));
        TrackOutput {
            pts_s,
            status: self.status,
            confidence,
            measurement_accepted: accepted,
            innovation: report.innovation,
            left: report.left,
            right: report.right,
            lane_change: report.lane_change,
            fit: fits.map(|(l, r)| PerSide::new(l, r)),
            radius_m: curvature.map(radius_of),
            curvature_per_m: curvature,
            offset_m: estimate.map(|b| -b.x[CENTRE]),
            lane_width_m: estimate.map(|b| b.x[WIDTH]),
            offset_sigma_m: sigma,
            since_accepted_s: self
                .now
                .map(|now| now - self.last_accepted)
                .filter(|s| s.is_finite()),
            restarted: report.restarted,
        }
    }
}

/// Signed radius for a signed curvature, capped at [`MAX_RADIUS_M`].
fn radius_of(curvature: f64) -> f64 {
    if curvature.abs() * MAX_RADIUS_M <= 1.0 {
        MAX_RADIUS_M.copysign(curvature)
    } else {
        1.0 / curvature
    }
}

fn effective_dt(dt: f64) -> f64 {
    if dt > 0.0 {
        dt
    } else {
        NOMINAL_FRAME_S
    }
}

// The tracker runs on its own pipeline thread and its output crosses channels.
const _: () = {
    const fn assert_send<T: Send>() {}
    assert_send::<Tracker>();
    assert_send::<TrackOutput>();
};
