//! Whether the tracker's confidence means what it says: frames binned by the confidence they
//! were shown with, and the share of each bin that was right.
//!
//! A frame is right when it is TuSimple-correct as a whole: every labelled line is matched by a
//! drawn one (85 % of its points within the threshold) and nothing else is drawn. A frame with
//! nothing labelled (noise, blur) is right only when nothing is drawn. This is stricter than the
//! TuSimple accuracy over points, which a half-right frame still adds to, because the question a
//! user asks of a confident frame is "is this lane right?", not "how many of its points are".

use serde::Serialize;

use super::tusimple::LaneCounts;

/// Lower edges of the confidence bins; each runs to the next edge, the last to 1 inclusive.
pub const BIN_EDGES: [f64; 5] = [0.0, 0.5, 0.7, 0.9, 0.97];

/// One confidence bin.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ReliabilityBin {
    /// Confidence at least this...
    pub from: f64,
    /// ...and below this (the last bin includes 1).
    pub to: f64,
    pub frames: usize,
    /// Frames right as a whole (see the module comment).
    pub correct: usize,
    /// Frames that drew a lane at all.
    pub drawn: usize,
    /// `correct / frames`, `None` for an empty bin.
    pub correct_share: Option<f64>,
}

/// Counts per bin, filled frame by frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Reliability {
    bins: Vec<ReliabilityBin>,
}

impl Default for Reliability {
    fn default() -> Self {
        let bins = BIN_EDGES
            .iter()
            .enumerate()
            .map(|(i, &from)| ReliabilityBin {
                from,
                to: BIN_EDGES.get(i + 1).copied().unwrap_or(1.0),
                ..ReliabilityBin::default()
            })
            .collect();
        Reliability { bins }
    }
}

/// The frame as a whole is right: every labelled line matched, nothing unmatched drawn.
pub fn frame_correct(c: &LaneCounts) -> bool {
    c.matched_lines == c.truth_lines && c.pred_lines == c.matched_lines
}

impl Reliability {
    /// Add one frame shown with `confidence` whose lines scored `counts`. A non-finite
    /// confidence counts as 0: it claims nothing.
    pub fn add(&mut self, confidence: f64, counts: &LaneCounts) {
        let c = if confidence.is_finite() {
            confidence.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let i = BIN_EDGES.iter().rposition(|&e| c >= e).unwrap_or(0);
        let b = &mut self.bins[i];
        b.frames += 1;
        b.correct += usize::from(frame_correct(counts));
        b.drawn += usize::from(counts.pred_lines > 0);
    }

    /// The bins with their shares.
    pub fn bins(&self) -> Vec<ReliabilityBin> {
        self.bins
            .iter()
            .map(|b| ReliabilityBin {
                correct_share: (b.frames > 0).then(|| b.correct as f64 / b.frames as f64),
                ..*b
            })
            .collect()
    }

    /// Share right of the frames shown with confidence at least `from` (`None` if none were).
    pub fn correct_share_from(&self, from: f64) -> Option<f64> {
        let (n, k) = self
            .bins
            .iter()
            .filter(|b| b.from >= from)
            .fold((0, 0), |(n, k), b| (n + b.frames, k + b.correct));
        (n > 0).then(|| k as f64 / n as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts(truth: usize, pred: usize, matched: usize) -> LaneCounts {
        LaneCounts {
            truth_lines: truth,
            pred_lines: pred,
            matched_lines: matched,
            ..LaneCounts::default()
        }
    }

    #[test]
    fn a_frame_is_right_only_when_every_line_matches_and_nothing_else_is_drawn() {
        assert!(frame_correct(&counts(2, 2, 2)));
        assert!(!frame_correct(&counts(2, 2, 1)));
        assert!(!frame_correct(&counts(2, 1, 1)));
        // Nothing labelled: right only if nothing is drawn.
        assert!(frame_correct(&counts(0, 0, 0)));
        assert!(!frame_correct(&counts(0, 2, 0)));
    }

    #[test]
    fn frames_land_in_their_bins_and_the_shares_add_up() {
        let mut r = Reliability::default();
        r.add(0.95, &counts(2, 2, 2));
        r.add(0.99, &counts(2, 2, 1));
        r.add(1.0, &counts(2, 2, 2));
        r.add(0.3, &counts(2, 0, 0));
        r.add(f64::NAN, &counts(0, 0, 0));
        let bins = r.bins();
        assert_eq!(bins.iter().map(|b| b.frames).sum::<usize>(), 5);
        assert_eq!(bins[0].frames, 2);
        assert_eq!(bins[3].frames, 1);
        assert_eq!(bins[4].frames, 2);
        assert_eq!(bins[4].correct_share, Some(0.5));
        assert_eq!(bins[1].correct_share, None);
        assert_eq!(r.correct_share_from(0.9), Some(2.0 / 3.0));
        assert_eq!(r.correct_share_from(0.5), Some(2.0 / 3.0));
    }
}
