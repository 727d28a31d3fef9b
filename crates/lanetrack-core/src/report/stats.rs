//! The summary's lane figures, accumulated record by record as the pipeline hands them out (no
//! second pass over the report file): detection rate, offset and radius distributions, time in
//! each track state, lost stretches and departure warnings.
//!
//! A frame lasts until the next frame's timestamp; the last frame lasts as long as the one before
//! it (a single frame lasts 0 s). Percentiles need every value, so the accumulator keeps the
//! offsets and radii: 16 bytes a frame, about 1.7 MB for an hour at 30 fps.

use serde::Serialize;

use super::record::{FrameRecord, FrameSink};
use crate::departure::Side;
use crate::stats::quantile_sorted;
use crate::track::TrackStatus;

/// Mean and percentiles of one quantity over the frames that have it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Distribution {
    /// Frames that had a value.
    pub frames: u64,
    pub mean: f64,
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
}

impl Distribution {
    /// `None` for no values. Percentiles interpolate linearly between the closest ranks (the
    /// usual "type 7" definition: p0 is the minimum, p100 the maximum). Sorts `values`.
    pub fn of(values: &mut [f64]) -> Option<Distribution> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let n = values.len();
        let pct = |p: f64| quantile_sorted(values, p / 100.0);
        Some(Distribution {
            frames: n as u64,
            mean: values.iter().sum::<f64>() / n as f64,
            p5: pct(5.0),
            p50: pct(50.0),
            p95: pct(95.0),
        })
    }
}

/// Time spent in one track state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StateTime {
    pub frames: u64,
    pub seconds: f64,
    /// Of the whole run's duration.
    pub fraction: f64,
}

/// Time in each track state (frames without lane processing are in none of them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct States {
    pub acquiring: StateTime,
    pub tracking: StateTime,
    pub coasting: StateTime,
    pub lost: StateTime,
}

/// A run of consecutive frames with no lane shown: `acquiring` or `lost` (or no lane processing
/// at all), that is neither `tracking` nor `coasting`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoLaneStretch {
    pub frames: u64,
    pub seconds: f64,
    pub start_frame: u64,
    pub start_s: f64,
}

/// Departure warnings raised (a warning held over several frames counts once).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Departures {
    pub left: u64,
    pub right: u64,
    /// Time with a warning on.
    pub seconds: f64,
}

/// The summary's `"lane"` object; field meanings in `docs/report.md`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LaneSummary {
    pub frames: u64,
    pub duration_s: f64,
    pub detected_frames: u64,
    /// `detected_frames / frames`.
    pub detection_rate: f64,
    /// Filtered offset from the lane centre, m (signed, positive = right).
    pub offset_m: Option<Distribution>,
    /// Filtered radius of curvature, m, as a magnitude (the sign only says which way the road
    /// bends; mixing signs would make the mean meaningless). Straights count at the report's
    /// cap of 100 km, so read the median, not the mean.
    pub radius_m: Option<Distribution>,
    pub states: States,
    /// A lane was shown (`tracking` or `coasting`) on at least one frame.
    pub lane_found: bool,
    /// The longest run of frames without a lane (`None`: a lane on every frame).
    pub longest_no_lane: Option<NoLaneStretch>,
    /// How many separate runs of frames without a lane there were.
    pub no_lane_stretches: u64,
    pub departures: Departures,
}

impl LaneSummary {
    /// The key figures in one line, for the end of a run on stderr.
    pub fn one_line(&self) -> String {
        let no_lane = self
            .longest_no_lane
            .map(|x| format!("{:.1} s from {:.1} s", x.seconds, x.start_s))
            .unwrap_or_else(|| "none".into());
        let median = |d: Option<Distribution>, digits: usize| {
            d.map(|d| format!("{:.digits$} m", d.p50))
                .unwrap_or_else(|| "-".into())
        };
        let pct = |t: &StateTime| t.fraction * 100.0;
        let found = if self.lane_found {
            ""
        } else {
            "no lane found: "
        };
        format!(
            "{found}detected {:.0}%, tracking {:.0}%, coasting {:.0}%, acquiring {:.0}%, lost \
             {:.0}% (longest without a lane {no_lane}); median offset {}, median radius {}; \
             departure warnings {} left, {} right",
            self.detection_rate * 100.0,
            pct(&self.states.tracking),
            pct(&self.states.coasting),
            pct(&self.states.acquiring),
            pct(&self.states.lost),
            median(self.offset_m, 2),
            median(self.radius_m, 0),
            self.departures.left,
            self.departures.right,
        )
    }
}

/// A [`FrameSink`] that accumulates the [`LaneSummary`].
#[derive(Clone, Debug, Default)]
pub struct LaneStats {
    frames: u64,
    detected: u64,
    offsets: Vec<f64>,
    radii: Vec<f64>,
    states: States,
    duration_s: f64,
    /// The previous frame, whose duration is known once this one arrives.
    prev: Option<Prev>,
    last_dt: f64,
    no_lane_now: Option<NoLaneStretch>,
    longest_no_lane: Option<NoLaneStretch>,
    no_lane_stretches: u64,
    lane_found: bool,
    departures: Departures,
}

#[derive(Clone, Copy, Debug)]
struct Prev {
    pts_s: f64,
    status: Option<TrackStatus>,
    warned: bool,
}

impl LaneStats {
    pub fn new() -> Self {
        Self::default()
    }

    /// Take in one record (in frame order).
    pub fn add(&mut self, r: &FrameRecord) {
        if r.dropped {
            // Nothing was measured: the frame counts neither for nor against detection, and
            // the time until the next processed frame goes to the state the last one was in.
            return;
        }
        if let Some(p) = self.prev {
            // Timestamps that repeat or go backwards give the frame no time rather than negative.
            let dt = (r.pts_s - p.pts_s).max(0.0);
            self.last_dt = dt;
            self.account(p, dt);
        }
        self.frames += 1;
        self.detected += u64::from(r.detected);
        self.offsets.extend(r.offset_m.filter(|v| v.is_finite()));
        self.radii
            .extend(r.radius_m.filter(|v| v.is_finite()).map(f64::abs));
        if let Some(s) = r.status {
            self.state_mut(s).frames += 1;
        }
        if shows_lane(r.status) {
            self.lane_found = true;
            self.close_no_lane();
        } else {
            let run = self.no_lane_now.get_or_insert(NoLaneStretch {
                frames: 0,
                seconds: 0.0,
                start_frame: r.frame,
                start_s: r.pts_s,
            });
            run.frames += 1;
        }
        let was = self.prev.is_some_and(|p| p.warned);
        match r.departure {
            Some(Side::Left) if !was => self.departures.left += 1,
            Some(Side::Right) if !was => self.departures.right += 1,
            _ => {}
        }
        self.prev = Some(Prev {
            pts_s: r.pts_s,
            status: r.status,
            warned: r.departure.is_some(),
        });
    }

    /// The figures so far; the last frame is given the duration of the one before it.
    pub fn finish(mut self) -> LaneSummary {
        if let Some(p) = self.prev.take() {
            self.account(p, self.last_dt);
        }
        self.close_no_lane();
        let total = self.duration_s;
        let fraction = |t: &mut StateTime| {
            t.fraction = if total > 0.0 { t.seconds / total } else { 0.0 };
        };
        let s = &mut self.states;
        for t in [
            &mut s.acquiring,
            &mut s.tracking,
            &mut s.coasting,
            &mut s.lost,
        ] {
            fraction(t);
        }
        LaneSummary {
            frames: self.frames,
            duration_s: total,
            detected_frames: self.detected,
            detection_rate: if self.frames > 0 {
                self.detected as f64 / self.frames as f64
            } else {
                0.0
            },
            offset_m: Distribution::of(&mut self.offsets),
            radius_m: Distribution::of(&mut self.radii),
            states: self.states,
            lane_found: self.lane_found,
            longest_no_lane: self.longest_no_lane,
            no_lane_stretches: self.no_lane_stretches,
            departures: self.departures,
        }
    }

    /// Give the previous frame its duration.
    fn account(&mut self, p: Prev, dt: f64) {
        self.duration_s += dt;
        if let Some(s) = p.status {
            self.state_mut(s).seconds += dt;
        }
        if !shows_lane(p.status) {
            if let Some(run) = self.no_lane_now.as_mut() {
                run.seconds += dt;
            }
        }
        if p.warned {
            self.departures.seconds += dt;
        }
    }

    fn close_no_lane(&mut self) {
        if let Some(run) = self.no_lane_now.take() {
            self.no_lane_stretches += 1;
            if self.longest_no_lane.is_none_or(|l| run.frames > l.frames) {
                self.longest_no_lane = Some(run);
            }
        }
    }

    fn state_mut(&mut self, s: TrackStatus) -> &mut StateTime {
        match s {
            TrackStatus::Acquiring => &mut self.states.acquiring,
            TrackStatus::Tracking => &mut self.states.tracking,
            TrackStatus::Coasting => &mut self.states.coasting,
            TrackStatus::Lost => &mut self.states.lost,
        }
    }
}

/// Whether a frame in this state shows a lane (green or amber).
fn shows_lane(status: Option<TrackStatus>) -> bool {
    status.is_some_and(TrackStatus::shows_lane)
}

impl FrameSink for LaneStats {
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        self.add(record);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_between_ranks() {
        let mut v: Vec<f64> = (0..=100).rev().map(f64::from).collect();
        let d = Distribution::of(&mut v).unwrap();
        assert_eq!((d.p5, d.p50, d.p95, d.mean), (5.0, 50.0, 95.0, 50.0));
        let d = Distribution::of(&mut [1.0, 2.0]).unwrap();
        assert_eq!((d.p5, d.p50, d.p95), (1.05, 1.5, 1.95));
        assert_eq!(Distribution::of(&mut []), None);
    }

    /// Records at 10 fps with these statuses (`L` lost, `T` tracking, `A` acquiring, `C`
    /// coasting).
    fn records(states: &str) -> Vec<FrameRecord> {
        states
            .chars()
            .enumerate()
            .map(|(i, c)| {
                let mut r = FrameRecord::new(i as u64, i as f64 * 0.1);
                r.status = Some(match c {
                    'A' => TrackStatus::Acquiring,
                    'T' => TrackStatus::Tracking,
                    'C' => TrackStatus::Coasting,
                    _ => TrackStatus::Lost,
                });
                r.detected = c == 'T';
                if c != 'L' {
                    r.offset_m = Some(i as f64);
                }
                r
            })
            .collect()
    }

    #[test]
    fn dropped_frames_count_neither_for_nor_against_the_lane() {
        // Every other frame of "TTTTTT" dropped: the same as three tracked frames 0.2 s apart.
        let mut s = LaneStats::new();
        for r in records("TTTTTT") {
            let r = if r.frame % 2 == 1 {
                FrameRecord::dropped(r.frame, r.pts_s)
            } else {
                r
            };
            s.frame(&r).unwrap();
        }
        let sum = s.finish();
        assert_eq!((sum.frames, sum.detected_frames), (3, 3));
        assert_eq!(sum.detection_rate, 1.0);
        assert!(sum.longest_no_lane.is_none(), "{sum:?}");
    }

    #[test]
    fn states_time_and_stretches_without_a_lane() {
        let mut s = LaneStats::new();
        for r in records("AATTTLLCLLLT") {
            s.frame(&r).unwrap();
        }
        let sum = s.finish();
        assert_eq!(sum.frames, 12);
        assert_eq!(sum.detected_frames, 4);
        assert!((sum.duration_s - 1.2).abs() < 1e-9);
        assert_eq!(sum.states.lost.frames, 5);
        assert!((sum.states.lost.seconds - 0.5).abs() < 1e-9);
        assert!((sum.states.lost.fraction - 5.0 / 12.0).abs() < 1e-9);
        // AA, LL and LLL: acquiring counts as much as lost, no lane is shown in either.
        assert_eq!(sum.no_lane_stretches, 3);
        assert!(sum.lane_found);
        let l = sum.longest_no_lane.unwrap();
        assert_eq!((l.frames, l.start_frame), (3, 8));
        assert!((l.seconds - 0.3).abs() < 1e-9 && (l.start_s - 0.8).abs() < 1e-9);
        let total: f64 = [
            sum.states.acquiring,
            sum.states.tracking,
            sum.states.coasting,
            sum.states.lost,
        ]
        .iter()
        .map(|t| t.fraction)
        .sum();
        assert!((total - 1.0).abs() < 1e-9);
        assert_eq!(sum.offset_m.unwrap().frames, 7);
        let line = sum.one_line();
        assert!(
            line.starts_with(
                "detected 33%, tracking 33%, coasting 8%, acquiring 17%, lost 42% (longest \
                 without a lane 0.3 s from 0.8 s)"
            ),
            "{line}"
        );
    }

    #[test]
    fn a_run_that_ends_lost_counts_its_last_stretch() {
        let mut s = LaneStats::new();
        for r in records("TLLLL") {
            s.add(&r);
        }
        let l = s.finish().longest_no_lane.unwrap();
        assert_eq!((l.frames, l.start_frame), (4, 1));
        assert!((l.seconds - 0.4).abs() < 1e-9);
    }

    #[test]
    fn a_run_that_never_shows_a_lane_says_so() {
        // All-black or noise frames: the tracker acquires forever and never confirms a lane.
        let mut s = LaneStats::new();
        for r in records("AAAAAA") {
            s.add(&r);
        }
        let sum = s.finish();
        assert!(!sum.lane_found);
        let l = sum.longest_no_lane.unwrap();
        assert_eq!((l.frames, l.start_frame), (6, 0));
        assert!(
            sum.one_line().starts_with("no lane found: "),
            "{}",
            sum.one_line()
        );
    }

    #[test]
    fn a_held_warning_counts_once() {
        let mut s = LaneStats::new();
        for (i, d) in [
            None,
            Some(Side::Right),
            Some(Side::Right),
            None,
            Some(Side::Left),
        ]
        .into_iter()
        .enumerate()
        {
            let mut r = FrameRecord::new(i as u64, i as f64 * 0.1);
            r.departure = d;
            s.add(&r);
        }
        let d = s.finish().departures;
        assert_eq!((d.left, d.right), (1, 1));
        assert!((d.seconds - 0.3).abs() < 1e-9);
    }
}
