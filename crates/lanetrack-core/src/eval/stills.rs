//! Scoring the still-image detector on labelled pictures in the TuSimple format
//! (`lanetrack eval --tusimple LABELS --images DIR`).
//!
//! A label file has one JSON object per line: `raw_file` (the picture, relative to the images
//! directory), `h_samples` (rows) and `lanes` (x per row, negative where the line is absent).
//! Only the ego lane is scored, since that is all lanetrack finds: of the labelled lines, the
//! ones nearest the picture's centre column on each side at their lowest labelled point. The
//! detector is the one `lanetrack frame` runs (no tracker, no prior), its lines sampled at the
//! label's rows in the picture as given (lens distortion included), and the points are scored
//! by [`super::tusimple::score_lanes`] exactly as `eval --truth` scores video frames.

use std::io::BufRead;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::EvalError;
use super::still_run::{for_each_picture, SetViews, Tick};
use super::still_view::{StillsSetup, ViewMode, ViewNote};
use super::tusimple::{score_lanes, LaneCounts, LaneSet, TusimpleParams};
use super::TusimpleScores;

/// One line of a TuSimple label file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TusimpleLabel {
    pub raw_file: String,
    pub h_samples: Vec<u32>,
    pub lanes: Vec<Vec<f64>>,
}

impl TusimpleLabel {
    /// What makes a label unusable, if anything.
    fn problem(&self) -> Option<String> {
        if self.raw_file.trim().is_empty() {
            return Some("empty raw_file".into());
        }
        if self.h_samples.windows(2).any(|w| w[0] >= w[1]) {
            return Some("h_samples are not strictly increasing".into());
        }
        for (i, lane) in self.lanes.iter().enumerate() {
            if lane.len() != self.h_samples.len() {
                return Some(format!(
                    "lane {i} has {} points (expected {}, one per h_samples row)",
                    lane.len(),
                    self.h_samples.len()
                ));
            }
            if let Some(x) = lane.iter().find(|x| !x.is_finite()) {
                return Some(format!("lane {i} has a non-finite x {x}"));
            }
        }
        None
    }

    /// The two ego lines `[left, right]` in TuSimple layout (all `-2` where a side has no line).
    pub fn ego_lines(&self, image_width: u32) -> LaneSet {
        let centre = (image_width as f64 - 1.0) / 2.0;
        // Each line's x at its lowest labelled row: where it is nearest the car.
        let bottom_x = |lane: &Vec<f64>| lane.iter().rev().copied().find(|&x| x >= 0.0);
        // (distance from the centre, lane index) of the best line on each side.
        let mut left: Option<(f64, usize)> = None;
        let mut right: Option<(f64, usize)> = None;
        for (i, lane) in self.lanes.iter().enumerate() {
            let Some(x) = bottom_x(lane) else { continue };
            let d = (x - centre).abs();
            let side = if x < centre { &mut left } else { &mut right };
            if side.is_none_or(|(best, _)| d < best) {
                *side = Some((d, i));
            }
        }
        let absent = vec![-2.0; self.h_samples.len()];
        let pick =
            |s: Option<(f64, usize)>| s.map_or(absent.clone(), |(_, i)| self.lanes[i].clone());
        LaneSet {
            h_samples: self.h_samples.clone(),
            lanes: vec![pick(left), pick(right)],
        }
    }
}

/// Read a label file, checking every line.
///
/// # Errors
/// [`EvalError::Read`], [`EvalError::Parse`] or [`EvalError::Label`] naming the file and line;
/// [`EvalError::EmptyTruth`] for a file without labels.
pub fn read_labels(path: &Path) -> Result<Vec<TusimpleLabel>, EvalError> {
    let read_err = |source| EvalError::Read {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(read_err)?;
    let mut out = Vec::new();
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(read_err)?;
        if line.trim().is_empty() {
            continue;
        }
        let label: TusimpleLabel =
            serde_json::from_str(&line).map_err(|source| EvalError::Parse {
                path: path.to_path_buf(),
                line: i + 1,
                source,
            })?;
        if let Some(reason) = label.problem() {
            return Err(EvalError::Label {
                path: path.to_path_buf(),
                line: i + 1,
                reason,
            });
        }
        out.push(label);
    }
    if out.is_empty() {
        return Err(EvalError::EmptyTruth(path.to_path_buf()));
    }
    Ok(out)
}

/// One picture's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StillScore {
    pub raw_file: String,
    /// The detector's checks passed (only then are its lines scored).
    pub detected: bool,
    /// Why not, when not.
    pub rejection: Option<String>,
    pub counts: LaneCounts,
    /// The scored ego lines and the detector's, at the label's rows.
    pub truth: LaneSet,
    pub lanes: Vec<Vec<f64>>,
}

/// The scores of a label file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StillsSummary {
    pub images: usize,
    pub detection_rate: f64,
    pub tusimple: TusimpleScores,
    /// Where the view came from, and (one set view) how it was found.
    pub view: ViewMode,
    pub views: Vec<ViewNote>,
    pub per_image: Vec<StillScore>,
}

impl std::fmt::Display for StillsSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        super::still_view::write_view_lines(f, self.view, &self.views)?;
        writeln!(f, "images:           {}", self.images)?;
        writeln!(f, "detection rate:   {:.3}", self.detection_rate)?;
        let t = &self.tusimple;
        write!(
            f,
            "TuSimple (ego):   accuracy {:.3}, FP {:.3}, FN {:.3}",
            t.accuracy, t.fp, t.fn_rate
        )
    }
}

/// Run the still detector on every labelled picture under `images` and score its ego lines.
/// The pictures are one camera: without a configured view, one is estimated from a spread of
/// them together (`setup.view`); pictures of another size get views of their own.
///
/// # Errors
/// The label file's errors, [`EvalError::Image`] naming a picture that is missing or cannot be
/// decoded, [`EvalError::Lane`] if the configuration does not fit a picture.
pub fn evaluate_stills(
    labels: &Path,
    images: &Path,
    setup: &StillsSetup,
    tick: Option<Tick<'_>>,
) -> Result<StillsSummary, EvalError> {
    let labels = read_labels(labels)?;
    let paths: Vec<PathBuf> = labels.iter().map(|l| images.join(&l.raw_file)).collect();
    let views = SetViews::estimate(setup, &vec![(String::new(), paths.clone())])?;
    let params = TusimpleParams::default();
    let per_image = for_each_picture(setup, &views, labels.len(), tick, |runner, i| {
        let label = &labels[i];
        let d = runner.detect("", &paths[i], |_, _| label.h_samples.clone())?;
        let truth = label.ego_lines(d.width as u32);
        let pred = LaneSet {
            h_samples: label.h_samples.clone(),
            lanes: d.lines.clone(),
        };
        Ok(StillScore {
            raw_file: label.raw_file.clone(),
            detected: d.detected,
            rejection: d.rejection,
            counts: score_lanes(&pred, &truth, &params),
            truth,
            lanes: d.lines,
        })
    })?;
    let mut total = LaneCounts::default();
    for s in &per_image {
        total.add(&s.counts);
    }
    let (accuracy, fp, fn_rate) = total.rates();
    let detected = per_image.iter().filter(|s| s.detected).count();
    Ok(StillsSummary {
        images: per_image.len(),
        detection_rate: detected as f64 / per_image.len() as f64,
        tusimple: TusimpleScores {
            accuracy,
            fp,
            fn_rate,
            counts: total,
        },
        view: setup.view,
        views: views.notes,
        per_image,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn label(lanes: Vec<Vec<f64>>) -> TusimpleLabel {
        TusimpleLabel {
            raw_file: "a.png".into(),
            h_samples: vec![100, 110, 120],
            lanes,
        }
    }

    #[test]
    fn ego_lines_are_the_nearest_on_each_side_at_the_bottom() {
        // Width 101: centre column 50. Lane 2 crosses to the right at the bottom.
        let l = label(vec![
            vec![10.0, 12.0, 14.0],
            vec![30.0, 35.0, 40.0],
            vec![45.0, 50.0, 55.0],
            vec![70.0, 80.0, -2.0],
            vec![90.0, 95.0, 99.0],
        ]);
        let ego = l.ego_lines(101);
        assert_eq!(ego.lanes[0], l.lanes[1]);
        assert_eq!(ego.lanes[1], l.lanes[2]);
        // No line on the right: that side is absent, not borrowed from the left.
        let ego = label(vec![vec![10.0, 12.0, 14.0]]).ego_lines(101);
        assert_eq!(ego.lanes[1], vec![-2.0; 3]);
    }

    #[test]
    fn bad_labels_name_the_line_and_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("labels.json");
        let good = r#"{"raw_file":"a.png","h_samples":[1,2],"lanes":[[1,2]]}"#;
        std::fs::write(
            &p,
            format!(
                "{good}\n{}\n",
                r#"{"raw_file":"b.png","h_samples":[1,2],"lanes":[[1]]}"#
            ),
        )
        .unwrap();
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(
            e.contains("line 2") && e.contains("lane 0 has 1 points"),
            "{e}"
        );
        std::fs::write(&p, format!("{good}\nnot json\n")).unwrap();
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
        std::fs::write(&p, "").unwrap();
        assert!(matches!(read_labels(&p), Err(EvalError::EmptyTruth(_))));
    }

    #[test]
    fn a_missing_picture_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("labels.json");
        std::fs::write(
            &p,
            r#"{"raw_file":"clips/missing.png","h_samples":[1,2],"lanes":[[1,2]]}"#,
        )
        .unwrap();
        let setup = StillsSetup::new(crate::lane::LaneConfig::default());
        let e = evaluate_stills(&p, dir.path(), &setup, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing.png"), "{e}");
    }
}
