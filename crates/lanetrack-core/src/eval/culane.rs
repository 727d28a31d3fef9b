//! Scoring the still-image detector on a CULane-format set (`lanetrack eval --culane LIST
//! --images ROOT`): every picture of the lists measured by the detector TuSimple's scorer runs
//! ([`super::still_run`]), its two lines read every 10 rows from the bottom of the picture, and
//! scored against all of the picture's labelled lanes as CULane's toolkit scores
//! ([`super::culane_score`]). lanetrack finds only the ego lane's two lines, so on CULane's own
//! labels (up to four lanes) its recall is at most the share of labelled lanes that are those.
//!
//! CULane's folders are drives, each its own camera and mount: without a configured view, one
//! is estimated per folder from its pictures together.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::culane_files::{lines_path, polyline_from_rows, read_lines, read_list, write_lines};
use super::culane_score::{score_picture, CulaneCounts};
use super::error::EvalError;
use super::still_run::{for_each_picture, Groups, SetViews, Tick};
use super::still_view::{StillsSetup, ViewMode, ViewNote};

/// The rows lanetrack's lines are read at: every 10th from the bottom one, as CULane labels.
const ROW_STEP: usize = 10;

/// CULane's figures for a set of pictures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CulaneScores {
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
    pub counts: CulaneCounts,
}

impl From<CulaneCounts> for CulaneScores {
    fn from(counts: CulaneCounts) -> Self {
        let (precision, recall, f1) = counts.rates();
        CulaneScores {
            precision,
            recall,
            f1,
            counts,
        }
    }
}

/// One picture's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CulanePicture {
    pub raw_file: String,
    pub detected: bool,
    /// Why not, when not.
    pub rejection: Option<String>,
    pub truth_lanes: usize,
    pub counts: CulaneCounts,
}

/// The scores of one list file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CulaneList {
    pub list: PathBuf,
    pub images: usize,
    pub culane: CulaneScores,
}

/// The scores of the lists, each and together (a picture in several lists counts once).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CulaneSummary {
    pub images: usize,
    pub detection_rate: f64,
    pub culane: CulaneScores,
    pub lists: Vec<CulaneList>,
    /// Where the view came from (`None`: predictions scored, nothing measured).
    pub view: Option<ViewMode>,
    pub views: Vec<ViewNote>,
    pub per_image: Vec<CulanePicture>,
}

impl std::fmt::Display for CulaneSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.view == Some(ViewMode::Set) {
            let found = self.views.iter().filter(|v| v.error.is_none()).count();
            writeln!(
                f,
                "view:             one per folder, from its pictures together: {found} of {} \
                 folders (the others each picture's own)",
                self.views.len()
            )?;
            for v in self.views.iter().filter(|v| v.error.is_some()).take(5) {
                writeln!(f, "  {v}")?;
            }
        } else if let Some(mode) = self.view {
            super::still_view::write_view_lines(f, mode, &self.views)?;
        }
        writeln!(f, "images:           {}", self.images)?;
        writeln!(f, "detection rate:   {:.3}", self.detection_rate)?;
        if self.lists.len() > 1 {
            for l in &self.lists {
                let c = &l.culane;
                writeln!(
                    f,
                    "  {}: {} images, precision {:.3}, recall {:.3}, F1 {:.3}",
                    l.list.display(),
                    l.images,
                    c.precision,
                    c.recall,
                    c.f1
                )?;
            }
        }
        let c = &self.culane;
        write!(
            f,
            "CULane (IoU 0.5): precision {:.3}, recall {:.3}, F1 {:.3} (TP {}, FP {}, FN {})",
            c.precision, c.recall, c.f1, c.counts.tp, c.counts.fp, c.counts.fn_
        )
    }
}

/// The pictures of `rels` grouped by folder, in order of first appearance.
fn folders(rels: &[String], root: &Path) -> (Groups, Vec<String>) {
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut groups: Groups = Vec::new();
    let mut group_of = Vec::with_capacity(rels.len());
    for rel in rels {
        let folder = rel.rsplit_once('/').map_or("", |(d, _)| d).to_string();
        let i = *index.entry(folder.clone()).or_insert_with(|| {
            groups.push((folder.clone(), Vec::new()));
            groups.len() - 1
        });
        groups[i].1.push(root.join(rel));
        group_of.push(folder);
    }
    (groups, group_of)
}

/// A list file and the indices of its pictures among the set's.
type ListIndex = (PathBuf, Vec<usize>);

/// The pictures of `lists` (each once, in order of first appearance) and, per list, the
/// indices of its pictures.
fn gather(lists: &[PathBuf]) -> Result<(Vec<String>, Vec<ListIndex>), EvalError> {
    let mut per_list = Vec::with_capacity(lists.len());
    let mut rels: Vec<String> = Vec::new();
    let mut seen: HashMap<String, usize> = HashMap::new();
    for list in lists {
        let mut idx = Vec::new();
        for rel in read_list(list)? {
            let i = *seen.entry(rel.clone()).or_insert_with(|| {
                rels.push(rel);
                rels.len() - 1
            });
            idx.push(i);
        }
        per_list.push((list.clone(), idx));
    }
    Ok((rels, per_list))
}

/// The summary of scored pictures: each list's sums and the whole set's.
fn summarise(
    per_list: Vec<ListIndex>,
    per_image: Vec<CulanePicture>,
    view: Option<ViewMode>,
    views: Vec<ViewNote>,
) -> CulaneSummary {
    let sum = |idx: &mut dyn Iterator<Item = usize>| {
        let mut c = CulaneCounts::default();
        idx.for_each(|i| c.add(&per_image[i].counts));
        c
    };
    let lists = per_list
        .into_iter()
        .map(|(list, idx)| CulaneList {
            list,
            images: idx.len(),
            culane: sum(&mut idx.into_iter()).into(),
        })
        .collect();
    let detected = per_image.iter().filter(|p| p.detected).count();
    CulaneSummary {
        images: per_image.len(),
        detection_rate: detected as f64 / per_image.len().max(1) as f64,
        culane: sum(&mut (0..per_image.len())).into(),
        lists,
        view,
        views,
        per_image,
    }
}

/// Run the still detector on every picture of `lists` under `root` and score it as CULane
/// does; with `predictions`, also write its lines there as `.lines.txt` files laid out as the
/// pictures are.
///
/// # Errors
/// A list's or a label file's errors (naming the file and line), [`EvalError::Image`] naming
/// a picture that is missing or cannot be decoded, [`EvalError::Write`] for a predictions file.
pub fn evaluate_culane(
    lists: &[PathBuf],
    root: &Path,
    setup: &StillsSetup,
    predictions: Option<&Path>,
    tick: Option<Tick<'_>>,
) -> Result<CulaneSummary, EvalError> {
    let (rels, per_list) = gather(lists)?;
    let (groups, group_of) = folders(&rels, root);
    let views = SetViews::estimate(setup, &groups)?;
    let per_image = for_each_picture(setup, &views, rels.len(), tick, |runner, i| {
        let picture = root.join(&rels[i]);
        let truth = read_lines(&lines_path(&picture))?;
        let rows_of =
            |_: usize, h: usize| (0..h).rev().step_by(ROW_STEP).map(|r| r as u32).collect();
        let d = runner.detect(&group_of[i], &picture, rows_of)?;
        let rows: Vec<u32> = rows_of(d.width, d.height);
        let pred: Vec<_> = d
            .lines
            .iter()
            .map(|xs| polyline_from_rows(&rows, xs))
            .filter(|l| l.len() >= 2)
            .collect();
        if let Some(dir) = predictions {
            write_lines(&lines_path(&dir.join(&rels[i])), &pred)?;
        }
        Ok(CulanePicture {
            raw_file: rels[i].clone(),
            detected: d.detected,
            rejection: d.rejection,
            truth_lanes: truth.len(),
            counts: score_picture(&pred, &truth, d.width, d.height),
        })
    })?;
    Ok(summarise(
        per_list,
        per_image,
        Some(setup.view),
        views.notes,
    ))
}

/// Score `.lines.txt` predictions under `preds` (laid out as the pictures are under `root`:
/// lanetrack's `--predictions`, or another detector's) against the labels of `lists`. A
/// picture without a predictions file scores as nothing found; the pictures are only read
/// for their size (the masks').
///
/// # Errors
/// As [`evaluate_culane`], and a predictions file that cannot be parsed.
pub fn score_culane_predictions(
    lists: &[PathBuf],
    root: &Path,
    preds: &Path,
) -> Result<CulaneSummary, EvalError> {
    let (rels, per_list) = gather(lists)?;
    let mut per_image = Vec::with_capacity(rels.len());
    for rel in &rels {
        let picture = root.join(rel);
        let truth = read_lines(&lines_path(&picture))?;
        let (w, h) = image::image_dimensions(&picture).map_err(|source| EvalError::Image {
            path: picture.clone(),
            source,
        })?;
        let pred_file = lines_path(&preds.join(rel));
        let pred = if pred_file.exists() {
            read_lines(&pred_file)?
        } else {
            Vec::new()
        };
        per_image.push(CulanePicture {
            raw_file: rel.clone(),
            detected: !pred.is_empty(),
            rejection: None,
            truth_lanes: truth.len(),
            counts: score_picture(&pred, &truth, w as usize, h as usize),
        });
    }
    Ok(summarise(per_list, per_image, None, Vec::new()))
}
