//! The detector's lines in a benchmark's own prediction format, and a TuSimple predictions file
//! scored back (`eval --tusimple LABELS --score-predictions FILE`), so lanetrack's figures can be
//! checked with the benchmark's scripts and another detector's with lanetrack's scorer.
//!
//! TuSimple: one JSON object per picture, `raw_file`, `h_samples` (the label's rows), `lanes`
//! (x per row, `-2` where the line is absent; no lanes when nothing was detected) and `run_time`
//! (ms, which the official script requires; lanetrack does not time single pictures, so 0).

use std::collections::HashMap;
use std::io::{BufRead, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::error::EvalError;
use super::stills::{read_labels, StillsSummary};
use super::tusimple::{score_lanes, LaneCounts, LaneSet, TusimpleParams};
use super::TusimpleScores;

/// The x TuSimple writes where a line is absent.
const ABSENT: f64 = -2.0;

/// One line of a TuSimple predictions file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TusimplePrediction {
    pub raw_file: String,
    #[serde(default)]
    pub h_samples: Vec<u32>,
    pub lanes: Vec<Vec<f64>>,
    #[serde(default)]
    pub run_time: f64,
}

/// Write `summary`'s lines as a TuSimple predictions file at `path`.
///
/// # Errors
/// [`EvalError::Write`] naming the file.
pub fn write_tusimple(summary: &StillsSummary, path: &Path) -> Result<(), EvalError> {
    let write_err = |source| EvalError::Write {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(write_err)?;
    let mut out = std::io::BufWriter::new(file);
    for s in &summary.per_image {
        let p = TusimplePrediction {
            raw_file: s.raw_file.clone(),
            h_samples: s.truth.h_samples.clone(),
            lanes: s
                .lanes
                .iter()
                .map(|l| {
                    l.iter()
                        .map(|&x| if x >= 0.0 { x } else { ABSENT })
                        .collect()
                })
                .collect(),
            run_time: 0.0,
        };
        let line = serde_json::to_string(&p).map_err(|e| write_err(e.into()))?;
        writeln!(out, "{line}").map_err(write_err)?;
    }
    out.flush().map_err(write_err)
}

/// Read a TuSimple predictions file, keyed by `raw_file`.
///
/// # Errors
/// [`EvalError::Read`] or [`EvalError::Parse`] naming the file and line.
pub fn read_tusimple(path: &Path) -> Result<HashMap<String, TusimplePrediction>, EvalError> {
    let read_err = |source| EvalError::Read {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(read_err)?;
    let mut out = HashMap::new();
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(read_err)?;
        if line.trim().is_empty() {
            continue;
        }
        let p: TusimplePrediction =
            serde_json::from_str(&line).map_err(|source| EvalError::Parse {
                path: path.to_path_buf(),
                line: i + 1,
                source,
            })?;
        out.insert(p.raw_file.clone(), p);
    }
    Ok(out)
}

/// Score the predictions file `preds` against the label file `labels` as `eval --tusimple`
/// scores the detector: the labels' ego lines, at the labels' rows. A labelled picture with no
/// prediction scores as nothing found. The pictures under `images` are only read for their
/// width (which side of the centre a line is on).
///
/// # Errors
/// Either file's errors; [`EvalError::Image`] for a picture whose size cannot be read.
pub fn score_tusimple(
    labels: &Path,
    preds: &Path,
    images: &Path,
) -> Result<TusimpleScores, EvalError> {
    let labels = read_labels(labels)?;
    let preds = read_tusimple(preds)?;
    let params = TusimpleParams::default();
    let mut total = LaneCounts::default();
    for label in &labels {
        let picture = images.join(&label.raw_file);
        let (w, _) = image::image_dimensions(&picture).map_err(|source| EvalError::Image {
            path: picture.clone(),
            source,
        })?;
        let truth = label.ego_lines(w);
        let pred = preds
            .get(&label.raw_file)
            .map_or_else(LaneSet::default, |p| {
                LaneSet {
                    // A file without rows is read at the label's (as the official script does).
                    h_samples: if p.h_samples.is_empty() {
                        label.h_samples.clone()
                    } else {
                        p.h_samples.clone()
                    },
                    lanes: p.lanes.clone(),
                }
            });
        total.add(&score_lanes(&pred, &truth, &params));
    }
    let (accuracy, fp, fn_rate) = total.rates();
    Ok(TusimpleScores {
        accuracy,
        fp,
        fn_rate,
        counts: total,
    })
}
