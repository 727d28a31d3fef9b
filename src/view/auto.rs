//! The automatic bird's-eye view: the warp of an unknown camera from many frames of its video
//! (issue 16), so a run with no `[warp]` works on any dashcam's footage.
//!
//! From luma samples spread over the file ([`super::sample`]):
//! 1. the bonnet's top edge: the lowest rows that stay the same from sample to sample;
//! 2. a first search for the two lane lines in a wide region above it (the straight-lane
//!    detector of [`crate::hough`]), one vanishing point per frame, their median, and the frames
//!    that disagree with it dropped (bends, lane changes, a wrong pair of lines);
//! 3. a second search in the region the first vanishing point and lines give (not fixed
//!    fractions), and from it the two lines' median crossings of the near edge;
//! 4. the vanishing point: where each frame's lane points at the car, from its two lines traced
//!    row by row and fitted with a bend ([`super::ridge`]), averaged over the frames
//!    ([`super::consensus`]); a view aligned with the bends sampled instead is sheared, and the
//!    tracker turns the shear into curvature;
//! 5. the trapezoid on those lines, from just above the bonnet to a fixed share of the way up to
//!    the horizon, its width the lane-width prior, and its length measured from the dashes where
//!    they show, else from the focal length (the camera's, or the field of view assumed).

use super::bend::bend_bias_px;
use super::bonnet::bonnet_row;
pub(super) use super::consensus::median;
use super::consensus::{car_vanishing_point, consensus, Consensus, Pair};
use super::dashes::dash_view_length;
use crate::hough::{HoughBuffers, HoughConfig, HoughDetector, Line};
use crate::lane::config::WarpConfig;

/// One sampled frame's luma, possibly reduced: `scale` frame pixels per sample pixel.
#[derive(Clone, Debug)]
pub struct LumaSample {
    pub y: Vec<u8>,
    pub width: usize,
    pub height: usize,
    pub scale: f64,
    pub pts_s: f64,
}

/// What the estimator assumes where the picture does not say.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoWarpOptions {
    /// The lane width the trapezoid's two sides are taken to be apart, metres.
    pub lane_width_m: f64,
    /// One dash plus one gap of a dashed line, metres (12: US 10 ft + 30 ft, and 3 m + 9 m).
    pub dash_period_m: f64,
    /// The camera's focal length in frame pixels, when a camera model gives it; else
    /// `hfov_deg` and the frame width give it.
    pub focal_px: Option<f64>,
    /// Horizontal field of view assumed without a camera model, degrees.
    pub hfov_deg: f64,
}

/// A typical windscreen dashcam's horizontal field of view once its picture is taken as
/// distortion-free (the Udacity camera's 1156 px focal length at 1280 px is 58°).
pub const DEFAULT_HFOV_DEG: f64 = 60.0;

impl Default for AutoWarpOptions {
    fn default() -> Self {
        AutoWarpOptions {
            lane_width_m: 3.7,
            dash_period_m: 12.0,
            focal_px: None,
            hfov_deg: DEFAULT_HFOV_DEG,
        }
    }
}

/// How the view's length along the road was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LengthSource {
    /// The period of a dashed line, measured in the bird's-eye view of several frames.
    Dashes,
    /// The focal length (the camera's, or the assumed field of view) and the lane-width prior.
    FocalLength,
}

/// The estimate and what it rests on.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoWarp {
    /// `base` with the new trapezoid and lengths.
    pub warp: WarpConfig,
    /// Where the lane lines meet, frame pixels (its row is the horizon).
    pub vanishing_point: (f64, f64),
    /// Median absolute deviation of the per-frame vanishing points kept, frame pixels (x, y).
    pub vp_spread_px: (f64, f64),
    /// The bonnet's top edge (frame row; the frame height when no bonnet shows).
    pub bonnet_row: f64,
    /// The trapezoid's near and far rows.
    pub near_row: f64,
    pub far_row: f64,
    pub left: Line,
    pub right: Line,
    pub length_source: LengthSource,
    /// The focal length the view length would have from the camera model, frame pixels.
    pub focal_px: f64,
    pub frames_sampled: usize,
    /// Frames the vanishing point came from: those whose lane at the car was traced and agreed
    /// (else those whose two lines agreed with the consensus of the second search).
    pub frames_used: usize,
    /// Frames whose dashes gave the length (0 when the focal length did).
    pub dash_frames: usize,
}

/// Why no view was found.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("no frames to look at")]
    NoFrames,
    #[error(
        "no road found: {found} of {sampled} sampled frames showed two lane lines meeting \
         above the road (expected at least {needed})"
    )]
    NoRoad {
        sampled: usize,
        found: usize,
        needed: usize,
    },
    #[error("cannot look for lines: {0}")]
    Detector(#[from] crate::hough::HoughError),
    #[error(transparent)]
    Video(#[from] crate::video::VideoError),
    #[error(
        "the view found reaches outside the picture (trapezoid corners {0:?}, as shares of it)"
    )]
    OutsidePicture([[f64; 2]; 4]),
    #[error("the view found is unusable: {0}")]
    Degenerate(#[from] crate::lane::LaneError),
}

/// The trapezoid's far edge, as a share of the way from the near edge's distance to the
/// horizon in rows: 0.15 puts it about 5.7 near-edge distances ahead (about 30 m for a
/// car-mounted camera), as the built-in Udacity warp does.
const FAR_EDGE_FRACTION: f64 = 0.15;
/// The far edge of the longer view the dashes are looked for in when the view itself shows no
/// period: about 17 near-edge distances ahead.
const LONG_DASH_VIEW_FRACTION: f64 = 0.06;
/// The near edge: just above the bonnet (this share of the frame height above its top edge),
/// and never below this share of the frame height.
const NEAR_EDGE_ABOVE_BONNET: f64 = 0.005;
const NEAR_EDGE_MAX: f64 = 0.95;
/// Frames needed to trust a consensus: this share of the samples, and at least `MIN_FRAMES`.
const MIN_SHARE: f64 = 0.2;
/// The least share of the way from the horizon to the near edge (as first found) that a view
/// raised to keep its near corners inside the picture must still span.
const MIN_VIEW_SHARE: f64 = 0.25;
pub(super) const MIN_FRAMES: usize = 3;

/// Estimate the bird's-eye view of the camera that took `samples` (undistorted when a camera
/// model is known), for frames of `frame_w x frame_h`. `base` gives the view's size and margin;
/// `hough` the line finder's thresholds (its region of interest is replaced).
///
/// # Errors
/// [`ViewError::NoRoad`] when too few frames show a plausible pair of lane lines.
pub fn estimate_auto_warp(
    samples: &[LumaSample],
    frame_w: usize,
    frame_h: usize,
    base: &WarpConfig,
    hough: &HoughConfig,
    opts: &AutoWarpOptions,
) -> Result<AutoWarp, ViewError> {
    estimate_auto_warp_after(samples, frame_w, frame_h, base, hough, opts, None)
}

/// The first (wide) search's pair of lane lines in each of a set of samples, as
/// [`estimate_auto_warp`] finds them on the same samples ([`sample_vanishing_points`] makes
/// it): a file's move check and the estimate of a file without moves both need it, and it is
/// a third of the estimate's line searches.
#[derive(Clone, Debug)]
pub(super) struct FirstPass {
    /// How many samples it was found on (all of them, of one size).
    samples: usize,
    bottom: f64,
    search: Search,
    pass: Pass,
    consensus: Option<Consensus>,
}

/// A sample's own vanishing point (x, y), frame pixels.
pub(super) type VanishingPoint = (f64, f64);

/// [`estimate_auto_warp`], given the first search's pairs when they were already found on
/// exactly these samples (`first`; `None`: found here).
pub(super) fn estimate_auto_warp_after(
    samples: &[LumaSample],
    frame_w: usize,
    frame_h: usize,
    base: &WarpConfig,
    hough: &HoughConfig,
    opts: &AutoWarpOptions,
    first: Option<&FirstPass>,
) -> Result<AutoWarp, ViewError> {
    let first_found = first;
    let first = samples.first().ok_or(ViewError::NoFrames)?;
    let (sw, sh, scale) = (first.width, first.height, first.scale);
    let samples: Vec<&LumaSample> = samples
        .iter()
        .filter(|s| s.width == sw && s.height == sh && s.y.len() >= sw * sh)
        .collect();
    // (Fewer samples than `MIN_FRAMES`, a still picture: every one must show the road.)
    let needed =
        ((MIN_SHARE * samples.len() as f64).ceil() as usize).max(MIN_FRAMES.min(samples.len()));
    let no_road = |found| ViewError::NoRoad {
        sampled: samples.len(),
        found,
        needed,
    };
    let bonnet = bonnet_row(&samples, sw, sh);
    let (fsw, fsh) = (sw as f64, sh as f64);
    let (bottom, first_cfg, first_pass, c1) = match first_found {
        // Found on every one of these samples (none was of another size), with the same
        // bonnet row and so the same searches.
        Some(f) if f.samples == samples.len() => (
            f.bottom,
            f.search.clone(),
            f.pass.clone(),
            f.consensus.clone(),
        ),
        _ => first_pass(&samples, bonnet, scale, hough, needed)?,
    };
    let Some(c1) = c1 else {
        return Err(no_road(first_pass.pairs.iter().flatten().count()));
    };
    if c1.kept < needed {
        return Err(no_road(c1.kept));
    }
    // The second search: the region the consensus lines give, half a lane wider on each side,
    // from a little below the horizon (about two lanes wide: the paint test's own assumption).
    let (vx, vy) = c1.vp;
    let lane_b = c1.xr - c1.xl;
    let top = vy + 0.08 * (bottom - vy);
    let on_ray = |xb: f64, y: f64| vx + (xb - vx) * (y - vy) / (bottom - vy);
    let (bl, br) = (c1.xl - 0.5 * lane_b, c1.xr + 0.5 * lane_b);
    let clamp_x = |x: f64| (x / fsw).clamp(0.0, 1.0);
    let roi = [
        [clamp_x(on_ray(bl, top)), top / fsh],
        [clamp_x(on_ray(br, top)), top / fsh],
        [clamp_x(br), bottom / fsh],
        [clamp_x(bl), bottom / fsh],
    ];
    let second_cfg = Search {
        cfg: HoughConfig {
            roi,
            ..first_cfg.cfg.clone()
        },
        region_lanes: 1.0,
    };
    let second_pass = match HoughDetector::new(&second_cfg.cfg, sw, sh) {
        Ok(_) => detect_all(&samples, &second_cfg, sw, sh, bottom)?,
        // A region too thin to search (a very low horizon): the first search stands.
        Err(_) => first_pass.clone(),
    };
    let (c, pass) = match consensus(&second_pass.pairs, fsw) {
        Some(c) if c.kept >= needed => (c, &second_pass),
        _ => (c1, &first_pass),
    };
    // The lanes at the car where they can be traced; else the pairs' vanishing point with the
    // bends' shift taken back as the pieces of their lines measure it.
    let (vp, spread, used) =
        match car_vanishing_point(&samples, &pass.pairs, &pass.lines, &c, bottom) {
            Some(found) => (found.vp, found.spread, found.frames),
            None => (c.vp, c.spread, c.kept),
        };

    // Everything below in frame pixels (a sample pixel's centre is `scale` frame pixels'
    // centre).
    let to_frame = |v: f64| v * scale + (scale - 1.0) / 2.0;
    let (vx, vy) = (to_frame(vp.0), to_frame(vp.1));
    let near = to_frame(bottom);
    let far = vy + FAR_EDGE_FRACTION * (near - vy);
    let (xl, xr) = (to_frame(c.xl), to_frame(c.xr));
    let line = |xb: f64| {
        let dxdy = (xb - vx) / (near - vy);
        Line {
            x0: vx - dxdy * vy,
            dxdy,
        }
    };
    let (left, right) = (line(xl), line(xr));
    let (fw, fh) = (frame_w as f64, frame_h as f64);
    let pt = |l: &Line, y: f64| [l.x_at(y) / fw, y / fh];
    // A camera that sees less of the road beside the car than the lane's width (a narrow lens, a
    // 4:3 picture) has the lane's lines leave the picture's sides above its bottom: the near edge
    // is raised to where both are inside, so the view is sampled from the picture only (the far
    // edge stays, so the view is shorter).
    let near = near_inside(&[left, right], near, vy, fw);
    if near - far < MIN_VIEW_SHARE * (to_frame(bottom) - vy) {
        let corners = [
            pt(&left, far),
            pt(&right, far),
            pt(&right, near),
            pt(&left, near),
        ];
        return Err(ViewError::OutsidePicture(corners));
    }
    let mut warp = base.clone();
    warp.src = [
        pt(&left, far),
        pt(&right, far),
        pt(&right, near),
        pt(&left, near),
    ];
    warp.lane_width_m = opts.lane_width_m;
    // Depth of a ground row from the lane's width in pixels there: Z = f · W / width_px.
    let focal_px = opts
        .focal_px
        .unwrap_or_else(|| fw / 2.0 / (opts.hfov_deg.to_radians() / 2.0).tan());
    let k = right.dxdy - left.dxdy;
    let depth = |y: f64| focal_px * opts.lane_width_m / (k * (y - vy));
    let focal_length_m = depth(far) - depth(near);
    let (dash_length, dash_frames) =
        match dash_view_length(&samples, &warp, frame_w, frame_h, opts)? {
            // A wide lens low on the car sees the road near it large, and its view (5.7 near-edge
            // distances long) can be shorter than one dash and gap: 10 m for 100° at 1.1 m. The
            // dashes are then looked for in a longer view on the same lines, and its length carried
            // over to this one: a ground row's distance goes as 1 / (row - horizon).
            (None, _) => {
                let far_long = vy + LONG_DASH_VIEW_FRACTION * (near - vy);
                let mut long = warp.clone();
                long.src[0] = pt(&left, far_long);
                long.src[1] = pt(&right, far_long);
                let span = |f: f64| 1.0 / (f - vy) - 1.0 / (near - vy);
                match dash_view_length(&samples, &long, frame_w, frame_h, opts)? {
                    (Some(l), n) => (Some(l * span(far) / span(far_long)), n),
                    none => none,
                }
            }
            found => found,
        };
    let (length, length_source) = match dash_length {
        Some(l) => (l, LengthSource::Dashes),
        None => (focal_length_m, LengthSource::FocalLength),
    };
    warp.view_length_m = length.clamp(5.0, 200.0);
    let spread = (spread.0 * scale, spread.1 * scale);
    Ok(AutoWarp {
        warp,
        vanishing_point: (vx, vy),
        vp_spread_px: spread,
        bonnet_row: if bonnet >= fsh {
            frame_h as f64
        } else {
            to_frame(bonnet)
        },
        near_row: near,
        far_row: far,
        left,
        right,
        length_source,
        focal_px,
        frames_sampled: samples.len(),
        frames_used: used,
        dash_frames: if dash_length.is_some() {
            dash_frames
        } else {
            0
        },
    })
}

/// The lowest row at or above `near` (and below the horizon `vy`) where every line of `lines` is
/// at least a pixel inside a picture `width` wide: where a line is outside at the row reached
/// so far, the row where it crosses that side.
fn near_inside(lines: &[Line], near: f64, vy: f64, width: f64) -> f64 {
    let (lo, hi) = (1.0, width - 2.0);
    lines.iter().fold(near, |row, l| {
        let x = l.x_at(row);
        let side = if x < lo {
            lo
        } else if x > hi {
            hi
        } else {
            return row;
        };
        if l.dxdy.abs() < 1e-12 {
            return row;
        }
        let y = (side - l.x0) / l.dxdy;
        if y > vy && y < row {
            y
        } else {
            row
        }
    })
}

/// One search for the two lane lines: the line finder's settings, and how many times as many
/// lanes as the default its region spans (what the paint test expects the paint's width from).
#[derive(Clone, Debug)]
struct Search {
    cfg: HoughConfig,
    region_lanes: f64,
}

/// Every sample's pair of lines (where they make a plausible lane) and the two lines found, as
/// the line finder gave them, whether or not they made a pair.
#[derive(Clone, Debug)]
struct Pass {
    pairs: Vec<Option<Pair>>,
    lines: Vec<[Option<Line>; 2]>,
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

/// The first search that finds the road in `needed` samples (its consensus keeps that many):
/// the usual one, else the one for a road small in the picture, which costs up to four times as
/// much (frames narrower than 1280, whose usual search is at half resolution) and is only run
/// where the usual one found no road. Where neither does, the usual one's.
fn first_pass(
    samples: &[&LumaSample],
    bonnet: f64,
    scale: f64,
    hough: &HoughConfig,
    needed: usize,
) -> Result<(f64, Search, Pass, Option<Consensus>), ViewError> {
    let Some(first) = samples.first() else {
        return Err(ViewError::NoFrames);
    };
    let (sw, sh) = (first.width, first.height);
    let (bottom, searches) = first_searches(bonnet, sh, scale, hough);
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
        let pass = detect_all(samples, &search, sw, sh, bottom)?;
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
/// [`super::moves`] looks at to tell a camera that moved from one that did not.
///
/// # Errors
/// The line finder cannot be set up for samples this size.
/// Also returns the first search's pairs, for [`estimate_auto_warp_after`] on the same samples
/// (`None` when the samples are of different sizes).
pub(super) fn sample_vanishing_points(
    samples: &[LumaSample],
    hough: &HoughConfig,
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
    let needed = ((MIN_SHARE * same.len() as f64).ceil() as usize).max(MIN_FRAMES.min(same.len()));
    let (bottom, search, pass, consensus) = first_pass(&same, bonnet, scale, hough, needed)?;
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

fn detect_all(
    samples: &[&LumaSample],
    search: &Search,
    sw: usize,
    sh: usize,
    bottom: f64,
) -> Result<Pass, ViewError> {
    let detector = HoughDetector::new(&search.cfg, sw, sh)?.with_region_lanes(search.region_lanes);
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
            // A pair of lane lines meets above the road, well up from the near edge, roughly
            // ahead, and is a plausible lane apart at the bottom.
            let ok = vy.is_finite()
                && vy > 0.1 * fsh
                && vy < bottom - 0.15 * fsh
                && (-0.25 * fsw..1.25 * fsw).contains(&vx)
                && xr - xl > 0.15 * fsw;
            ok.then(|| Pair {
                vp: (vx, vy),
                xl,
                xr,
                bend_bias: bend_bias_px(&m.lines.segments, split, vy, [&l, &r]),
            })
        })();
        (pair, lines)
    };
    // The frames are independent: one thread per core (the run has not started yet), so the
    // estimate holds up the first frame as little as it can.
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(samples.len().max(1));
    let chunk = samples.len().div_ceil(threads).max(1);
    let mut out = vec![(None, [None; 2]); samples.len()];
    std::thread::scope(|scope| {
        for (part, slots) in samples.chunks(chunk).zip(out.chunks_mut(chunk)) {
            let look = &look;
            scope.spawn(move || {
                let mut buf = HoughBuffers::default();
                for (s, slot) in part.iter().zip(slots) {
                    *slot = look(s, &mut buf);
                }
            });
        }
    });
    let (pairs, lines) = out.into_iter().unzip();
    Ok(Pass { pairs, lines })
}

#[cfg(test)]
mod tests;
