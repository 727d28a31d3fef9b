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

mod checks;
pub mod config;
pub mod crossing;
pub mod double;
pub mod error;
pub mod far;
pub mod fit;
pub mod geometry;
pub mod light;
pub mod masks;
mod rejection;
pub mod search;
pub mod still;
mod stripe;
pub mod warp;

use crate::camera::CameraModel;
use crate::color::ColorInfo;
use crate::frame::{Planes, Yuv420};
use crate::track::PerSide;
use far::{FarBand, FarGeometry};

pub use config::LaneConfig;
pub use error::LaneError;
pub use fit::{fit_x, Fit};
use fit::{FitAccumulator, LineFit};
pub use geometry::birdseye_view;
use geometry::ViewScale;
use light::{LightConfig, LightReport, LightScratch};
pub use masks::MaskScratch;
use masks::{MaskParams, Masks};
pub use rejection::Rejection;
use search::{SearchParams, SearchTrace};
pub use warp::{BirdsEyeWarp, Target};

/// Which line a check refers to.
pub use crate::track::Side;

/// One frame's lane measurement. Geometry fields are `NaN` when no fit exists; when
/// `detected` is false they describe the rejected fit and must not be used as lane state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneMeasurement {
    pub detected: bool,
    /// Why not detected; `None` when detected.
    pub reason: Option<Rejection>,
    /// Each line's `[a, b, c]` of `x = a·y² + b·y + c` in bird's-eye pixels, row 0 at the top.
    pub fit: PerSide<Fit>,
    /// Radius of curvature of the lane centre at the car, metres (infinite when straight).
    pub radius_m: f64,
    /// Signed curvature at the car, 1/m, positive = bending right (finite, for filters).
    pub curvature_per_m: f64,
    /// Vehicle offset from the lane centre, metres, positive = vehicle right of centre.
    pub offset_m: f64,
    /// Lane width at the car, metres.
    pub lane_width_m: f64,
    /// Each line's pixels.
    pub pixels: PerSide<usize>,
    /// RMS distance of each line's pixels from its fit, bird's-eye pixels.
    pub residual_px: PerSide<f64>,
    /// Whether the result came from the narrow search around the prior.
    pub from_prior: bool,
}

impl LaneMeasurement {
    fn rejected(reason: Rejection) -> Self {
        LaneMeasurement {
            detected: false,
            reason: Some(reason),
            fit: PerSide::new([f64::NAN; 3], [f64::NAN; 3]),
            radius_m: f64::NAN,
            curvature_per_m: f64::NAN,
            offset_m: f64::NAN,
            lane_width_m: f64::NAN,
            pixels: PerSide::new(0, 0),
            residual_px: PerSide::new(f64::NAN, f64::NAN),
            from_prior: false,
        }
    }

    /// Both fits, when the measurement is `detected`.
    pub fn fits(&self) -> Option<PerSide<Fit>> {
        self.detected.then_some(self.fit)
    }
}

/// Per-worker memory for [`LaneFinder::prepare`]: the bird's-eye view and its masks. Allocated on
/// first use and reused for every later frame.
#[derive(Clone, Debug)]
pub struct BirdsEyeBuffers {
    /// The bird's-eye view, its luma after the light adaptation.
    pub view: Yuv420,
    pub masks: Masks,
    /// What the light adaptation did to this frame.
    pub light: LightReport,
    /// The picture's rows past the view's far edge, where the lines are followed.
    pub far: FarBand,
    scratch: MaskScratch,
    light_scratch: LightScratch,
}

impl Default for BirdsEyeBuffers {
    fn default() -> Self {
        BirdsEyeBuffers {
            view: Yuv420::new(0, 0, ColorInfo::default()),
            masks: Masks::default(),
            light: LightReport::default(),
            far: FarBand::default(),
            scratch: MaskScratch::default(),
            light_scratch: LightScratch::default(),
        }
    }
}

/// The light adaptation of one frame, for debug pictures: the bird's-eye view as warped, and the
/// luma after each step that ran.
#[derive(Clone, Debug)]
pub struct LightTrace {
    pub raw: Yuv420,
    pub steps: Vec<(&'static str, Vec<u8>)>,
}

impl Default for LightTrace {
    fn default() -> Self {
        LightTrace {
            raw: Yuv420::new(0, 0, ColorInfo::default()),
            steps: Vec::new(),
        }
    }
}

impl BirdsEyeBuffers {
    /// Take from `from` what the sequential search reads: the combined mask and the view's
    /// luma (the crosswalk check compares stripes with the lines there), or with `view` the
    /// whole bird's-eye view (the debug pictures draw it), leaving out the other masks. The
    /// pipeline prepares into one set of buffers per worker and keeps this much per frame in
    /// flight. Without `view` the kept view's chroma planes are stale.
    pub fn keep_from(&mut self, from: &BirdsEyeBuffers, view: bool) {
        let (m, f) = (&mut self.masks, &from.masks);
        (m.width, m.height) = (f.width, f.height);
        m.combined.clone_from(&f.combined);
        self.far.clone_from(&from.far);
        if view {
            self.view.clone_from(&from.view);
        } else {
            let (v, f) = (&mut self.view, &from.view);
            (v.width, v.height) = (f.width, f.height);
            v.y.clone_from(&f.y);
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

/// The lane finder for one video: geometry and thresholds fixed at construction.
#[derive(Clone, Debug)]
pub struct LaneFinder {
    pub config: LaneConfig,
    pub warp: BirdsEyeWarp,
    pub scale: ViewScale,
    mask_params: MaskParams,
    light: LightConfig,
    search: SearchParams,
    checks: CheckParams,
    far: FarGeometry,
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
            max_row_spread: s.max_row_spread_m / xm,
        };
        let area = config.warp.width * config.warp.height;
        Ok(LaneFinder {
            config: config.clone(),
            mask_params: MaskParams::new(&config.masks, xm),
            light: config.masks.light(),
            search,
            checks: CheckParams {
                min_pixels: (config.checks.min_line_pixel_fraction * area as f64).ceil() as usize,
                cfg: config.checks.clone(),
            },
            far: FarGeometry::new(&warp, xm, scale.ym),
            warp,
            scale,
        })
    }

    /// Stateless per-frame part: warp `frame` (a [`Yuv420`], or a decoded frame's [`Planes`]) to
    /// the bird's-eye view, adapt its luma to the light ([`light`]) and compute the masks into
    /// `buffers`. Allocation-free after the first frame.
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
        self.prepare_traced_with(frame, buffers, scratch, None);
    }

    /// [`LaneFinder::prepare`], also keeping the bird's-eye view before the light adaptation and
    /// the luma after each of its steps that ran (`frame --stages`).
    pub fn prepare_traced<'a>(
        &self,
        frame: impl Into<Planes<'a>>,
        buffers: &mut BirdsEyeBuffers,
        trace: Option<&mut LightTrace>,
    ) {
        let mut scratch = std::mem::take(&mut buffers.scratch);
        self.prepare_traced_with(frame, buffers, &mut scratch, trace);
        buffers.scratch = scratch;
    }

    fn prepare_traced_with<'a>(
        &self,
        frame: impl Into<Planes<'a>>,
        buffers: &mut BirdsEyeBuffers,
        scratch: &mut MaskScratch,
        mut trace: Option<&mut LightTrace>,
    ) {
        let frame = frame.into();
        self.far.copy_band(&frame, &mut buffers.far);
        self.warp.remap.apply(frame, &mut buffers.view);
        if let Some(t) = trace.as_deref_mut() {
            t.raw = buffers.view.clone();
            t.steps.clear();
        }
        let v = &mut buffers.view;
        buffers.light = light::adapt(
            &mut v.y,
            (v.width, v.height),
            &self.light,
            &mut buffers.light_scratch,
            trace.map(|t| &mut t.steps),
        );
        if buffers.light.changed_luma() {
            light::keep_chromaticity(&buffers.light_scratch.before, v);
        }
        let scale = buffers.light.threshold_scale;
        let scaled;
        let params = if scale == 1.0 {
            &self.mask_params
        } else {
            scaled = self.mask_params.with_floors_scaled(scale);
            &scaled
        };
        masks::compute_masks(&buffers.view, params, &mut buffers.masks, scratch);
    }

    /// Sequential part: find, fit and check the lines. With a `prior` (the previous or predicted
    /// fits) the narrow band around it is searched first; if that fails the checks, a full
    /// sliding-window search from the histogram is tried.
    pub fn measure(
        &self,
        buffers: &BirdsEyeBuffers,
        prior: Option<PerSide<Fit>>,
    ) -> LaneMeasurement {
        self.measure_traced(buffers, prior, None)
    }

    /// The line `fit` at rows `rows` of the decoded frame, followed in the picture past the
    /// view's far edge ([`far::line_points`]).
    pub fn line_points(&self, buffers: &BirdsEyeBuffers, fit: &Fit, rows: &[u32]) -> Vec<f64> {
        far::line_points(&self.warp, &self.far, &buffers.far, fit, rows)
    }

    /// [`LaneFinder::measure`], also recording the search windows into `trace` (debug pictures).
    pub fn measure_traced(
        &self,
        buffers: &BirdsEyeBuffers,
        prior: Option<PerSide<Fit>>,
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
        if let Some(PerSide { left: l, right: r }) = prior {
            let accs = search::search_around(
                &m.combined,
                (m.width, m.height),
                (&l, &r),
                self.search.prior_margin,
                self.search.max_row_spread,
            );
            let mut meas = self.evaluate(buffers, accs);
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
                self.evaluate(buffers, accs)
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
    fn evaluate(
        &self,
        buffers: &BirdsEyeBuffers,
        accs: (FitAccumulator, FitAccumulator),
    ) -> LaneMeasurement {
        let m = &buffers.masks;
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
            let refined = search::search_around(
                &m.combined,
                (m.width, m.height),
                (&lf.fit, &rf.fit),
                margin,
                self.search.max_row_spread,
            );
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
        self.finish(buffers, lf, rf)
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
    fn finish(&self, buffers: &BirdsEyeBuffers, lf: LineFit, rf: LineFit) -> LaneMeasurement {
        let m = &buffers.masks;
        let (l, r) = (lf.fit, rf.fit);
        let s = &self.scale;
        let centre = geometry::centre_fit(&l, &r);
        let k = geometry::curvature_per_m(&centre, s.y_camera, s);
        let mut meas = LaneMeasurement {
            detected: true,
            reason: None,
            fit: PerSide::new(l, r),
            radius_m: geometry::radius_from_curvature(k),
            curvature_per_m: k,
            offset_m: geometry::offset_m(&l, &r, s),
            lane_width_m: geometry::width_m(&l, &r, s.y_car, s),
            pixels: PerSide::new(lf.pixels, rf.pixels),
            residual_px: PerSide::new(lf.rms_px, rf.rms_px),
            from_prior: false,
        };
        // First: across a crosswalk there is no lane, whatever the other checks say of the
        // pair (a crosswalk's bars are found as lines), and the track must not coast across.
        meas.reason = crossing::find_crossing(
            m,
            &buffers.view.y,
            s,
            |y| {
                self.warp
                    .to_target(Target::Undistorted, s.vehicle_x, y)
                    .map(|p| p.1)
            },
            (&l, &r),
        )
        .map(|c| Rejection::Crossing {
            distance_m: c.distance_m,
        })
        .or_else(|| self.check(&lf, &rf, &meas))
        .or_else(|| self.check_paint(m, &meas));
        meas.detected = meas.reason.is_none();
        meas
    }
}

#[cfg(test)]
mod tests;
