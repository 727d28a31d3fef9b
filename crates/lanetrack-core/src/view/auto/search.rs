//! The automatic view's first search for the lane's lines in the samples (the usual one, and
//! the retry for a road small in the picture), each sample's own vanishing point from it, and
//! the line finder run over every sample: what [`ViewEstimator::samples_after`] starts from
//! and what the move check ([`crate::view::moves`]) looks at.

use crate::hough::{HoughBuffers, HoughConfig, HoughDetector, Line};
use crate::view::bend::bend_bias_px;
use crate::view::bonnet::bonnet_row;
use crate::view::consensus::{consensus, Consensus, Pair};
use crate::view::types::{
    plausible_pair, LumaSample, ViewError, ViewEstimator, MIN_FRAMES, MIN_SHARE,
    NEAR_EDGE_ABOVE_BONNET, NEAR_EDGE_MAX,
};

/// The first (wide) search's pair of lane lines in each of a set of samples, as
/// [`ViewEstimator::samples`] finds them on the same samples ([`ViewEstimator::vanishing_points`]
/// makes it): a file's move check and the estimate of a file without moves both need it, and it is
/// a third of the estimate's line searches.
#[derive(Clone, Debug)]
pub struct FirstPass {
    /// How many samples it was found on (all of them, of one size).
    pub(super) samples: usize,
    pub(super) bottom: f64,
    pub(super) search: Search,
    pub(super) pass: Pass,
    pub(super) consensus: Option<Consensus>,
}

/// A sample's own vanishing point (x, y), frame pixels.
pub type VanishingPoint = (f64, f64);

/// One search for the two lane lines: the line finder's settings, and how many times as many
/// lanes as the default its region spans (what the paint test expects the paint's width from).
#[derive(Clone, Debug)]
pub(super) struct Search {
    pub(super) cfg: HoughConfig,
    pub(super) region_lanes: f64,
}

/// Every sample's pair of lines (where they make a plausible lane) and the two lines found, as
/// the line finder gave them, whether or not they made a pair.
#[derive(Clone, Debug)]
pub(super) struct Pass {
    pub(super) pairs: Vec<Option<Pair>>,
    pub(super) lines: Vec<[Option<Line>; 2]>,
}

/// How much narrower than the first search's assumption the retry for a road small in the
/// picture takes the lane to be: the wide region is about 1.4 lanes across where the road
/// fills the bottom of the picture (a dashcam's usual framing) and 3-5 where it does not (a
/// 34° lens tilted up sees its lane 220-360 px wide of 960 at the near edge).
const SMALL_ROAD_LANES: f64 = 3.0;

/// The first search's near edge (sample rows) and its line finders: wide, below a third of the
/// height, wider at the bottom; the only assumption is that the road is ahead and below the
/// horizon. Two of them: the usual one, at about the detector's working resolution and with
/// paint as wide as a road that fills the bottom of the picture has; and one for a road small
/// in the picture (a long lens, a camera tilted up): every sample pixel, and paint a third as
/// wide. Measured on a 34° lens tilted 0.08 rad up at 960x540, 1.8 and 1.1 m up (the lane
/// 220-360 px wide at the near edge, the nearest dash 10-16 rows long), samples with a pair of
/// lines: the usual search 0 and 2 of 25; every pixel with the usual paint test 0 and 4; half
/// resolution with paint half as wide 0 and 5; every pixel with paint half as wide, enough for
/// a road on both (6 and 16 agreeing).
fn first_searches(bonnet: f64, sh: usize, scale: f64, hough: &HoughConfig) -> (f64, [Search; 2]) {
    let fsh = sh as f64;
    let bottom = (bonnet - NEAR_EDGE_ABOVE_BONNET * fsh).min(NEAR_EDGE_MAX * fsh);
    let wide = [
        [0.25, 0.45],
        [0.75, 0.45],
        [1.0, bottom / fsh],
        [0.0, bottom / fsh],
    ];
    let usual = HoughConfig {
        roi: wide,
        // Samples are already reduced to about the detector's working resolution.
        downscale: if scale >= 2.0 { 1 } else { 2 },
        ..hough.clone()
    };
    let small = HoughConfig {
        downscale: 1,
        ..usual.clone()
    };
    (
        bottom,
        [
            Search {
                cfg: usual,
                region_lanes: 1.0,
            },
            Search {
                cfg: small,
                region_lanes: SMALL_ROAD_LANES,
            },
        ],
    )
}

impl ViewEstimator<'_> {
    /// The first search that finds the road in `needed` samples (its consensus keeps that many):
    /// the usual one, else the one for a road small in the picture, which costs up to four times as
    /// much (frames narrower than 1280, whose usual search is at half resolution) and is only run
    /// where the usual one found no road. Where neither does, the usual one's.
    pub(super) fn first_pass(
        &self,
        samples: &[&LumaSample],
        bonnet: f64,
        scale: f64,
        needed: usize,
    ) -> Result<(f64, Search, Pass, Option<Consensus>), ViewError> {
        let Some(first) = samples.first() else {
            return Err(ViewError::NoFrames);
        };
        let (sw, sh) = (first.width, first.height);
        let (bottom, searches) = first_searches(bonnet, sh, scale, &self.hough);
        let mut best: Option<(Search, Pass, Option<Consensus>)> = None;
        for (i, search) in searches.into_iter().enumerate() {
            // The small-road search's paint test is looser (more edges pass for paint), so what it
            // finds is only taken where several frames agree on it: never on fewer than
            // `MIN_FRAMES` pictures (on one Udacity still, test1.jpg, where the usual search finds
            // no road, it found a wrong one, its vanishing point 30 rows above the horizon of the project
            // video, taken by the same camera).
            let wanted = if i == 0 {
                needed
            } else {
                needed.max(MIN_FRAMES)
            };
            if samples.len() < wanted {
                break;
            }
            let pass = self.detect_all(samples, &search, sw, sh, bottom)?;
            let c = consensus(&pass.pairs, sw as f64);
            let kept = |c: &Option<Consensus>| c.as_ref().map_or(0, |c| c.kept);
            let found = kept(&c) >= wanted;
            if best.is_none() || found {
                best = Some((search, pass, c));
            }
            if found {
                break;
            }
        }
        let (search, pass, c) = best.ok_or(ViewError::NoFrames)?;
        Ok((bottom, search, pass, c))
    }

    /// Each sample's own vanishing point from the first (wide) search, in frame pixels, with the
    /// sideways shift its bend gave it taken back where that could be measured; `None` where the
    /// sample showed no plausible pair of lane lines. In the samples' order: what
    /// [`crate::view::moves`] looks at to tell a camera that moved from one that did not.
    ///
    /// # Errors
    /// The line finder cannot be set up for samples this size.
    /// Also returns the first search's pairs, for [`ViewEstimator::samples_after`] on the same
    /// samples (`None` when the samples are of different sizes).
    pub fn vanishing_points(
        &self,
        samples: &[LumaSample],
    ) -> Result<(Vec<Option<VanishingPoint>>, Option<FirstPass>), ViewError> {
        let Some(first) = samples.first() else {
            return Ok((Vec::new(), None));
        };
        let (sw, sh, scale) = (first.width, first.height, first.scale);
        let same: Vec<&LumaSample> = samples
            .iter()
            .filter(|s| s.width == sw && s.height == sh && s.y.len() >= sw * sh)
            .collect();
        if same.len() != samples.len() {
            // Samples of another size (a stream that changed size): not comparable, so nothing
            // is said to have moved.
            return Ok((vec![None; samples.len()], None));
        }
        let bonnet = bonnet_row(&same, sw, sh);
        let needed =
            ((MIN_SHARE * same.len() as f64).ceil() as usize).max(MIN_FRAMES.min(same.len()));
        let (bottom, search, pass, consensus) = self.first_pass(&same, bonnet, scale, needed)?;
        let to_frame = |v: f64| v * scale + (scale - 1.0) / 2.0;
        let vps = pass
            .pairs
            .iter()
            .map(|p| {
                p.as_ref().map(|p| {
                    let x = p.vp.0 - p.bend_bias.unwrap_or(0.0);
                    (to_frame(x), to_frame(p.vp.1))
                })
            })
            .collect();
        Ok((
            vps,
            Some(FirstPass {
                samples: same.len(),
                bottom,
                search,
                pass,
                consensus,
            }),
        ))
    }

    /// Every sample's pair of lines found by `search`, on up to the estimator's threads; the
    /// samples' near edge is at row `bottom`.
    pub(super) fn detect_all(
        &self,
        samples: &[&LumaSample],
        search: &Search,
        sw: usize,
        sh: usize,
        bottom: f64,
    ) -> Result<Pass, ViewError> {
        let detector =
            HoughDetector::new(&search.cfg, sw, sh)?.with_region_lanes(search.region_lanes);
        let (fsw, fsh) = (sw as f64, sh as f64);
        // Near and far pieces of each line: below and above the middle of the searched rows.
        let split = {
            let (top, bottom) = detector.roi_rows();
            (top + bottom) / 2.0
        };
        let look = |s: &LumaSample, buf: &mut HoughBuffers| {
            let m = detector.detect(&s.y, buf);
            let lines = [m.lines.left, m.lines.right];
            let pair = (|| {
                let (l, r) = (m.lines.left?, m.lines.right?);
                let (vx, vy) = l.intersection(&r)?;
                let (xl, xr) = (l.x_at(bottom), r.x_at(bottom));
                plausible_pair((vx, vy), xl, xr, bottom, fsw, fsh).then(|| Pair {
                    vp: (vx, vy),
                    xl,
                    xr,
                    bend_bias: bend_bias_px(&m.lines.segments, split, vy, [&l, &r]),
                })
            })();
            (pair, lines)
        };
        // The frames are independent: one thread per core of the run's budget (the run has not
        // started yet), so the estimate holds up the first frame as little as it can.
        let threads = self.threads.min(samples.len()).max(1);
        let chunk = samples.len().div_ceil(threads).max(1);
        let mut out = vec![(None, [None; 2]); samples.len()];
        let spawned = std::thread::scope(|scope| {
            let handles: Vec<_> = samples
                .chunks(chunk)
                .zip(out.chunks_mut(chunk))
                .enumerate()
                .map(|(k, (part, slots))| {
                    let look = &look;
                    // Named, as the pipeline's threads are, so a profiler or a stack dump says
                    // which one it is.
                    std::thread::Builder::new()
                        .name(format!("view-search-{k}"))
                        .spawn_scoped(scope, move || {
                            let mut buf = HoughBuffers::default();
                            for (s, slot) in part.iter().zip(slots) {
                                if self.check_stop().is_err() {
                                    return;
                                }
                                *slot = look(s, &mut buf);
                            }
                        })
                })
                .collect();
            handles.into_iter().try_for_each(|h| {
                h.map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            })
        });
        spawned.map_err(ViewError::Thread)?;
        // A search cut short by the stop flag found too little to go on with.
        self.check_stop()?;
        let (pairs, lines) = out.into_iter().unzip();
        Ok(Pass { pairs, lines })
    }
}
