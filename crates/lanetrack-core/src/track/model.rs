//! The lane models: how the lane moves between frames ([`LaneTransition`]: `F`, `Q`) and what a
//! line's parabola fit should read for a given lane ([`LineModel`], [`PairModel`]: `h`, `H`, `R`).
//! The state vector and the reasons for it are described in the [`super`] module doc.

#![allow(non_snake_case)] // F, H, Q, R, P as in the formulas.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::config::{MeasurementNoise, ProcessNoise};
use super::ekf::{ObservationModel, TransitionModel};
use super::observation::{curvature_of, eval_fit, fit_through, BirdsEyeScale, LineObservation};

/// Number of state variables.
pub const N: usize = 6;
/// Lateral position of the lane centre at the car, metres right of the car.
pub const CENTRE: usize = 0;
/// `dx/ds` of the lane centre at the car: tangent of the lane heading relative to the car.
pub const SLOPE: usize = 1;
/// `d²x/ds²` of the lane centre at the car, 1/m (the curvature, for small slopes).
pub const CURVATURE: usize = 2;
/// `d³x/ds³`: how fast the curvature changes with distance, 1/m² (the clothoid parameter).
pub const CURVATURE_RATE: usize = 3;
/// Lane width across the lane, metres.
pub const WIDTH: usize = 4;
/// How fast the view's lateral scale grows with distance, 1/m: the view is made for one road
/// plane, and where the road ahead rises out of it (a grade change, or the car pitching on its
/// springs) the far road shows higher in the picture, as if the horizon had moved up by `δ`
/// rows. The view then places a point `s` metres ahead (from the camera) at `s' = s/(1 − p·s)`
/// and `p·s'` too wide, with `p = δ/(f·h)` (focal length in pixels, camera height in metres):
/// about 0.012 /m for a 1° grade change seen from 1.5 m, 35 % too wide at 30 m. Modelling it
/// keeps the lane's width and shape true while the lines spread apart in the view.
pub const PITCH: usize = 5;

pub type State = SVector<f64, N>;
pub type Covariance = SMatrix<f64, N, N>;

/// Rows of the bird's-eye view, as fractions of the bottom row index, at which a parabola fit is
/// sampled to form a measurement. Three distinct rows carry exactly the information of the three
/// coefficients, so nothing is thrown away, but the numbers are positions in pixels with a plain
/// meaning (and a plain noise model) instead of coefficients with wildly different scales.
pub const MEASUREMENT_ROW_FRACTIONS: [f64; 3] = [1.0, 0.5, 0.0];

/// The bird's-eye rows that [`MEASUREMENT_ROW_FRACTIONS`] name for this view.
pub fn measurement_rows(scale: &BirdsEyeScale) -> [f64; 3] {
    MEASUREMENT_ROW_FRACTIONS.map(|f| f * scale.bottom_row())
}

/// Which boundary of the lane a line is.
pub use super::side::Side;

/// Lateral position `x_c(s)` of the lane centre and its slope `x_c'(s)`, `s` metres ahead.
pub fn centre_at(x: &State, s: f64) -> (f64, f64) {
    let (c, t, k, kr) = (x[CENTRE], x[SLOPE], x[CURVATURE], x[CURVATURE_RATE]);
    let pos = c + s * (t + s * (k / 2.0 + s * kr / 6.0));
    let slope = t + s * (k + s * kr / 2.0);
    (pos, slope)
}

/// Lateral position, metres right of the car, of one boundary `s` metres ahead.
///
/// A curve at perpendicular distance `w/2` from the centre line lies `w/2 · √(1 + x_c'²)` from it
/// horizontally (along a bird's-eye row); this is the non-linearity that makes the filter an EKF.
pub fn boundary_at(x: &State, side: Side, s: f64) -> f64 {
    let (pos, slope) = centre_at(x, s);
    pos + side.sign() * 0.5 * x[WIDTH] * (1.0 + slope * slope).sqrt()
}

/// Where the bird's-eye view shows the boundary of [`boundary_at`], metres right of the car,
/// `s` metres ahead by the view's own scale (see [`PITCH`]). A point `X` metres to the side at a
/// true distance `s/(1 + p·s)` shows at `X·(1 + p·s)`; to second order in `s` that is the
/// boundary moved sideways by `p·s` times its own offset at the car (the curvature term's
/// changes cancel), so the pitch spreads the two lines apart linearly and leaves the lane's
/// shape to the other variables. The exact form would let the pitch trade against the
/// curvature rate on a single line, which it cannot tell apart.
pub fn boundary_in_view(x: &State, side: Side, s: f64) -> f64 {
    boundary_at(x, side, s) + x[PITCH] * s * boundary_at(x, side, 0.0)
}

/// The parabola fits, bird's-eye pixels, that the state draws: the boundary sampled at the
/// measurement rows and interpolated, so a fit fed back as a measurement has zero innovation.
pub fn fits_of(x: &State, scale: &BirdsEyeScale) -> ([f64; 3], [f64; 3]) {
    let rows = measurement_rows(scale);
    let fit = |side| {
        let xs = rows.map(|y| scale.col_of_metres(boundary_in_view(x, side, scale.s_of_row(y))));
        fit_through(rows, xs)
    };
    (fit(Side::Left), fit(Side::Right))
}

/// Signed curvature at the car, 1/m, positive = the lane bends right.
pub fn curvature_at_car(x: &State) -> f64 {
    curvature_of(x[SLOPE], x[CURVATURE])
}

/// The state after relabelling the lane as its neighbour `side` (a lane change): the centre moves
/// one lane width across, everything else is shared by neighbouring lanes.
///
/// Returns the shifted state and the Jacobian `G` of the shift, so the caller can carry the
/// covariance across as `G P Gᵀ` instead of pretending the shift is exact.
pub fn shifted_to_neighbour(x: &State, side: Side) -> (State, Covariance) {
    let t = x[SLOPE];
    let w = x[WIDTH];
    let root = (1.0 + t * t).sqrt();
    let mut shifted = *x;
    shifted[CENTRE] += side.sign() * w * root;
    let mut G = Covariance::identity();
    G[(CENTRE, SLOPE)] = side.sign() * w * t / root;
    G[(CENTRE, WIDTH)] = side.sign() * root;
    (shifted, G)
}

/// The road changes smoothly: a lane whose geometry relative to the car is steady except for the
/// car's own drift and the road's curvature changing along its length.
///
/// With `d = v·dt` metres travelled, `τ` the slope time constant and `e = exp(−dt/τ)`,
///
/// ```text
///       ⎡ 1  vτ(1−e)  0  0  0 ⎤   centre    += ∫ slope · v dt   (heading error makes the car drift)
///       ⎢ 0  e        0  0  0 ⎥   slope     decays towards 0   (the driver steers it away)
///   F = ⎢ 0  0        1  d  0 ⎥   curvature += curvature_rate · d (a clothoid road)
///       ⎢ 0  0        0  1  0 ⎥   curvature_rate random walk
///       ⎣ 0  0        0  0  1 ⎦   width       random walk
/// ```
///
/// The curvature does *not* feed the centre and slope: the car yaws to follow the road, so the
/// bend stays ahead of it. `Q` is the exact discretisation of white noise of spectral density `q`
/// on the derivative of slope, curvature rate and width (plus a small direct term on centre and
/// curvature). For the curvature pair it is `q · [[d²dt/3, d·dt/2], [d·dt/2, dt]]`; for the
/// centre/slope pair, the Ornstein–Uhlenbeck version of the same, in [`slope_pair_noise`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneTransition {
    pub speed_mps: f64,
    pub noise: ProcessNoise,
}

impl TransitionModel<N> for LaneTransition {
    #[rustfmt::skip]
    fn F(&self, dt: f64) -> Covariance {
        let v = self.speed_mps;
        let d = v * dt;
        let tau = self.noise.slope_time_constant_s;
        let one_minus_e = -(-dt / tau).exp_m1();
        let e = 1.0 - one_minus_e;
        let drift = v * tau * one_minus_e;
        let pitch_e = (-dt / self.noise.pitch_time_constant_s).exp();
        Covariance::from_row_slice(&[
            1.0, drift, 0.0, 0.0, 0.0, 0.0,
            0.0, e,     0.0, 0.0, 0.0, 0.0,
            0.0, 0.0,   1.0, d,   0.0, 0.0,
            0.0, 0.0,   0.0, 1.0, 0.0, 0.0,
            0.0, 0.0,   0.0, 0.0, 1.0, 0.0,
            0.0, 0.0,   0.0, 0.0, 0.0, pitch_e,
        ])
    }

    #[rustfmt::skip]
    fn Q(&self, dt: f64) -> Covariance {
        let d = self.speed_mps * dt;
        let q = &self.noise;
        let (qc, qk, qr, qw) = (q.centre_psd, q.curvature_psd, q.curvature_rate_psd, q.width_psd);
        let [cc, ct, tt] = slope_pair_noise(q.slope_psd, self.speed_mps, q.slope_time_constant_s, dt);
        let a = d * d * dt / 3.0;
        let b = d * dt / 2.0;
        // The pitch is an Ornstein–Uhlenbeck process: the road's grade changes and returns.
        let tau_p = q.pitch_time_constant_s;
        let qp = q.pitch_psd * tau_p / 2.0 * -(-2.0 * dt / tau_p).exp_m1();
        Covariance::from_row_slice(&[
            qc * dt + cc, ct,  0.0,              0.0,     0.0,     0.0,
            ct,           tt,  0.0,              0.0,     0.0,     0.0,
            0.0,          0.0, qk * dt + qr * a, qr * b,  0.0,     0.0,
            0.0,          0.0, qr * b,           qr * dt, 0.0,     0.0,
            0.0,          0.0, 0.0,              0.0,     qw * dt, 0.0,
            0.0,          0.0, 0.0,              0.0,     0.0,     qp,
        ])
    }
}

/// `[Q_cc, Q_ct, Q_tt]` of the centre/slope pair for white noise of density `q` on the slope,
/// which decays with time constant `tau` and drives the centre at speed `v`:
///
/// ```text
/// Q_tt = q τ/2 (1 − e²)
/// Q_ct = q v τ²/2 (1 − e)²
/// Q_cc = q v² τ³ g(dt/τ),   g(u) = u − 2(1 − e^{−u}) + (1 − e^{−2u})/2
/// ```
///
/// `g` cancels catastrophically for small `u` (it is `u³/3 − u⁴/4 + …`), so there its series is
/// used; without that, `Q` loses positive definiteness for long time constants.
pub fn slope_pair_noise(q: f64, v: f64, tau: f64, dt: f64) -> [f64; 3] {
    let u = dt / tau;
    let one_minus_e = -(-u).exp_m1();
    let one_minus_e2 = -(-2.0 * u).exp_m1();
    let g = if u < 1e-2 {
        u * u * u * (1.0 / 3.0 + u * (-1.0 / 4.0 + u * (7.0 / 60.0)))
    } else {
        u - 2.0 * one_minus_e + 0.5 * one_minus_e2
    };
    [
        q * v * v * tau * tau * tau * g,
        q * v * tau * tau / 2.0 * one_minus_e * one_minus_e,
        q * tau / 2.0 * one_minus_e2,
    ]
}

/// One boundary's parabola, sampled at the three [`measurement_rows`], in bird's-eye pixels:
///
/// ```text
/// h_i(x) = W/2 + (x_c(s_i) ± w/2 · √(1 + x_c'(s_i)²)) / xm      s_i = (H − 1 − y_i) · ym
/// ```
///
/// `R` is diagonal: each row's standard deviation grows from `sigma_near_px` at the car to
/// `sigma_far_px` at the far end (fits are anchored by the dense pixels near the car and
/// extrapolate far away), the fit's own residual is added in quadrature, and the whole is inflated
/// when the fit rests on fewer than `reference_pixels` pixels (stated for a 400x480 view and
/// scaled with the view's area).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineModel {
    pub side: Side,
    /// Bird's-eye rows of the three samples.
    pub rows: [f64; 3],
    /// Distances ahead of the car of the three rows, metres.
    pub s: [f64; 3],
    pub centre_col: f64,
    pub xm_per_px: f64,
    /// Per-row measurement variances, px².
    pub variances: [f64; 3],
}

impl LineModel {
    /// The model for `side` with the noise that `line`'s quality calls for.
    pub fn new(
        side: Side,
        scale: &BirdsEyeScale,
        noise: &MeasurementNoise,
        line: &LineObservation,
    ) -> LineModel {
        let rows = measurement_rows(scale);
        let s = rows.map(|y| scale.s_of_row(y));
        // Noise grows from the near edge of the view to its far edge.
        let (near, reach) = (scale.view_start_m(), scale.look_ahead_m());
        let reference = noise.reference_pixels * scale.pixel_count_scale();
        let starved = (reference / line.pixels.max(1) as f64).max(1.0);
        let variances = s.map(|si| {
            let f = (si - near) / (reach - near);
            let sigma = noise.sigma_near_px + (noise.sigma_far_px - noise.sigma_near_px) * f * f;
            (sigma * sigma + line.residual_px * line.residual_px) * starved
        });
        LineModel {
            side,
            rows,
            s,
            centre_col: scale.centre_col(),
            xm_per_px: scale.xm_per_px,
            variances,
        }
    }

    /// The measurement vector `z` for a fit: its columns at the three rows.
    pub fn z(&self, fit: &[f64; 3]) -> Vector3<f64> {
        Vector3::from(self.rows.map(|y| eval_fit(fit, y)))
    }
}

impl ObservationModel<N, 3> for LineModel {
    fn h(&self, x: &State) -> Vector3<f64> {
        Vector3::from(
            self.s
                .map(|s| self.centre_col + boundary_in_view(x, self.side, s) / self.xm_per_px),
        )
    }

    fn H(&self, x: &State) -> SMatrix<f64, 3, N> {
        let sign = self.side.sign();
        let half_w = 0.5 * x[WIDTH];
        // The boundary at the car, which the pitch term scales: c ± w/2·√(1 + t²).
        let (t, p) = (x[SLOPE], x[PITCH]);
        let root0 = (1.0 + t * t).sqrt();
        let mut H = SMatrix::<f64, 3, N>::zeros();
        for (i, &s) in self.s.iter().enumerate() {
            let (_, slope) = centre_at(x, s);
            let root = (1.0 + slope * slope).sqrt();
            // ∂/∂(slope at s) of the width term, times ∂(slope at s)/∂(state) below.
            let g = sign * half_w * slope / root;
            let ps = p * s;
            H[(i, CENTRE)] = 1.0 + ps;
            H[(i, SLOPE)] = s + g + ps * sign * half_w * t / root0;
            H[(i, CURVATURE)] = s * s / 2.0 + g * s;
            H[(i, CURVATURE_RATE)] = s * s * s / 6.0 + g * s * s / 2.0;
            H[(i, WIDTH)] = sign * 0.5 * (root + ps * root0);
            H[(i, PITCH)] = s * boundary_at(x, self.side, 0.0);
        }
        H / self.xm_per_px
    }

    fn R(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::from(self.variances))
    }
}

/// Both boundaries at once: the two [`LineModel`]s stacked, left first. Their noises are
/// independent, so `R` is block-diagonal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairModel {
    pub left: LineModel,
    pub right: LineModel,
}

impl PairModel {
    pub fn z(&self, left: &[f64; 3], right: &[f64; 3]) -> SVector<f64, 6> {
        let (l, r) = (self.left.z(left), self.right.z(right));
        SVector::<f64, 6>::from([l[0], l[1], l[2], r[0], r[1], r[2]])
    }
}

impl ObservationModel<N, 6> for PairModel {
    fn h(&self, x: &State) -> SVector<f64, 6> {
        let (l, r) = (self.left.h(x), self.right.h(x));
        SVector::<f64, 6>::from([l[0], l[1], l[2], r[0], r[1], r[2]])
    }

    fn H(&self, x: &State) -> SMatrix<f64, 6, N> {
        let mut H = SMatrix::<f64, 6, N>::zeros();
        H.fixed_view_mut::<3, N>(0, 0).copy_from(&self.left.H(x));
        H.fixed_view_mut::<3, N>(3, 0).copy_from(&self.right.H(x));
        H
    }

    fn R(&self) -> SMatrix<f64, 6, 6> {
        let mut R = SMatrix::<f64, 6, 6>::zeros();
        R.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.left.R());
        R.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.right.R());
        R
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::config::TrackerConfig;
    use crate::track::observation::RawGeometry;

    fn curved_state() -> State {
        State::from([0.25, 0.02, 1.0 / 900.0, -2e-5, 3.6, 0.008])
    }

    fn line_model(side: Side) -> LineModel {
        let line = LineObservation {
            fit: [0.0; 3],
            pixels: 5000,
            residual_px: 2.0,
        };
        LineModel::new(
            side,
            &BirdsEyeScale::UDACITY,
            &TrackerConfig::default().measurement,
            &line,
        )
    }

    /// Central differences with a step scaled to each variable's magnitude.
    fn numeric_jacobian(model: &LineModel, x: &State) -> SMatrix<f64, 3, N> {
        let steps = [1e-4, 1e-6, 1e-7, 1e-9, 1e-4, 1e-7];
        let mut J = SMatrix::<f64, 3, N>::zeros();
        for (j, &eps) in steps.iter().enumerate() {
            let mut up = *x;
            let mut down = *x;
            up[j] += eps;
            down[j] -= eps;
            J.set_column(j, &((model.h(&up) - model.h(&down)) / (2.0 * eps)));
        }
        J
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        for side in [Side::Left, Side::Right] {
            let model = line_model(side);
            for x in [
                curved_state(),
                State::from([-1.0, -0.08, -1.0 / 300.0, 1e-4, 3.2, -0.01]),
                State::from([-1.0, -0.08, -1.0 / 300.0, 1e-4, 3.2, 0.0]),
            ] {
                let analytic = model.H(&x);
                let numeric = numeric_jacobian(&model, &x);
                for (a, n) in analytic.iter().zip(numeric.iter()) {
                    assert!(
                        (a - n).abs() <= 1e-5 * n.abs().max(1.0),
                        "{side:?}: analytic {a} vs numeric {n}\n{analytic}\n{numeric}"
                    );
                }
            }
        }
    }

    #[test]
    fn jacobian_slope_column_sees_the_width_nonlinearity() {
        // With a sloped lane the width term adds to ∂h/∂slope with opposite signs on the two sides:
        // without it the two rows at the car would be identical.
        let x = curved_state();
        let l = line_model(Side::Left).H(&x);
        let r = line_model(Side::Right).H(&x);
        assert!((l[(0, SLOPE)] - r[(0, SLOPE)]).abs() > 1.0);
    }

    #[test]
    fn fits_of_state_read_back_as_the_same_geometry() {
        let scale = BirdsEyeScale::UDACITY;
        let x = State::from([0.3, 0.01, 1e-3, 0.0, 3.7, 0.0]);
        let (l, r) = fits_of(&x, &scale);
        let g = RawGeometry::from_pair(&l, &r, &scale);
        // The parabola through three samples of a cubic is not the cubic, but with a zero
        // curvature rate the boundaries are parabolas up to the small width non-linearity.
        assert!((g.centre_m - 0.3).abs() < 1e-3, "{g:?}");
        assert!((g.slope - 0.01).abs() < 1e-3, "{g:?}");
        assert!((g.width_m - 3.7).abs() < 1e-3, "{g:?}");
        assert!((g.second_derivative - 1e-3).abs() < 5e-5, "{g:?}");
    }

    #[test]
    fn fits_of_state_give_zero_innovation() {
        let scale = BirdsEyeScale::UDACITY;
        let x = curved_state();
        let (l, _) = fits_of(&x, &scale);
        let m = line_model(Side::Left);
        let y = m.z(&l) - m.h(&x);
        assert!(y.amax() < 1e-9, "{y}");
    }

    #[test]
    fn measurement_noise_grows_with_distance_residual_and_few_pixels() {
        let scale = BirdsEyeScale::UDACITY;
        let noise = TrackerConfig::default().measurement;
        let line = |pixels, residual_px| LineObservation {
            fit: [0.0; 3],
            pixels,
            residual_px,
        };
        let good = LineModel::new(Side::Left, &scale, &noise, &line(5000, 1.0)).variances;
        assert!(good[0] < good[1] && good[1] < good[2], "{good:?}");
        let rough = LineModel::new(Side::Left, &scale, &noise, &line(5000, 8.0)).variances;
        let sparse = LineModel::new(Side::Left, &scale, &noise, &line(200, 1.0)).variances;
        // 640x720 is 2.4 times the 400x480 view the pixel counts are stated for.
        let starved = noise.reference_pixels * 2.4 / 200.0;
        for i in 0..3 {
            assert!(rough[i] > good[i]);
            assert!((sparse[i] / good[i] - starved).abs() < 1e-9);
        }
        // The same road at half the rows has half the pixels: equally trusted.
        let half = BirdsEyeScale {
            height_px: scale.height_px / 2,
            ym_per_px: scale.ym_per_px * 2.0,
            ..scale
        };
        let sparse_half = LineModel::new(Side::Left, &half, &noise, &line(100, 1.0)).variances;
        let good_half = LineModel::new(Side::Left, &half, &noise, &line(2500, 1.0)).variances;
        for i in 0..3 {
            assert!((sparse_half[i] / good_half[i] - starved).abs() < 1e-9);
        }
    }

    #[test]
    fn lane_change_shift_moves_centre_onto_neighbour() {
        let x = curved_state();
        let (shifted, G) = shifted_to_neighbour(&x, Side::Right);
        // The old right boundary is the new left boundary, at every distance ahead.
        for s in [0.0, 10.0, 30.0] {
            let old_right = boundary_at(&x, Side::Right, s);
            let new_left = boundary_at(&shifted, Side::Left, s);
            assert!((old_right - new_left).abs() < 0.02, "s={s}");
        }
        // G is the Jacobian of the shift.
        let eps = 1e-6;
        let mut up = x;
        up[WIDTH] += eps;
        let d = (shifted_to_neighbour(&up, Side::Right).0[CENTRE] - shifted[CENTRE]) / eps;
        assert!((d - G[(CENTRE, WIDTH)]).abs() < 1e-6);
    }

    #[test]
    fn slope_noise_series_and_closed_form_agree_where_they_meet() {
        // At the switch-over the series must match the closed form it replaces.
        let (tau, u) = (2.0f64, 0.99e-2f64);
        let e1 = -(-u).exp_m1();
        let e2 = -(-2.0 * u).exp_m1();
        let closed = tau * tau * tau * (u - 2.0 * e1 + 0.5 * e2);
        let series = slope_pair_noise(1.0, 1.0, tau, u * tau)[0];
        assert!((closed - series).abs() < 1e-6 * series, "{closed} {series}");
        // Long time constant: the pair tends to the integrated random walk q·[d²dt/3, d·dt/2, dt].
        let dt = 0.04;
        let [cc, ct, tt] = slope_pair_noise(1.0, 25.0, 1e3, dt);
        let d = 25.0 * dt;
        assert!((cc - d * d * dt / 3.0).abs() < 1e-3 * cc);
        assert!((ct - d * dt / 2.0).abs() < 1e-3 * ct);
        assert!((tt - dt).abs() < 1e-3 * tt);
    }

    #[test]
    fn process_noise_is_symmetric_positive_definite() {
        let tr = LaneTransition {
            speed_mps: 25.0,
            noise: TrackerConfig::default().process,
        };
        for dt in [1e-3, 0.04, 1.0] {
            let Q = tr.Q(dt);
            assert_eq!(Q, Q.transpose());
            assert!(Q.cholesky().is_some(), "dt={dt}");
        }
    }
}
