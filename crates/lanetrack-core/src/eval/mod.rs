//! Scoring a pipeline report against ground truth (`lanetrack eval`).
//!
//! Frames are matched by index. A truth frame without a report line, or with `detected: false`,
//! counts as a miss everywhere (no offset error is taken from it, its lines are false
//! negatives, its lane area is unfound); frames only one side has are listed in the summary.
//! Lane points are scored by [`tusimple`] and the lane area by [`area`], both over plain
//! [`tusimple::LaneSet`]s, so a TuSimple label file can be scored through the same functions.

pub mod area;
pub mod culane;
pub mod culane_files;
pub mod culane_score;
mod error;
pub mod paint;
pub mod predictions;
pub mod records;
pub mod reliability;
pub mod still_run;
pub mod still_view;
pub mod stills;
pub mod tusimple;

pub use error::EvalError;

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use serde::Serialize;

use area::{AreaCounts, PixelScores};
use records::{read_jsonl, ReportRecord, TruthFrame};
use reliability::{Reliability, ReliabilityBin};
use tusimple::{LaneCounts, TusimpleParams};

use crate::stats::{lower_median as median, percentile_abs};

/// Radii above this are "straight enough" to leave out of the relative radius error, where a
/// tiny curvature error would otherwise become a huge relative one.
pub const RADIUS_SCORED_BELOW_M: f64 = 2000.0;

/// TuSimple rates over all frames.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TusimpleScores {
    pub accuracy: f64,
    pub fp: f64,
    #[serde(rename = "fn")]
    pub fn_rate: f64,
    pub counts: LaneCounts,
}

/// Everything `lanetrack eval` reports. Errors are `null` when no frame could be scored.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalSummary {
    pub frames_truth: usize,
    pub frames_report: usize,
    /// Truth frames with no report line (scored as misses).
    pub missing_in_report: Vec<u64>,
    /// Report lines whose frame is not in the truth (not scored).
    pub extra_in_report: Vec<u64>,
    /// Frames reported more than once (the last line is scored).
    pub duplicate_in_report: Vec<u64>,
    /// Fraction of truth frames the report marks `detected`.
    pub detection_rate: f64,
    /// Frames with a detected offset, over which the offset and curvature errors are taken.
    pub frames_measured: usize,
    pub offset_rms_m: Option<f64>,
    pub offset_p95_m: Option<f64>,
    /// Mean signed error (report − truth): a bias the RMS hides.
    pub offset_mean_m: Option<f64>,
    /// Curvature = 1/radius, 0 for a `null` radius.
    pub curvature_rms_per_m: Option<f64>,
    pub curvature_p95_per_m: Option<f64>,
    /// Median of |r_report − r_true| / |r_true| over measured frames with |r_true| below
    /// [`RADIUS_SCORED_BELOW_M`]; a `null` reported radius is an infinite error.
    pub radius_rel_err_median: Option<f64>,
    pub radius_frames: usize,
    pub lane_width_rms_m: Option<f64>,
    pub tusimple: TusimpleScores,
    pub pixel: PixelScores,
    pub pixel_counts: AreaCounts,
    /// Frames binned by the confidence they were shown with, and the share of each bin that
    /// was right as a whole (see [`reliability`]). Frames without a report line are left out.
    pub reliability: Vec<ReliabilityBin>,
    /// The share right of the frames shown with confidence at least 0.9 (`None` if none were).
    pub correct_share_confident: Option<f64>,
}

/// The confidence from which a frame claims to be right.
pub const CONFIDENT: f64 = 0.9;

fn rms(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt())
}

fn mean(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

fn curvature(radius: Option<f64>) -> f64 {
    radius
        .filter(|r| r.is_finite() && *r != 0.0)
        .map_or(0.0, |r| 1.0 / r)
}

/// Score `report` against `truth`.
pub fn evaluate(report: &[ReportRecord], truth: &[TruthFrame]) -> EvalSummary {
    let params = TusimpleParams::default();
    let mut by_frame: BTreeMap<u64, &ReportRecord> = BTreeMap::new();
    let mut duplicate_in_report = Vec::new();
    for r in report {
        if by_frame.insert(r.frame, r).is_some() {
            duplicate_in_report.push(r.frame);
        }
    }
    let truth_frames: std::collections::BTreeSet<u64> = truth.iter().map(|t| t.frame).collect();
    let extra_in_report = by_frame
        .keys()
        .filter(|f| !truth_frames.contains(f))
        .copied()
        .collect();

    let mut missing_in_report = Vec::new();
    let (mut detected, mut offset_err, mut curv_err, mut radius_err, mut width_err) =
        (0usize, Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut lanes = LaneCounts::default();
    let mut pixels = AreaCounts::default();
    let mut reliability = Reliability::default();
    for t in truth {
        let truth_set = t.lane_set();
        let truth_area = area::lane_area(&truth_set);
        let Some(r) = by_frame.get(&t.frame) else {
            missing_in_report.push(t.frame);
            lanes.add(&tusimple::score_lanes(
                &Default::default(),
                &truth_set,
                &params,
            ));
            pixels.add(&area::compare(
                &Default::default(),
                &truth_area,
                t.image_width,
            ));
            continue;
        };
        let pred_set = r.lane_set();
        let counts = tusimple::score_lanes(&pred_set, &truth_set, &params);
        lanes.add(&counts);
        reliability.add(r.confidence.unwrap_or(0.0), &counts);
        // The lane area is scored at the truth's rows so both polygons have the same vertices'
        // rows even when the report samples elsewhere.
        let pred_on_truth_rows = tusimple::LaneSet {
            h_samples: truth_set.h_samples.clone(),
            lanes: (0..pred_set.lanes.len().min(2))
                .map(|i| {
                    pred_set
                        .resampled(i, &truth_set.h_samples)
                        .into_iter()
                        .map(|x| x.unwrap_or(-2.0))
                        .collect()
                })
                .collect(),
        };
        pixels.add(&area::compare(
            &area::within_labelled_rows(&area::lane_area(&pred_on_truth_rows), &truth_area),
            &truth_area,
            t.image_width,
        ));
        if !r.detected {
            continue;
        }
        detected += 1;
        let Some(offset) = r.offset_m else { continue };
        offset_err.push(offset - t.offset_m);
        curv_err.push(curvature(r.radius_m) - curvature(t.radius_m));
        if let Some(rt) = t.radius_m.filter(|r| r.abs() < RADIUS_SCORED_BELOW_M) {
            let rp = r.radius_m.unwrap_or(f64::INFINITY);
            radius_err.push((rp - rt).abs() / rt.abs());
        }
        if let (Some(wp), Some(wt)) = (r.lane_width_m, t.lane_width_m) {
            width_err.push(wp - wt);
        }
    }
    let (accuracy, fp, fn_rate) = lanes.rates();
    EvalSummary {
        frames_truth: truth.len(),
        frames_report: report.len(),
        missing_in_report,
        extra_in_report,
        duplicate_in_report,
        detection_rate: if truth.is_empty() {
            0.0
        } else {
            detected as f64 / truth.len() as f64
        },
        frames_measured: offset_err.len(),
        offset_rms_m: rms(&offset_err),
        offset_p95_m: percentile_abs(&offset_err, 95.0),
        offset_mean_m: mean(&offset_err),
        curvature_rms_per_m: rms(&curv_err),
        curvature_p95_per_m: percentile_abs(&curv_err, 95.0),
        radius_rel_err_median: median(&radius_err).filter(|m| m.is_finite()),
        radius_frames: radius_err.len(),
        lane_width_rms_m: rms(&width_err),
        tusimple: TusimpleScores {
            accuracy,
            fp,
            fn_rate,
            counts: lanes,
        },
        pixel: pixels.scores(),
        pixel_counts: pixels,
        reliability: reliability.bins(),
        correct_share_confident: reliability.correct_share_from(CONFIDENT),
    }
}

/// Read both files and score them.
///
/// # Errors
/// [`EvalError`] if a file cannot be read or parsed, or the truth is empty.
pub fn evaluate_files(report: &Path, truth: &Path) -> Result<EvalSummary, EvalError> {
    let r: Vec<ReportRecord> = read_jsonl(report)?;
    let t: Vec<TruthFrame> = read_jsonl(truth)?;
    if t.is_empty() {
        return Err(EvalError::EmptyTruth(truth.to_path_buf()));
    }
    Ok(evaluate(&r, &t))
}

/// Write the summary as pretty JSON.
///
/// # Errors
/// [`EvalError::Write`] if the file cannot be written.
/// Written beside the target and renamed, so a failed write leaves nothing that looks complete.
pub fn write_json<T: Serialize>(summary: &T, path: &Path) -> Result<(), EvalError> {
    let write_err = |source| EvalError::Write {
        path: path.to_path_buf(),
        source,
    };
    let text = serde_json::to_string_pretty(summary).map_err(|e| write_err(e.into()))?;
    let pending = crate::output::PendingFile::new(path).map_err(|e| write_err(e.source))?;
    std::fs::write(pending.temp_path(), text + "\n").map_err(write_err)?;
    pending
        .commit()
        .map(|_| ())
        .map_err(|e| write_err(e.source))
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "n/a".to_string(), |v| format!("{v:.digits$}"))
}

fn list(frames: &[u64]) -> String {
    const SHOWN: usize = 10;
    let mut s: Vec<String> = frames.iter().take(SHOWN).map(u64::to_string).collect();
    if frames.len() > SHOWN {
        s.push(format!("... ({} in all)", frames.len()));
    }
    s.join(", ")
}

impl fmt::Display for EvalSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "frames: {} truth, {} report",
            self.frames_truth, self.frames_report
        )?;
        if !self.missing_in_report.is_empty() {
            writeln!(f, "  missing in report: {}", list(&self.missing_in_report))?;
        }
        if !self.extra_in_report.is_empty() {
            writeln!(f, "  not in truth: {}", list(&self.extra_in_report))?;
        }
        if !self.duplicate_in_report.is_empty() {
            writeln!(f, "  reported twice: {}", list(&self.duplicate_in_report))?;
        }
        writeln!(f, "detection rate:   {:.3}", self.detection_rate)?;
        writeln!(
            f,
            "offset error:     rms {} m, p95 {} m, mean {} m ({} frames)",
            opt(self.offset_rms_m, 3),
            opt(self.offset_p95_m, 3),
            opt(self.offset_mean_m, 3),
            self.frames_measured
        )?;
        writeln!(
            f,
            "curvature error:  rms {} 1/m, p95 {} 1/m",
            opt(self.curvature_rms_per_m, 6),
            opt(self.curvature_p95_per_m, 6)
        )?;
        writeln!(
            f,
            "radius rel. err:  median {} (|r| < {} m, {} frames)",
            opt(self.radius_rel_err_median, 3),
            RADIUS_SCORED_BELOW_M,
            self.radius_frames
        )?;
        writeln!(
            f,
            "lane width error: rms {} m",
            opt(self.lane_width_rms_m, 3)
        )?;
        let t = &self.tusimple;
        writeln!(
            f,
            "TuSimple:         accuracy {:.3}, FP {:.3}, FN {:.3}",
            t.accuracy, t.fp, t.fn_rate
        )?;
        let p = &self.pixel;
        writeln!(
            f,
            "lane area:        precision {:.3}, recall {:.3}, F1 {:.3}, IoU {:.3}, Dice {:.3}",
            p.precision, p.recall, p.f1, p.iou, p.dice
        )?;
        let bins: Vec<String> = self
            .reliability
            .iter()
            .filter(|b| b.frames > 0)
            .map(|b| format!("{:.2}-{:.2}: {}/{}", b.from, b.to, b.correct, b.frames))
            .collect();
        write!(
            f,
            "reliability:      right/frames by confidence {} (>= {CONFIDENT}: {})",
            bins.join(", "),
            opt(self.correct_share_confident, 3)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_use_nearest_rank() {
        let xs: Vec<f64> = (1..=100).map(|i| -(i as f64)).collect();
        assert_eq!(percentile_abs(&xs, 95.0), Some(95.0));
        assert_eq!(percentile_abs(&[3.0], 95.0), Some(3.0));
        assert_eq!(percentile_abs(&[], 95.0), None);
        assert_eq!(median(&[1.0, 2.0, f64::INFINITY, f64::INFINITY]), Some(2.0));
    }
}

#[cfg(test)]
#[path = "tests.rs"]
mod scoring_tests;
