//! A small, allocation-free extended Kalman filter over static-size nalgebra matrices.
//!
//! The filter knows nothing about lanes: it is written against two traits, [`TransitionModel`]
//! (`F`, `Q`) and [`ObservationModel`] (`h`, `H`, `R`), so the lane models in
//! [`super::model`] can be read and tested on their own. The maths, in the usual notation:
//!
//! ```text
//! predict:  x⁻ = F x            P⁻ = F P Fᵀ + Q
//! innovate: y  = z − h(x⁻)      S  = H P⁻ Hᵀ + R        d² = yᵀ S⁻¹ y   (H = ∂h/∂x at x⁻)
//! update:   K  = P⁻ Hᵀ S⁻¹      x⁺ = x⁻ + K y
//!           P⁺ = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ                     (Joseph form)
//! ```
//!
//! The Joseph form costs two extra products but keeps `P` symmetric positive semi-definite under
//! rounding, which the short form `(I − K H) P⁻` does not; we also re-symmetrise after every step,
//! because a slowly growing skew part is what eventually breaks a Cholesky factorisation.
//! `S` is factorised by Cholesky rather than inverted: that is cheaper, and its failure is the
//! honest signal that the numbers have gone bad, which the caller turns into "reject".

// The maths is written with capital F, H, P, Q, R, S, K; keeping those names is what makes the
// code checkable against the formulas above.
#![allow(non_snake_case)]

use nalgebra::{SMatrix, SVector};
use thiserror::Error;

/// Why a filter step was refused. The filter state is never modified when an error is returned.
#[derive(Clone, Copy, Debug, Error, PartialEq, Eq)]
pub enum EkfError {
    /// The measurement, its prediction or its covariance contained NaN or infinity.
    #[error("measurement or its covariance is not finite")]
    NonFiniteMeasurement,
    /// `S = H P Hᵀ + R` could not be Cholesky-factorised.
    #[error("innovation covariance S is not positive definite")]
    InnovationNotPositiveDefinite,
    /// The update would have produced a non-finite state or covariance.
    #[error("update produced a non-finite state or covariance")]
    NonFiniteUpdate,
}

/// A Gaussian belief: mean `x` and covariance `P`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gaussian<const N: usize> {
    pub x: SVector<f64, N>,
    pub P: SMatrix<f64, N, N>,
}

/// How the state moves between two measurements `dt` seconds apart: `x⁻ = F x`, noise `Q`.
pub trait TransitionModel<const N: usize> {
    /// State transition matrix for an interval of `dt` seconds (`dt ≥ 0`).
    fn F(&self, dt: f64) -> SMatrix<f64, N, N>;
    /// Process noise covariance accumulated over `dt` seconds.
    fn Q(&self, dt: f64) -> SMatrix<f64, N, N>;
}

/// What a measurement of `M` numbers should read for a state: `z ≈ h(x) + v`, `v ~ N(0, R)`.
pub trait ObservationModel<const N: usize, const M: usize> {
    /// The expected measurement for state `x`.
    fn h(&self, x: &SVector<f64, N>) -> SVector<f64, M>;
    /// The Jacobian `∂h/∂x` evaluated at `x`.
    fn H(&self, x: &SVector<f64, N>) -> SMatrix<f64, M, N>;
    /// Measurement noise covariance.
    fn R(&self) -> SMatrix<f64, M, M>;
}

/// Everything the update needs from one measurement, computed once so that gating and updating
/// share the same linearisation.
#[derive(Clone, Copy, Debug)]
pub struct Innovation<const N: usize, const M: usize> {
    /// `y = z − h(x⁻)`.
    pub y: SVector<f64, M>,
    /// Jacobian at the prior mean.
    pub H: SMatrix<f64, M, N>,
    pub R: SMatrix<f64, M, M>,
    /// Inverse of `S = H P⁻ Hᵀ + R` (from its Cholesky factor).
    pub S_inv: SMatrix<f64, M, M>,
    /// Squared Mahalanobis distance `yᵀ S⁻¹ y`; chi-square with `M` degrees of freedom when the
    /// models are right.
    pub d2: f64,
}

/// Predict `dt` seconds ahead.
pub fn predict<const N: usize>(
    prior: &Gaussian<N>,
    model: &impl TransitionModel<N>,
    dt: f64,
) -> Gaussian<N> {
    let F = model.F(dt);
    let P = F * prior.P * F.transpose() + model.Q(dt);
    Gaussian {
        x: F * prior.x,
        P: symmetrised(&P),
    }
}

/// Compare measurement `z` with what `model` expects from `prior`.
///
/// # Errors
/// [`EkfError::NonFiniteMeasurement`] if `z`, `h(x)`, `H` or `R` is not finite;
/// [`EkfError::InnovationNotPositiveDefinite`] if `S` cannot be factorised.
pub fn innovation<const N: usize, const M: usize>(
    prior: &Gaussian<N>,
    model: &impl ObservationModel<N, M>,
    z: &SVector<f64, M>,
) -> Result<Innovation<N, M>, EkfError> {
    let y = z - model.h(&prior.x);
    let H = model.H(&prior.x);
    let R = model.R();
    if !all_finite(y.as_slice()) || !all_finite(H.as_slice()) || !all_finite(R.as_slice()) {
        return Err(EkfError::NonFiniteMeasurement);
    }
    let S = symmetrised(&(H * prior.P * H.transpose() + R));
    let chol = S
        .cholesky()
        .ok_or(EkfError::InnovationNotPositiveDefinite)?;
    let S_inv = chol.inverse();
    let d2 = (y.transpose() * S_inv * y)[(0, 0)];
    if !d2.is_finite() || !all_finite(S_inv.as_slice()) {
        return Err(EkfError::NonFiniteMeasurement);
    }
    Ok(Innovation { y, H, R, S_inv, d2 })
}

/// Fold an innovation into the prior it was computed from.
///
/// # Errors
/// [`EkfError::NonFiniteUpdate`] if the posterior is not finite (the prior should then be kept).
pub fn update<const N: usize, const M: usize>(
    prior: &Gaussian<N>,
    inn: &Innovation<N, M>,
) -> Result<Gaussian<N>, EkfError> {
    let K = prior.P * inn.H.transpose() * inn.S_inv;
    let x = prior.x + K * inn.y;
    let I_KH = SMatrix::<f64, N, N>::identity() - K * inn.H;
    let P = symmetrised(&(I_KH * prior.P * I_KH.transpose() + K * inn.R * K.transpose()));
    if !all_finite(x.as_slice()) || !all_finite(P.as_slice()) {
        return Err(EkfError::NonFiniteUpdate);
    }
    Ok(Gaussian { x, P })
}

/// `(A + Aᵀ) / 2`.
pub fn symmetrised<const N: usize>(A: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (A + A.transpose()) * 0.5
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Matrix2, Vector1, Vector2};

    /// Constant velocity in 1-D, position measured: the textbook case with a known answer.
    struct ConstantVelocity;

    impl TransitionModel<2> for ConstantVelocity {
        fn F(&self, dt: f64) -> Matrix2<f64> {
            Matrix2::new(1.0, dt, 0.0, 1.0)
        }
        fn Q(&self, dt: f64) -> Matrix2<f64> {
            Matrix2::new(dt.powi(3) / 3.0, dt.powi(2) / 2.0, dt.powi(2) / 2.0, dt)
        }
    }

    struct Position;

    impl ObservationModel<2, 1> for Position {
        fn h(&self, x: &Vector2<f64>) -> Vector1<f64> {
            Vector1::new(x[0])
        }
        fn H(&self, _x: &Vector2<f64>) -> SMatrix<f64, 1, 2> {
            SMatrix::<f64, 1, 2>::new(1.0, 0.0)
        }
        fn R(&self) -> Matrix1<f64> {
            Matrix1::new(1.0)
        }
    }

    #[test]
    fn scalar_update_matches_closed_form() {
        // With P = diag(4, 1) and R = 1, the position gain is 4 / (4 + 1) = 0.8.
        let prior = Gaussian {
            x: Vector2::new(0.0, 1.0),
            P: Matrix2::new(4.0, 0.0, 0.0, 1.0),
        };
        let inn = innovation(&prior, &Position, &Vector1::new(10.0)).unwrap();
        assert!((inn.d2 - 100.0 / 5.0).abs() < 1e-12);
        let post = update(&prior, &inn).unwrap();
        assert!((post.x[0] - 8.0).abs() < 1e-12);
        assert!((post.P[(0, 0)] - 0.8).abs() < 1e-12);
        // Velocity is uncorrelated with position in the prior, so it must not move.
        assert!((post.x[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn predict_propagates_mean_and_grows_covariance() {
        let prior = Gaussian {
            x: Vector2::new(1.0, 2.0),
            P: Matrix2::identity(),
        };
        let next = predict(&prior, &ConstantVelocity, 0.5);
        assert!((next.x[0] - 2.0).abs() < 1e-12);
        assert!(next.P[(0, 0)] > prior.P[(0, 0)]);
        assert_eq!(next.P, next.P.transpose());
    }

    #[test]
    fn non_finite_measurement_is_refused() {
        let prior = Gaussian {
            x: Vector2::zeros(),
            P: Matrix2::identity(),
        };
        for z in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(
                innovation(&prior, &Position, &Vector1::new(z)).unwrap_err(),
                EkfError::NonFiniteMeasurement
            );
        }
    }
}
