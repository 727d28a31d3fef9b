//! What the parts of one [`Tracker::step`](super::Tracker::step) hand each other: the gate's
//! result per line, the frame's line verdicts as they are decided, and which states no road
//! produces. A leaf of its own, so that the state machine (`lifecycle`) and the rest of the
//! step (`tracker`) both use them and neither imports the other for them.

use super::ekf::Innovation;
use super::model::{State, CENTRE, CURVATURE, CURVATURE_RATE, N, PITCH, SLOPE, WIDTH};
use super::observation::{LaneObservation, LineObservation};
use super::output::{LaneChange, LineReport, LineVerdict};
use super::side::PerSide;

/// States no road produces; an update that lands on one is refused, which also keeps huge but
/// finite inputs from pushing the state towards overflow.
pub(super) fn is_plausible(x: &State) -> bool {
    x.iter().all(|v| v.is_finite())
        && x[CENTRE].abs() < 20.0
        && x[SLOPE].abs() < 2.0
        && x[CURVATURE].abs() < 0.2
        && x[CURVATURE_RATE].abs() < 0.1
        && (0.5..20.0).contains(&x[WIDTH])
        // 0.1 /m is a 5° grade change seen from half a metre up: no road the view could show.
        && x[PITCH].abs() < 0.1
}

/// Per-line gating results against one prior.
#[derive(Clone, Copy, Debug)]
pub(super) struct Gated {
    /// Each line's innovation (`None`: no valid line on that side).
    pub(super) innovation: PerSide<Option<Innovation<N, 3>>>,
    /// Whether it is within the gate.
    pub(super) ok: PerSide<bool>,
}

impl Gated {
    pub(super) fn accepted(&self) -> usize {
        usize::from(self.ok.left) + usize::from(self.ok.right)
    }

    pub(super) fn total_d2(&self) -> f64 {
        let d2 = self.innovation.map(|g| g.map_or(0.0, |g| g.d2));
        d2.left + d2.right
    }

    /// The innovations of the lines within the gate.
    pub(super) fn accepted_innovations(&self) -> impl Iterator<Item = Innovation<N, 3>> {
        let (i, ok) = (self.innovation, self.ok);
        [i.left.filter(|_| ok.left), i.right.filter(|_| ok.right)]
            .into_iter()
            .flatten()
    }
}

/// The parts of [`TrackOutput`] built while the frame is processed.
pub(super) struct FrameReport {
    pub(super) left: LineReport,
    pub(super) right: LineReport,
    pub(super) innovation: Option<f64>,
    pub(super) lane_change: Option<LaneChange>,
    pub(super) restarted: bool,
}

impl FrameReport {
    pub(super) fn new(
        obs: &LaneObservation,
        left: &Option<LineObservation>,
        right: &Option<LineObservation>,
    ) -> FrameReport {
        let first = |raw: &Option<LineObservation>, valid: &Option<LineObservation>| LineReport {
            verdict: match (raw, valid) {
                (None, _) => LineVerdict::Absent,
                (Some(_), None) => LineVerdict::Invalid,
                (Some(_), Some(_)) => LineVerdict::Unused,
            },
            innovation: None,
        };
        FrameReport {
            left: first(&obs.left, left),
            right: first(&obs.right, right),
            innovation: None,
            lane_change: None,
            restarted: false,
        }
    }
}

/// Set the verdict of each valid line (absent and invalid ones keep theirs).
pub(super) fn mark_lines(
    report: &mut FrameReport,
    left: &Option<LineObservation>,
    right: &Option<LineObservation>,
    verdict: PerSide<LineVerdict>,
) {
    if left.is_some() {
        report.left.verdict = verdict.left;
    }
    if right.is_some() {
        report.right.verdict = verdict.right;
    }
}
