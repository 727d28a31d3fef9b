//! The automatic bird's-eye view: the warp of an unknown camera from many frames of its video,
//! so a run with no `[warp]` works on any dashcam's footage.
//!
//! From luma samples spread over the file (the video crate's `view::sample`):
//! 1. the bonnet's top edge: the lowest rows that stay the same from sample to sample;
//! 2. a first search for the two lane lines in a wide region above it (the straight-lane
//!    detector of [`crate::hough`]), one vanishing point per frame, their median, and the frames
//!    that disagree with it dropped (bends, lane changes, a wrong pair of lines);
//! 3. a second search in the region the first vanishing point and lines give (not fixed
//!    fractions), and from it the two lines' median crossings of the near edge;
//! 4. the vanishing point: where each frame's lane points at the car, from its two lines traced
//!    row by row and fitted with a bend (`view::ridge`), averaged over the frames
//!    (`view::consensus`); a view aligned with the bends sampled instead is sheared, and the
//!    tracker turns the shear into curvature;
//! 5. the trapezoid on those lines, from just above the bonnet to a fixed share of the way up to
//!    the horizon, its width the lane-width prior, and its length measured from the dashes where
//!    they show, else from the focal length (the camera's, or the field of view assumed);
//! 6. where that share leaves the view shorter than two dash periods (a wide lens low on the
//!    car), its far edge moved up to that length, as far as the picture resolves the road.

use super::bonnet::bonnet_row;
use super::consensus::{car_vanishing_point, consensus};
use super::dashes::dash_view_length;
pub use super::types::{
    AutoWarpOptions, LumaSample, ViewError, ViewEstimator, DEFAULT_HFOV_DEG, MAX_VIEW_LENGTH_M,
    MIN_FRAMES,
};
use super::types::{FAR_EDGE_FRACTION, MIN_SHARE, MIN_VIEW_LENGTH_M};
use crate::frame::Yuv420;
use crate::hough::{HoughConfig, HoughDetector, Line};
use crate::lane::config::WarpConfig;
use crate::markings::PAINT_SHARE_OF_LANE;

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

/// The least width of a line's paint at the view's far edge, picture pixels: a stripe narrower
/// than two pixels is not resolved (it blurs into the road beside it).
const MIN_FAR_PAINT_PX: f64 = 2.0;
/// The least length of a view whose picture resolves the road further, in dash periods: two
/// periods less a dash (a dash is a quarter of the period in both the US and the European
/// patterns), so a dashed line always shows two dashes in it (21 m of 12 m periods).
const MIN_VIEW_PERIODS: f64 = 1.75;
/// The most road one picture row may cover at the far edge of a view lengthened to
/// `MIN_VIEW_PERIODS`, in dash periods: an eighth (1.5 m of 12: a dash still two rows long).
const MAX_FAR_ROW_PERIODS: f64 = 0.125;
/// The far edge of the longer view the dashes are looked for in when the view itself shows no
/// period: about 17 near-edge distances ahead.
const LONG_DASH_VIEW_FRACTION: f64 = 0.06;
/// The least share of the way from the horizon to the near edge (as first found) that a view
/// raised to keep its near corners inside the picture must still span.
const MIN_VIEW_SHARE: f64 = 0.25;
impl ViewEstimator<'_> {
    /// The automatic view from one picture (`lanetrack frame` without a configured warp),
    /// already undistorted when a camera model is known. With one picture no bonnet can be
    /// told from the road and no dash period measured, so the view's length comes from the
    /// focal length.
    ///
    /// # Errors
    /// [`ViewError::NoRoad`] when the picture does not show two lane lines meeting above the
    /// road.
    pub fn picture(&self, frame: &Yuv420) -> Result<AutoWarp, ViewError> {
        self.samples(&[super::luma::reduce(frame, 0.0)])
    }

    /// The bird's-eye view of the camera that took `samples` (undistorted when a camera model
    /// is known).
    ///
    /// # Errors
    /// [`ViewError::NoRoad`] when too few frames show a plausible pair of lane lines.
    pub fn samples(&self, samples: &[LumaSample]) -> Result<AutoWarp, ViewError> {
        self.samples_after(samples, None)
    }

    /// [`ViewEstimator::samples`], given the first search's pairs when they were already found
    /// on exactly these samples (`handed`, from [`ViewEstimator::vanishing_points`]; `None`:
    /// found here).
    ///
    /// # Errors
    /// As [`ViewEstimator::samples`].
    // Over 120 lines: the estimate's steps in their order (bonnet, line search, vanishing
    // point, trapezoid, length from the dashes or the focal length, lengthening), sharing the
    // samples, their scale and the search's pairs.
    pub fn samples_after(
        &self,
        samples: &[LumaSample],
        handed: Option<&FirstPass>,
    ) -> Result<AutoWarp, ViewError> {
        let (frame_w, frame_h, base, opts) = (self.frame_w, self.frame_h, &self.base, &self.opts);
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
        let (bottom, first_cfg, first_pass, c1) = match handed {
            // Found on every one of these samples (none was of another size), with the same
            // bonnet row and so the same searches.
            Some(f) if f.samples == samples.len() => (
                f.bottom,
                f.search.clone(),
                f.pass.clone(),
                f.consensus.clone(),
            ),
            _ => self.first_pass(&samples, bonnet, scale, needed)?,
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
            Ok(_) => self.detect_all(&samples, &second_cfg, sw, sh, bottom)?,
            // A region too thin to search (a very low horizon): the first search stands.
            Err(_) => first_pass.clone(),
        };
        let (c, pass) = match consensus(&second_pass.pairs, fsw) {
            Some(c) if c.kept >= needed => (c, &second_pass),
            _ => (c1, &first_pass),
        };
        // The lanes at the car where they can be traced; else the pairs' vanishing point with the
        // bends' shift taken back as the pieces of their lines measure it.
        let (vp, spread, used, traces) =
            match car_vanishing_point(&samples, &pass.pairs, &pass.lines, &c, bottom) {
                Some(found) => (found.vp, found.spread, found.frames, found.traces),
                None => (c.vp, c.spread, c.kept, Vec::new()),
            };

        // Everything below in frame pixels (a sample pixel's centre is `scale` frame pixels'
        // centre).
        let to_frame = |v: f64| v * scale + (scale - 1.0) / 2.0;
        let (vx, vy) = (to_frame(vp.0), to_frame(vp.1));
        let near = to_frame(bottom);
        let (xl, xr) = (to_frame(c.xl), to_frame(c.xr));
        let line = |xb: f64| {
            let dxdy = (xb - vx) / (near - vy);
            Line {
                x0: vx - dxdy * vy,
                dxdy,
            }
        };
        let (left, right) = (line(xl), line(xr));
        let far = far_row(vy, near, right.dxdy - left.dxdy);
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
            match dash_view_length(&samples, &traces, &warp, frame_w, frame_h, opts, MIN_FRAMES)? {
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
                    match dash_view_length(
                        &samples, &traces, &long, frame_w, frame_h, opts, MIN_FRAMES,
                    )? {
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
        // The far edge, now that the rows' distances are known, moved out where the share of the
        // way to the horizon left the view short; its length carried over as the long view's is.
        let (far, length) = lengthened(
            (vy, near, far),
            length,
            right.dxdy - left.dxdy,
            opts.dash_period_m,
        );
        warp.src[0] = pt(&left, far);
        warp.src[1] = pt(&right, far);
        warp.view_length_m = length.clamp(MIN_VIEW_LENGTH_M, MAX_VIEW_LENGTH_M);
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
}

/// The trapezoid's far edge for a horizon at row `vy`, its near edge at `near`, and a lane
/// `lane_per_row` pixels wider per row below the horizon: `FAR_EDGE_FRACTION` of the way up,
/// but never where the lane's paint is narrower than `MIN_FAR_PAINT_PX` in the picture. Where
/// the road fills the picture's bottom (a dashcam's usual framing) that share is the binding
/// one; a road small in the picture (a long lens, a camera tilted up) would have its view reach
/// where paint is a pixel wide and a picture row covers ten metres of road (a 34° lens 1.8 m up
/// and tilted 0.08 rad up: 170 m ahead), rows the lane finder cannot see a stripe in. The far
/// edge is raised no further than half way down to the near edge.
fn far_row(vy: f64, near: f64, lane_per_row: f64) -> f64 {
    let share = vy + FAR_EDGE_FRACTION * (near - vy);
    if lane_per_row <= 0.0 {
        return share;
    }
    let resolved = vy + MIN_FAR_PAINT_PX / PAINT_SHARE_OF_LANE / lane_per_row;
    share.max(resolved.min(vy + 0.5 * (near - vy)))
}

/// The far edge of a view from `near` to `far` (frame rows, the horizon at `vy`) found
/// `length` metres long, moved up to where the view is `MIN_VIEW_PERIODS` dash periods long
/// when it is shorter, as far as the picture resolves the road there: the lane's paint
/// (`lane_per_row` pixels of lane per row below the horizon) still `MIN_FAR_PAINT_PX` wide,
/// and a picture row covering at most `MAX_FAR_ROW_PERIODS` of a period. The far edge and the
/// view's length, which goes as `1 / (row - horizon)` (a ground row's distance).
///
/// The share of the way to the horizon measures the view in near-edge distances, which is the
/// right unit only for a camera that sees the road from about 5 m ahead: a wide lens low on the
/// car sees it from under 2 m, and its view ends 10-12 m ahead, where its picture still shows
/// the paint 10 px wide and a row is 15 cm of road. A view shorter than two periods less a dash
/// shows a single dash of a dashed line in some frames, and a dash gives that line's direction,
/// not its bend; and a bend's sagitta over the view, `L² / 2R`, is 5 cm over 10 m of a 1 km
/// bend, 22 cm over 21 m, against the car's weave and the view's shear (measured: radius errors
/// of 0.15-0.18 on the 10 and 15 m views of such lenses). Views the share already makes that
/// long (the Udacity camera's 24 m; any camera that sees the road from 3.7 m ahead or more) are
/// left as they are. Where the length came from the focal length, not the dashes, its metres
/// are those of the field of view assumed, as the view's own are.
fn lengthened(rows: (f64, f64, f64), length: f64, lane_per_row: f64, period: f64) -> (f64, f64) {
    let (vy, near, far) = rows;
    let want = MIN_VIEW_PERIODS * period;
    let span = |f: f64| 1.0 / (f - vy) - 1.0 / (near - vy);
    if length >= want || lane_per_row <= 0.0 || span(far) <= 0.0 {
        return (far, length);
    }
    // Metres per unit of `1 / (row - horizon)`.
    let m = length / span(far);
    let reach = vy + 1.0 / (want / m + 1.0 / (near - vy));
    let paint = vy + MIN_FAR_PAINT_PX / PAINT_SHARE_OF_LANE / lane_per_row;
    // A row `r` below the horizon covers about `m / r²` metres of road.
    let coarse = vy + (m / (MAX_FAR_ROW_PERIODS * period)).sqrt();
    let row = reach.max(paint).max(coarse).min(far);
    (row, m * span(row))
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

mod search;
use search::Search;
pub use search::{FirstPass, VanishingPoint};

#[cfg(test)]
mod tests;
