//! Lane finding: bird's-eye warp, paint masks, line search and fit, sanity checks and geometry
//! in metres (drawing is [`crate::overlay`]'s; estimating the warp is [`crate::view`]'s).
//!
//! [`LaneFinder`] is the entry point, split for a multi-threaded pipeline:
//! - [`LaneFinder::prepare`] is stateless (warp + masks into caller-owned [`BirdsEyeBuffers`]) and
//!   can run on any number of worker threads;
//! - [`LaneFinder::measure`] is the sequential part: it is given the previous frame's fits as a
//!   prior, searches, fits and checks, and returns a [`LaneMeasurement`].
//!
//! ```text
//! frame ─▶ remap (bird's-eye, undistortion folded in) ─▶ masks ─▶ search ─▶ fit ─▶ checks ─▶ metres
//! ```
//!
//! Over 600 lines for now: the paint-stripe test of issue 17 landed here and moves to its own
//! module with the light-adaptive masks of issue 18.

pub mod config;
pub mod double;
pub mod fit;
pub mod geometry;
pub mod masks;
pub mod search;
pub mod still;
pub mod warp;

use std::fmt;

use crate::camera::CameraModel;
use crate::color::ColorInfo;
use crate::frame::{Planes, Yuv420};
use crate::range::RangeError;

pub use config::LaneConfig;
pub use fit::{fit_x, Fit};
use fit::{FitAccumulator, LineFit};
pub use geometry::birdseye_view;
use geometry::ViewScale;
pub use masks::MaskScratch;
use masks::{MaskParams, Masks};
use search::{SearchParams, SearchTrace};
pub use warp::{BirdsEyeWarp, Target};

/// Errors of the lane-finding stages (all at set-up time: per-frame failures are measurements
/// with `detected = false`, not errors).
#[derive(Debug, thiserror::Error)]
pub enum LaneError {
    #[error(transparent)]
    InvalidConfig(#[from] RangeError),
    #[error("the warp source points do not define a plane-to-plane map (collinear or repeated)")]
    DegenerateWarp,
    #[error("camera calibrated at {}x{} cannot be used for {}x{} video (different aspect ratio)", camera.0, camera.1, frame.0, frame.1)]
    CameraSize {
        camera: (u32, u32),
        frame: (usize, usize),
    },
    #[error("invalid frame size {width}x{height} (expected at least 16x16)")]
    FrameSize { width: usize, height: usize },
}

/// Which line a check refers to.
pub use crate::track::Side;

/// Why a frame's measurement is not `detected`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rejection {
    /// No pair of line bases a plausible lane width apart (e.g. a blank or uniform frame).
    NoBases,
    /// A line had too few pixels to fit.
    NoFit(Side),
    TooFewPixels {
        side: Side,
        pixels: usize,
        min: usize,
    },
    TooShort {
        side: Side,
        span: f64,
        min: f64,
    },
    Residual {
        side: Side,
        rms_m: f64,
        max: f64,
    },
    LaneWidth {
        width_m: f64,
        min: f64,
        max: f64,
    },
    NotParallel {
        spread_m: f64,
        max: f64,
    },
    Curvature {
        radius_m: f64,
        min: f64,
    },
    /// The car is not between the two lines: a neighbouring lane, not the ego lane.
    NotEgoLane {
        offset_m: f64,
        width_m: f64,
    },
    /// A line's pixels are no denser on it than beside it: not a painted stripe.
    NotPaint {
        side: Side,
        contrast: f64,
        min: f64,
    },
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Rejection::NoBases => write!(f, "no pair of line bases a lane width apart"),
            Rejection::NoFit(s) => write!(f, "{s} line: too few pixels to fit"),
            Rejection::TooFewPixels { side, pixels, min } => {
                write!(f, "{side} line: {pixels} pixels (need >= {min})")
            }
            Rejection::TooShort { side, span, min } => {
                write!(f, "{side} line spans {span:.2} of the view (need >= {min})")
            }
            Rejection::Residual { side, rms_m, max } => {
                write!(f, "{side} line: RMS residual {rms_m:.2} m (max {max})")
            }
            Rejection::LaneWidth { width_m, min, max } => {
                write!(f, "lane width {width_m:.2} m (expected {min} ..= {max})")
            }
            Rejection::NotParallel { spread_m, max } => {
                write!(
                    f,
                    "lines not parallel: width varies by {spread_m:.2} m (max {max})"
                )
            }
            Rejection::Curvature { radius_m, min } => {
                write!(f, "radius {radius_m:.0} m (expected >= {min})")
            }
            Rejection::NotEgoLane { offset_m, width_m } => write!(
                f,
                "not the ego lane: the car is {offset_m:.2} m from the centre of a {width_m:.2} m lane"
            ),
            Rejection::NotPaint {
                side,
                contrast,
                min,
            } => write!(
                f,
                "{side} line: not a painted stripe (on/beside density {contrast:.1}, need >= {min})"
            ),
        }
    }
}

/// One frame's lane measurement. Geometry fields are `NaN` when no fit exists; when
/// `detected` is false they describe the rejected fit and must not be used as lane state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneMeasurement {
    pub detected: bool,
    /// Why not detected; `None` when detected.
    pub reason: Option<Rejection>,
    /// `[a, b, c]` of `x = a·y² + b·y + c` in bird's-eye pixels, row 0 at the top.
    pub left_fit: Fit,
    pub right_fit: Fit,
    /// Radius of curvature of the lane centre at the car, metres (infinite when straight).
    pub radius_m: f64,
    /// Signed curvature at the car, 1/m, positive = bending right (finite, for filters).
    pub curvature_per_m: f64,
    /// Vehicle offset from the lane centre, metres, positive = vehicle right of centre.
    pub offset_m: f64,
    /// Lane width at the car, metres.
    pub lane_width_m: f64,
    pub left_pixels: usize,
    pub right_pixels: usize,
    /// RMS distance of each line's pixels from its fit, bird's-eye pixels.
    pub left_residual_px: f64,
    pub right_residual_px: f64,
    /// Whether the result came from the narrow search around the prior.
    pub from_prior: bool,
}

impl LaneMeasurement {
    fn rejected(reason: Rejection) -> Self {
        LaneMeasurement {
            detected: false,
            reason: Some(reason),
            left_fit: [f64::NAN; 3],
            right_fit: [f64::NAN; 3],
            radius_m: f64::NAN,
            curvature_per_m: f64::NAN,
            offset_m: f64::NAN,
            lane_width_m: f64::NAN,
            left_pixels: 0,
            right_pixels: 0,
            left_residual_px: f64::NAN,
            right_residual_px: f64::NAN,
            from_prior: false,
        }
    }

    /// Both fits, when the measurement is `detected`.
    pub fn fits(&self) -> Option<(Fit, Fit)> {
        self.detected.then_some((self.left_fit, self.right_fit))
    }
}

/// Per-worker memory for [`LaneFinder::prepare`]: the bird's-eye view and its masks. Allocated on
/// first use and reused for every later frame.
#[derive(Clone, Debug)]
pub struct BirdsEyeBuffers {
    pub view: Yuv420,
    pub masks: Masks,
    scratch: MaskScratch,
}

impl Default for BirdsEyeBuffers {
    fn default() -> Self {
        BirdsEyeBuffers {
            view: Yuv420::new(0, 0, ColorInfo::default()),
            masks: Masks::default(),
            scratch: MaskScratch::default(),
        }
    }
}

impl BirdsEyeBuffers {
    /// Take from `from` what the sequential search reads: the combined mask (and, with
    /// `view`, the bird's-eye view), leaving out the other masks. The pipeline prepares into
    /// one set of buffers per worker and keeps this much per frame in flight.
    pub fn keep_from(&mut self, from: &BirdsEyeBuffers, view: bool) {
        let (m, f) = (&mut self.masks, &from.masks);
        (m.width, m.height) = (f.width, f.height);
        m.combined.clone_from(&f.combined);
        if view {
            self.view.clone_from(&from.view);
        }
    }
}

/// How the two lines' fits are tied together.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FitModel {
    Parallel,
    SharedCurvature,
    Independent,
}

/// Integer check thresholds for one view.
#[derive(Clone, Debug, PartialEq)]
struct CheckParams {
    min_pixels: usize,
    cfg: config::CheckConfig,
}

/// Half the width of the band around a fit that counts as "on the line": half the widest line
/// paint (0.3 m) plus a fit error.
const STRIPE_HALF_WIDTH_M: f64 = 0.2;
/// The bands beside the line that count as "the road next to it": clear of a double line's
/// partner (at most ~0.35 m away) and inside the lane.
const BESIDE_M: (f64, f64) = (0.4, 0.9);

/// How many times denser `m.combined` is within [`STRIPE_HALF_WIDTH_M`] of `fit` than in the
/// [`BESIDE_M`] bands on both sides, per unit width, over every row of the view. A painted
/// stripe on road is far above one; noise, blur and texture that fill a whole region score
/// about one. Pixels beside the line are counted with one pixel added, so a clean road gives a
/// large, finite number rather than a division by zero.
fn stripe_contrast(m: &Masks, fit: &Fit, xm: f64) -> f64 {
    let on_half = (STRIPE_HALF_WIDTH_M / xm).max(1.0);
    let (b0, b1) = (BESIDE_M.0 / xm, BESIDE_M.1 / xm);
    let (mut on, mut beside) = (0u64, 0u64);
    let (mut on_w, mut beside_w) = (0u64, 0u64);
    let w = m.width as i64;
    for (y, row) in m.combined.chunks_exact(m.width).enumerate() {
        let x = fit_x(fit, y as f64);
        if !x.is_finite() {
            continue;
        }
        let count = |lo: f64, hi: f64, n: &mut u64, width: &mut u64| {
            let (lo, hi) = (lo.ceil() as i64, hi.floor() as i64);
            let (lo, hi) = (lo.max(0), hi.min(w - 1));
            if lo > hi {
                return;
            }
            let cells = &row[lo as usize..=hi as usize];
            *n += cells.iter().filter(|&&v| v != 0).count() as u64;
            *width += cells.len() as u64;
        };
        count(x - on_half, x + on_half, &mut on, &mut on_w);
        count(x - b1, x - b0, &mut beside, &mut beside_w);
        count(x + b0, x + b1, &mut beside, &mut beside_w);
    }
    if on_w == 0 || beside_w == 0 {
        return 0.0;
    }
    let on_density = on as f64 / on_w as f64;
    let beside_density = (beside + 1) as f64 / beside_w as f64;
    on_density / beside_density
}

/// The lane finder for one video: geometry and thresholds fixed at construction.
#[derive(Clone, Debug)]
pub struct LaneFinder {
    pub config: LaneConfig,
    pub warp: BirdsEyeWarp,
    pub scale: ViewScale,
    mask_params: MaskParams,
    search: SearchParams,
    checks: CheckParams,
}

/// `Send` is required: measurements cross from the sequential stage to the overlay/encoder.
const _: fn() = || {
    fn assert_send<T: Send>() {}
    assert_send::<LaneMeasurement>();
    assert_send::<BirdsEyeBuffers>();
    assert_send::<LaneFinder>();
};

impl LaneFinder {
    /// Validate `config` and build the per-video tables for `frame_w x frame_h` frames.
    ///
    /// # Errors
    /// Whatever [`LaneConfig::validate`] and [`BirdsEyeWarp::new`] report, and
    /// [`LaneError::FrameSize`] for frames smaller than 16x16.
    pub fn new(
        config: &LaneConfig,
        frame_w: usize,
        frame_h: usize,
        camera: Option<&CameraModel>,
    ) -> Result<Self, LaneError> {
        let (warp, scale) = birdseye_view(config, frame_w, frame_h, camera)?;
        let (xm, vehicle_x) = (scale.xm, scale.vehicle_x);
        let px = |m: f64| (m / xm).round().max(1.0) as usize;
        let s = &config.search;
        let search = SearchParams {
            windows: s.windows,
            margin: px(s.window_margin_m),
            min_fill: s.window_min_fill,
            prior_margin: s.prior_margin_m / xm,
            refine_margin: s.refine_margin_m / xm,
            base_min: px(s.base_min_width_m),
            base_max: px(s.base_max_width_m),
            base_max_offset: s.base_max_offset_m / xm,
            vehicle_x,
            smooth: px(0.2),
        };
        let area = config.warp.width * config.warp.height;
        Ok(LaneFinder {
            config: config.clone(),
            mask_params: MaskParams::new(&config.masks, xm),
            search,
            checks: CheckParams {
                min_pixels: (config.checks.min_line_pixel_fraction * area as f64).ceil() as usize,
                cfg: config.checks.clone(),
            },
            warp,
            scale,
        })
    }

    /// Stateless per-frame part: warp `frame` (a [`Yuv420`], or a decoded frame's [`Planes`]) to
    /// the bird's-eye view and compute the masks into `buffers`. Allocation-free after the first
    /// frame.
    pub fn prepare<'a>(&self, frame: impl Into<Planes<'a>>, buffers: &mut BirdsEyeBuffers) {
        let mut scratch = std::mem::take(&mut buffers.scratch);
        self.prepare_with(frame, buffers, &mut scratch);
        buffers.scratch = scratch;
    }

    /// [`Self::prepare`] with the masks' working memory (colour tables, row buffers) passed in
    /// instead of kept in `buffers`: the pipeline keeps one per worker, not one per frame in
    /// flight (docs/benchmarks.md, "Memory end to end").
    pub fn prepare_with<'a>(
        &self,
        frame: impl Into<Planes<'a>>,
        buffers: &mut BirdsEyeBuffers,
        scratch: &mut MaskScratch,
    ) {
        self.warp.remap.apply(frame, &mut buffers.view);
        masks::compute_masks(
            &buffers.view,
            &self.mask_params,
            &mut buffers.masks,
            scratch,
        );
    }

    /// Sequential part: find, fit and check the lines. With a `prior` (the previous or predicted
    /// fits) the narrow band around it is searched first; if that fails the checks, a full
    /// sliding-window search from the histogram is tried.
    pub fn measure(&self, buffers: &BirdsEyeBuffers, prior: Option<(Fit, Fit)>) -> LaneMeasurement {
        self.measure_traced(buffers, prior, None)
    }

    /// [`LaneFinder::measure`], also recording the search windows into `trace` (debug pictures).
    pub fn measure_traced(
        &self,
        buffers: &BirdsEyeBuffers,
        prior: Option<(Fit, Fit)>,
        mut trace: Option<&mut SearchTrace>,
    ) -> LaneMeasurement {
        let m = &buffers.masks;
        if let Some(t) = trace.as_deref_mut() {
            t.windows.clear();
            t.bases = None;
        }
        if m.width == 0 || m.height == 0 {
            return LaneMeasurement::rejected(Rejection::NoBases);
        }
        let mut from_prior = None;
        if let Some((l, r)) = prior {
            let accs = search::search_around(
                &m.combined,
                m.width,
                m.height,
                (&l, &r),
                self.search.prior_margin,
            );
            let mut meas = self.evaluate(m, accs);
            meas.from_prior = true;
            if meas.detected {
                return meas;
            }
            from_prior = Some(meas);
        }
        let full = match search::find_bases(&m.combined, m.width, m.height, &self.search) {
            Some(bases) => {
                let accs = search::sliding_windows(
                    &m.combined,
                    m.width,
                    m.height,
                    bases,
                    &self.search,
                    trace,
                );
                self.evaluate(m, accs)
            }
            None => LaneMeasurement::rejected(Rejection::NoBases),
        };
        // Report the full search unless it found nothing at all and the prior band found more.
        match from_prior {
            Some(p) if full.reason == Some(Rejection::NoBases) => p,
            _ => full,
        }
    }

    /// Fit both lines, refine the fit on the pixels near it, and run the sanity checks.
    fn evaluate(&self, m: &Masks, accs: (FitAccumulator, FitAccumulator)) -> LaneMeasurement {
        // Decide parallel or not on the broad first set of pixels: the refinement bands are
        // centred on the chosen model and would favour it.
        let (lf, rf, model) = match self.fit_pair(&accs, None) {
            Ok(f) => f,
            Err(r) => return LaneMeasurement::rejected(r),
        };
        // Two passes, the second with half the margin: each pulls the fit towards the line that
        // holds most pixels and drops blobs beside it.
        let (mut lf, mut rf) = (lf, rf);
        for margin in [self.search.refine_margin, self.search.refine_margin / 2.0] {
            let refined =
                search::search_around(&m.combined, m.width, m.height, (&lf.fit, &rf.fit), margin);
            // Nothing near the fit: keep it (and let the checks judge it).
            if let Ok((l, r, _)) = self.fit_pair(&refined, Some(model)) {
                (lf, rf) = (l, r);
            }
        }
        // A double line is one marking, and the lane's boundary is its stripe on the lane's side
        // (never the far one, with the near one inside the lane).
        let xm = self.scale.xm;
        if let Some(d) = double::inner_stripe_shift(m, &lf.fit, xm, true) {
            lf.fit[2] += d;
        }
        if let Some(d) = double::inner_stripe_shift(m, &rf.fit, xm, false) {
            rf.fit[2] += d;
        }
        self.finish(m, lf, rf)
    }

    /// Fit the two lines with `model`, or with the model the pixels support when `None`; also
    /// returns the model used.
    fn fit_pair(
        &self,
        (la, ra): &(FitAccumulator, FitAccumulator),
        model: Option<FitModel>,
    ) -> Result<(LineFit, LineFit, FitModel), Rejection> {
        let c = &self.checks.cfg;
        let fits = (la.solve(), ra.solve());
        let (Some(mut lf), Some(mut rf)) = fits else {
            let side = if fits.0.is_none() {
                Side::Left
            } else {
                Side::Right
            };
            return Err(Rejection::NoFit(side));
        };
        // The simplest model that fits not measurably worse than the next more flexible one:
        // parallel (shared a, b), then shared curvature (shared a: lines may converge, as a
        // pitch error of the flat-road warp makes them), then independent.
        let slack = self.config.search.parallel_slack_m / self.scale.xm;
        let within = |a: &(LineFit, LineFit), b: (&LineFit, &LineFit), slack: f64| {
            a.0.rms_px <= b.0.rms_px + slack && a.1.rms_px <= b.1.rms_px + slack
        };
        let shared = fit::solve_shared_curvature(la, ra);
        let par = fit::solve_parallel(la, ra);
        let model = match model {
            Some(m) => m,
            None => match (&par, &shared) {
                // Parallel whenever it is close to the free fits: on the Udacity stills it
                // places dashed lines best. Shared curvature (own slopes) is the fallback.
                (Some(p), _) if within(p, (&lf, &rf), slack) => FitModel::Parallel,
                (_, Some(sc)) if within(sc, (&lf, &rf), slack) => FitModel::SharedCurvature,
                _ => FitModel::Independent,
            },
        };
        match (model, par, shared) {
            (FitModel::Parallel, Some(p), _) => return Ok((p.0, p.1, model)),
            (FitModel::SharedCurvature, _, Some(sc)) => return Ok((sc.0, sc.1, model)),
            _ => {}
        }
        // Diverging lines (a lane split or merge): a short or sparse one (a single dash) still
        // cannot fix its own curvature, so it borrows the shape of the better-supported line.
        let support = |f: &LineFit| f.span * (f.pixels as f64).sqrt();
        if lf.span < c.min_line_span.max(0.5) && support(&rf) > support(&lf) {
            lf = la.solve_with_shape(&rf.fit).unwrap_or(lf);
        } else if rf.span < c.min_line_span.max(0.5) && support(&lf) > support(&rf) {
            rf = ra.solve_with_shape(&lf.fit).unwrap_or(rf);
        }
        Ok((lf, rf, FitModel::Independent))
    }

    /// Geometry and checks of a fitted pair.
    fn finish(&self, m: &Masks, lf: LineFit, rf: LineFit) -> LaneMeasurement {
        let (l, r) = (lf.fit, rf.fit);
        let s = &self.scale;
        let centre = geometry::centre_fit(&l, &r);
        let k = geometry::curvature_per_m(&centre, s.y_camera, s);
        let mut meas = LaneMeasurement {
            detected: true,
            reason: None,
            left_fit: l,
            right_fit: r,
            radius_m: geometry::radius_from_curvature(k),
            curvature_per_m: k,
            offset_m: geometry::offset_m(&l, &r, s),
            lane_width_m: geometry::width_m(&l, &r, s.y_car, s),
            left_pixels: lf.pixels,
            right_pixels: rf.pixels,
            left_residual_px: lf.rms_px,
            right_residual_px: rf.rms_px,
            from_prior: false,
        };
        meas.reason = self
            .check(&lf, &rf, &meas)
            .or_else(|| self.check_paint(m, &meas));
        meas.detected = meas.reason.is_none();
        meas
    }

    /// Both lines must be stripes of paint, denser in mask pixels on the fit than beside it
    /// (the last check: it reads the mask, the others only the fits).
    fn check_paint(&self, m: &Masks, meas: &LaneMeasurement) -> Option<Rejection> {
        let min = self.checks.cfg.min_stripe_contrast;
        if min <= 0.0 {
            return None;
        }
        for (side, fit) in [(Side::Left, &meas.left_fit), (Side::Right, &meas.right_fit)] {
            let contrast = stripe_contrast(m, fit, self.scale.xm);
            if contrast < min {
                return Some(Rejection::NotPaint {
                    side,
                    contrast,
                    min,
                });
            }
        }
        None
    }

    fn check(&self, lf: &LineFit, rf: &LineFit, meas: &LaneMeasurement) -> Option<Rejection> {
        let c = &self.checks.cfg;
        for (side, f) in [(Side::Left, lf), (Side::Right, rf)] {
            if f.pixels < self.checks.min_pixels {
                return Some(Rejection::TooFewPixels {
                    side,
                    pixels: f.pixels,
                    min: self.checks.min_pixels,
                });
            }
        }
        // One line must cover a good part of the view; the other may be a dash or two whose
        // shape was borrowed above.
        let best_span = lf.span.max(rf.span);
        if best_span < c.min_line_span {
            let side = if lf.span < rf.span {
                Side::Left
            } else {
                Side::Right
            };
            return Some(Rejection::TooShort {
                side,
                span: best_span,
                min: c.min_line_span,
            });
        }
        for (side, f) in [(Side::Left, lf), (Side::Right, rf)] {
            let rms_m = f.rms_px * self.scale.xm;
            if rms_m > c.max_residual_m {
                return Some(Rejection::Residual {
                    side,
                    rms_m,
                    max: c.max_residual_m,
                });
            }
        }
        let h = self.scale.y_car;
        let (mut wmin, mut wmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..=4 {
            let y = h * i as f64 / 4.0;
            let wm = geometry::width_m(&meas.left_fit, &meas.right_fit, y, &self.scale);
            wmin = wmin.min(wm);
            wmax = wmax.max(wm);
        }
        for wm in [wmin, wmax, meas.lane_width_m] {
            if !(c.min_lane_width_m..=c.max_lane_width_m).contains(&wm) {
                return Some(Rejection::LaneWidth {
                    width_m: wm,
                    min: c.min_lane_width_m,
                    max: c.max_lane_width_m,
                });
            }
        }
        // The lane must contain the car: its left line left of the camera's ground point, its
        // right line right of it (the offset is measured from the lane centre).
        if meas.offset_m.abs() >= meas.lane_width_m / 2.0 {
            return Some(Rejection::NotEgoLane {
                offset_m: meas.offset_m,
                width_m: meas.lane_width_m,
            });
        }
        if wmax - wmin > c.max_width_spread_m {
            return Some(Rejection::NotParallel {
                spread_m: wmax - wmin,
                max: c.max_width_spread_m,
            });
        }
        // Each line must be plausibly curved on its own, not only their mean.
        for f in [&meas.left_fit, &meas.right_fit] {
            let k = geometry::curvature_per_m(f, h, &self.scale);
            let r = geometry::radius_from_curvature(k);
            if r < c.min_radius_m {
                return Some(Rejection::Curvature {
                    radius_m: r,
                    min: c.min_radius_m,
                });
            }
        }
        None
    }
}

#[cfg(test)]
mod tests;
