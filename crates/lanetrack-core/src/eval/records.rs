//! The two inputs of `lanetrack eval`: the pipeline's per-frame report and the ground truth,
//! one JSON object per line, read leniently (unknown fields are ignored).

use std::io::BufRead;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::error::EvalError;
use super::tusimple::LaneSet;
use crate::synth::TruthRecord;
use crate::track::TrackStatus;

/// One line of the pipeline's report. Only `frame` is required: a report that leaves out a
/// measurement simply scores as not having made it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReportRecord {
    pub frame: u64,
    #[serde(default)]
    pub pts_s: Option<f64>,
    #[serde(default)]
    pub detected: bool,
    /// Signed like the truth (positive = bending right); `null` = straight or unknown.
    #[serde(default)]
    pub radius_m: Option<f64>,
    /// Positive = vehicle right of the lane centre.
    #[serde(default)]
    pub offset_m: Option<f64>,
    #[serde(default)]
    pub lane_width_m: Option<f64>,
    #[serde(default)]
    pub h_samples: Vec<u32>,
    /// `[left line, right line]` x per `h_samples` row, negative where not found.
    #[serde(default)]
    pub lanes: Vec<Vec<f64>>,
    /// The tracker's state (`acquiring`, `tracking`, `coasting`, `lost`), if the report has one.
    #[serde(default)]
    pub status: Option<TrackStatus>,
    /// The tracker's confidence (0 to 1), if the report has one.
    #[serde(default)]
    pub confidence: Option<f64>,
}

/// What eval needs of one truth frame; a [`TruthRecord`] line parses into it, and so could any
/// other truth source with the same field names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthFrame {
    pub frame: u64,
    #[serde(default)]
    pub pts_s: f64,
    /// `null` = straight.
    pub radius_m: Option<f64>,
    pub offset_m: f64,
    #[serde(default)]
    pub lane_width_m: Option<f64>,
    /// Width of the image the lanes are in, to clip the lane area; unknown = no clipping.
    #[serde(default)]
    pub image_width: Option<u32>,
    pub h_samples: Vec<u32>,
    pub lanes: Vec<Vec<f64>>,
}

impl TruthFrame {
    pub fn lane_set(&self) -> LaneSet {
        LaneSet {
            h_samples: self.h_samples.clone(),
            lanes: self.lanes.clone(),
        }
    }
}

impl ReportRecord {
    /// The lines this frame shows. With a tracker status, the lane drawn is scored whenever the
    /// track is not lost (the tracker carries the lane through frames whose own measurement
    /// failed its checks, and that is what the user sees); without one, only detected frames'.
    pub fn lane_set(&self) -> LaneSet {
        let shown = match self.status {
            Some(s) => s != TrackStatus::Lost,
            None => self.detected,
        };
        LaneSet {
            h_samples: self.h_samples.clone(),
            lanes: if shown {
                self.lanes.clone()
            } else {
                Vec::new()
            },
        }
    }
}

impl From<&TruthRecord> for TruthFrame {
    fn from(t: &TruthRecord) -> Self {
        TruthFrame {
            frame: t.frame,
            pts_s: t.pts_s,
            radius_m: t.radius_m,
            offset_m: t.offset_m,
            lane_width_m: Some(t.lane_width_m),
            image_width: Some(t.image_width),
            h_samples: t.h_samples.clone(),
            lanes: t.lanes.clone(),
        }
    }
}

/// Read a JSON-lines file; blank lines are skipped.
///
/// # Errors
/// [`EvalError::Read`] if the file cannot be read, [`EvalError::Parse`] naming the line that
/// does not parse.
pub fn read_jsonl<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, EvalError> {
    let file = std::fs::File::open(path).map_err(|source| EvalError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut out = Vec::new();
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|source| EvalError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        if line.trim().is_empty() {
            continue;
        }
        let rec = serde_json::from_str(&line).map_err(|source| EvalError::Parse {
            path: path.to_path_buf(),
            line: i + 1,
            source,
        })?;
        out.push(rec);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_lines_ignore_unknown_fields_and_default_missing_ones() {
        let r: ReportRecord =
            serde_json::from_str(r#"{"frame": 4, "detected": true, "fps_estimate": 29.9}"#)
                .unwrap();
        assert_eq!(r.frame, 4);
        assert!(r.detected && r.offset_m.is_none() && r.lanes.is_empty());
    }

    #[test]
    fn undetected_reports_have_no_lanes_to_score() {
        let r = ReportRecord {
            detected: false,
            h_samples: vec![10],
            lanes: vec![vec![5.0]],
            ..Default::default()
        };
        assert!(r.lane_set().lanes.is_empty());
        // A tracker holding the lane through the frame: its drawn lane is scored; a lost
        // track's is not.
        let held = ReportRecord {
            status: Some(TrackStatus::Coasting),
            ..r.clone()
        };
        assert_eq!(held.lane_set().lanes, vec![vec![5.0]]);
        let lost = ReportRecord {
            status: Some(TrackStatus::Lost),
            detected: true,
            ..r
        };
        assert!(lost.lane_set().lanes.is_empty());
    }

    #[test]
    fn bad_line_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.jsonl");
        std::fs::write(&p, "{\"frame\": 0}\n\n{\"frame\": \"x\"}\n").unwrap();
        let err = read_jsonl::<ReportRecord>(&p).unwrap_err().to_string();
        assert!(err.contains("r.jsonl") && err.contains("line 3"), "{err}");
    }
}
