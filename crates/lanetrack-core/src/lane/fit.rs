//! Least-squares parabolas `x = a·y² + b·y + c` through lane pixels, from running sums.
//!
//! Pixels are never stored: the search adds each row's run of pixels to a [`FitAccumulator`]
//! (counts and moment sums), which is enough for the normal equations *and* the residual. Rows
//! are scaled to `t = y / height` inside so the 3x3 system stays well conditioned.

use nalgebra::{Matrix3, Vector3};

/// Coefficients `[a, b, c]` of `x = a·y² + b·y + c`, in bird's-eye pixels (row 0 at the top).
pub type Fit = [f64; 3];

/// `x` of the fit at row `y`.
#[inline]
pub fn fit_x(f: &Fit, y: f64) -> f64 {
    (f[0] * y + f[1]) * y + f[2]
}

/// `dx/dy` of the fit at row `y`.
#[inline]
pub fn fit_slope(f: &Fit, y: f64) -> f64 {
    2.0 * f[0] * y + f[1]
}

/// Weight of a pixel is `1 + NEAR_GAIN · y / height`: the bottom row counts five times the top
/// one. Near rows are sharp and sampled densely; far rows are blurred by the upsampling of the
/// warp and by any error in the flat-road assumption, so they should not steer the fit at the car.
pub const NEAR_GAIN: f64 = 4.0;

/// Below this fraction of the view height a line's pixels cannot tell curvature from noise, so
/// the quadratic term is dropped (a short dash fits a straight segment, not a wild parabola).
const MIN_SPAN_FOR_QUADRATIC: f64 = 0.4;

/// Result of one line's fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineFit {
    pub fit: Fit,
    /// Number of pixels used.
    pub pixels: usize,
    /// RMS horizontal distance of the pixels from the fit, bird's-eye pixels.
    pub rms_px: f64,
    /// Vertical extent of the pixels as a fraction of the view height.
    pub span: f64,
    /// The topmost row with pixels, as a fraction of the view height (0 = the far edge).
    pub top: f64,
}

/// Moment sums of a set of `(x, y)` pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitAccumulator {
    inv_h: f64,
    n: f64,
    /// Σ tᵏ for k = 0..=4.
    st: [f64; 5],
    /// Σ x·tᵏ for k = 0..=2.
    sxt: [f64; 3],
    sxx: f64,
    tmin: f64,
    tmax: f64,
}

impl FitAccumulator {
    /// An empty accumulator for a view `height` rows tall.
    pub fn new(height: usize) -> Self {
        FitAccumulator {
            inv_h: 1.0 / height.max(1) as f64,
            n: 0.0,
            st: [0.0; 5],
            sxt: [0.0; 3],
            sxx: 0.0,
            tmin: f64::INFINITY,
            tmax: f64::NEG_INFINITY,
        }
    }

    pub fn pixels(&self) -> usize {
        self.n as usize
    }

    /// Add `count` pixels of row `y` whose x values sum to `sum_x` and whose squares sum to
    /// `sum_xx`. Rows nearer the car weigh more (see [`NEAR_GAIN`]).
    #[inline]
    pub fn add_row(&mut self, y: usize, count: u32, sum_x: f64, sum_xx: f64) {
        if count == 0 {
            return;
        }
        let t = y as f64 * self.inv_h;
        let wgt = 1.0 + NEAR_GAIN * t;
        let c = count as f64 * wgt;
        let (sum_x, sum_xx) = (sum_x * wgt, sum_xx * wgt);
        let t2 = t * t;
        self.n += count as f64;
        self.st[0] += c;
        self.st[1] += c * t;
        self.st[2] += c * t2;
        self.st[3] += c * t2 * t;
        self.st[4] += c * t2 * t2;
        self.sxt[0] += sum_x;
        self.sxt[1] += sum_x * t;
        self.sxt[2] += sum_x * t2;
        self.sxx += sum_xx;
        self.tmin = self.tmin.min(t);
        self.tmax = self.tmax.max(t);
    }

    /// Add one pixel.
    pub fn add(&mut self, x: f64, y: usize) {
        self.add_row(y, 1, x, x * x);
    }

    /// Mean x of the pixels (weighted), `None` when empty.
    pub fn mean_x(&self) -> Option<f64> {
        (self.st[0] > 0.0).then(|| self.sxt[0] / self.st[0])
    }

    /// Add all pixels of `other` (which must be for the same height).
    pub fn merge(&mut self, other: &FitAccumulator) {
        if other.n == 0.0 {
            return;
        }
        self.n += other.n;
        for k in 0..5 {
            self.st[k] += other.st[k];
        }
        for k in 0..3 {
            self.sxt[k] += other.sxt[k];
        }
        self.sxx += other.sxx;
        self.tmin = self.tmin.min(other.tmin);
        self.tmax = self.tmax.max(other.tmax);
    }

    /// The topmost row with pixels as a fraction of the height (1 when empty).
    pub fn top(&self) -> f64 {
        if self.n > 0.0 {
            self.tmin
        } else {
            1.0
        }
    }

    /// Vertical extent of the pixels as a fraction of the height (0 when empty).
    pub fn span(&self) -> f64 {
        if self.n > 0.0 {
            self.tmax - self.tmin
        } else {
            0.0
        }
    }

    /// Least-squares parabola (a line when the pixels span too few rows); `None` with fewer than
    /// three pixels or a singular system.
    pub fn solve(&self) -> Option<LineFit> {
        if self.n < 3.0 {
            return None;
        }
        let s = &self.st;
        let quadratic = self.span() >= MIN_SPAN_FOR_QUADRATIC;
        let (qa, qb, qc) = if quadratic {
            let m = Matrix3::new(
                s[4], s[3], s[2], //
                s[3], s[2], s[1], //
                s[2], s[1], s[0],
            );
            let r = Vector3::new(self.sxt[2], self.sxt[1], self.sxt[0]);
            let sol = m.lu().solve(&r)?;
            (sol[0], sol[1], sol[2])
        } else {
            let det = s[2] * s[0] - s[1] * s[1];
            if det.abs() < 1e-12 * s[0] * s[0] {
                // All pixels on one row: a vertical line through their mean.
                (0.0, 0.0, self.sxt[0] / s[0])
            } else {
                let b = (self.sxt[1] * s[0] - self.sxt[0] * s[1]) / det;
                let c = (self.sxt[0] - b * s[1]) / s[0];
                (0.0, b, c)
            }
        };
        if !(qa.is_finite() && qb.is_finite() && qc.is_finite()) {
            return None;
        }
        let rms = self.rms_of(qa, qb, qc);
        let h = self.inv_h;
        Some(LineFit {
            fit: [qa * h * h, qb * h, qc],
            pixels: self.pixels(),
            rms_px: rms,
            span: self.span(),
            top: self.top(),
        })
    }

    /// The fit with the shape (`a`, `b`) of another line and only the offset `c` fitted: used
    /// when this line's pixels are too few or too short to fix its own shape (lane lines are
    /// parallel).
    pub fn solve_with_shape(&self, shape: &Fit) -> Option<LineFit> {
        if self.n < 1.0 {
            return None;
        }
        let inv = 1.0 / self.inv_h;
        let (qa, qb) = (shape[0] * inv * inv, shape[1] * inv);
        let qc = (self.sxt[0] - qa * self.st[2] - qb * self.st[1]) / self.st[0];
        Some(LineFit {
            fit: [shape[0], shape[1], qc],
            pixels: self.pixels(),
            rms_px: self.rms_of(qa, qb, qc),
            span: self.span(),
            top: self.top(),
        })
    }

    /// RMS residual of `x = qa·t² + qb·t + qc` from the sums: Σ(x - f)² expanded.
    fn rms_of(&self, qa: f64, qb: f64, qc: f64) -> f64 {
        let s = &self.st;
        let cross = qa * self.sxt[2] + qb * self.sxt[1] + qc * self.sxt[0];
        let ff = qa * qa * s[4]
            + 2.0 * qa * qb * s[3]
            + (qb * qb + 2.0 * qa * qc) * s[2]
            + 2.0 * qb * qc * s[1]
            + qc * qc * s[0];
        ((self.sxx - 2.0 * cross + ff).max(0.0) / s[0]).sqrt()
    }
}

/// Both lines fitted at once as parallel curves: shared `a` and `b`, one `c` each. The better
/// supported line then fixes the shape of a dashed or short one.
pub fn solve_parallel(l: &FitAccumulator, r: &FitAccumulator) -> Option<(LineFit, LineFit)> {
    if l.n < 2.0 || r.n < 2.0 || l.inv_h != r.inv_h {
        return None;
    }
    let (p, q) = (&l.st, &r.st);
    let (lx, rx) = (&l.sxt, &r.sxt);
    let quadratic = l.span().max(r.span()) >= MIN_SPAN_FOR_QUADRATIC;
    #[rustfmt::skip]
    let mut m = nalgebra::Matrix4::new(
        p[4] + q[4], p[3] + q[3], p[2], q[2],
        p[3] + q[3], p[2] + q[2], p[1], q[1],
        p[2],        p[1],        p[0], 0.0,
        q[2],        q[1],        0.0,  q[0],
    );
    let mut rhs = nalgebra::Vector4::new(lx[2] + rx[2], lx[1] + rx[1], lx[0], rx[0]);
    if !quadratic {
        // Pin a = 0: replace its equation by "a = 0" and drop it from the others.
        for i in 0..4 {
            m[(0, i)] = 0.0;
            m[(i, 0)] = 0.0;
        }
        m[(0, 0)] = 1.0;
        rhs[0] = 0.0;
    }
    let sol = m.lu().solve(&rhs)?;
    if !sol.iter().all(|v| v.is_finite()) {
        return None;
    }
    let (qa, qb) = (sol[0], sol[1]);
    let h = l.inv_h;
    let line = |acc: &FitAccumulator, qc: f64| LineFit {
        fit: [qa * h * h, qb * h, qc],
        pixels: acc.pixels(),
        rms_px: acc.rms_of(qa, qb, qc),
        span: acc.span(),
        top: acc.top(),
    };
    Some((line(l, sol[2]), line(r, sol[3])))
}

/// Both lines fitted with one shared curvature `a` but their own slope and offset: the lines
/// may converge or diverge linearly (a pitch error of the flat-road warp does that) while the
/// better-supported line still fixes the bend of a dashed one.
pub fn solve_shared_curvature(
    l: &FitAccumulator,
    r: &FitAccumulator,
) -> Option<(LineFit, LineFit)> {
    if l.n < 3.0 || r.n < 3.0 || l.inv_h != r.inv_h {
        return None;
    }
    let (p, q) = (&l.st, &r.st);
    let (lx, rx) = (&l.sxt, &r.sxt);
    let quadratic = l.span().max(r.span()) >= MIN_SPAN_FOR_QUADRATIC;
    // Unknowns [a, bL, cL, bR, cR].
    #[rustfmt::skip]
    let mut m = nalgebra::SMatrix::<f64, 5, 5>::from_row_slice(&[
        p[4] + q[4], p[3], p[2], q[3], q[2],
        p[3],        p[2], p[1], 0.0,  0.0,
        p[2],        p[1], p[0], 0.0,  0.0,
        q[3],        0.0,  0.0,  q[2], q[1],
        q[2],        0.0,  0.0,  q[1], q[0],
    ]);
    let mut rhs = nalgebra::SVector::<f64, 5>::from_column_slice(&[
        lx[2] + rx[2],
        lx[1],
        lx[0],
        rx[1],
        rx[0],
    ]);
    if !quadratic {
        for i in 0..5 {
            m[(0, i)] = 0.0;
            m[(i, 0)] = 0.0;
        }
        m[(0, 0)] = 1.0;
        rhs[0] = 0.0;
    }
    let sol = m.lu().solve(&rhs)?;
    if !sol.iter().all(|v| v.is_finite()) {
        return None;
    }
    let h = l.inv_h;
    let line = |acc: &FitAccumulator, qb: f64, qc: f64| LineFit {
        fit: [sol[0] * h * h, qb * h, qc],
        pixels: acc.pixels(),
        rms_px: acc.rms_of(sol[0], qb, qc),
        span: acc.span(),
        top: acc.top(),
    };
    Some((line(l, sol[1], sol[2]), line(r, sol[3], sol[4])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn recovers_an_exact_parabola() {
        let truth = [0.001, -0.3, 120.0];
        let mut acc = FitAccumulator::new(600);
        for y in (0..600).step_by(7) {
            acc.add(fit_x(&truth, y as f64), y);
        }
        let f = acc.solve().unwrap();
        for (got, want) in f.fit.iter().zip(truth) {
            assert!((got - want).abs() < 1e-6 * (1.0 + want.abs()), "{f:?}");
        }
        // The residual comes from expanded sums, so it carries their rounding (~1e-6 px here).
        assert!(f.rms_px < 1e-3, "{}", f.rms_px);
    }

    #[test]
    fn residual_is_the_rms_distance() {
        let mut acc = FitAccumulator::new(100);
        // Vertical line at x = 10 with pixels alternating ±2 px (pairs, so weights cancel).
        for y in 0..100 {
            acc.add(if y % 2 == 0 { 8.0 } else { 12.0 }, y);
        }
        let f = acc.solve().unwrap();
        assert!((f.rms_px - 2.0).abs() < 0.05, "{f:?}");
        assert!((fit_x(&f.fit, 50.0) - 10.0).abs() < 0.1);
    }

    #[test]
    fn short_span_fits_a_straight_segment() {
        let mut acc = FitAccumulator::new(600);
        for y in 500..560 {
            acc.add(100.0 + 0.5 * (y - 500) as f64, y);
        }
        let f = acc.solve().unwrap();
        assert_eq!(f.fit[0], 0.0);
        assert!((f.fit[1] - 0.5).abs() < 1e-9);
    }

    #[test]
    fn too_few_pixels_give_none() {
        let mut acc = FitAccumulator::new(10);
        acc.add(1.0, 1);
        acc.add(2.0, 2);
        assert!(acc.solve().is_none());
    }

    #[test]
    fn shape_borrowed_from_the_other_line() {
        let shape = [0.0005, -0.1, 100.0];
        let mut acc = FitAccumulator::new(600);
        for y in 550..600 {
            acc.add(fit_x(&shape, y as f64) + 200.0, y);
        }
        let f = acc.solve_with_shape(&shape).unwrap();
        assert!((f.fit[2] - 300.0).abs() < 1e-6, "{f:?}");
    }

    #[test]
    fn parallel_fit_shapes_a_dashed_line_from_the_solid_one() {
        let solid = [0.0004, -0.2, 100.0];
        let (mut l, mut r) = (FitAccumulator::new(600), FitAccumulator::new(600));
        for y in 0..600 {
            l.add(fit_x(&solid, y as f64), y);
        }
        // Two short dashes on the right, 200 px over, with a 1 px error each way.
        for y in (100..140).chain(500..540) {
            r.add(
                fit_x(&solid, y as f64) + 200.0 + if y < 300 { 1.0 } else { -1.0 },
                y,
            );
        }
        let (lf, rf) = solve_parallel(&l, &r).unwrap();
        assert_eq!(lf.fit[..2], rf.fit[..2]);
        assert!(
            (fit_x(&rf.fit, 599.0) - fit_x(&solid, 599.0) - 200.0).abs() < 1.0,
            "{rf:?}"
        );
        assert!(
            (fit_x(&lf.fit, 300.0) - fit_x(&solid, 300.0)).abs() < 0.5,
            "{lf:?}"
        );
    }

    #[test]
    fn shared_curvature_lets_lines_converge() {
        let (lt, rt) = ([0.0004, -0.2, 100.0], [0.0004, -0.15, 290.0]);
        let (mut l, mut r) = (FitAccumulator::new(480), FitAccumulator::new(480));
        for y in 0..480 {
            l.add(fit_x(&lt, y as f64), y);
            if (y / 40) % 3 == 0 {
                r.add(fit_x(&rt, y as f64), y);
            }
        }
        let (lf, rf) = solve_shared_curvature(&l, &r).unwrap();
        assert_eq!(lf.fit[0], rf.fit[0]);
        for y in [0.0, 240.0, 479.0] {
            assert!((fit_x(&lf.fit, y) - fit_x(&lt, y)).abs() < 1e-6);
            assert!((fit_x(&rf.fit, y) - fit_x(&rt, y)).abs() < 1e-6);
        }
    }

    proptest! {
        #[test]
        fn row_sums_equal_single_pixels(xs in prop::collection::vec((0.0f64..400.0, 0usize..600), 3..40)) {
            let mut a = FitAccumulator::new(600);
            let mut b = FitAccumulator::new(600);
            for &(x, y) in &xs {
                a.add(x, y);
                b.add_row(y, 1, x, x * x);
            }
            prop_assert_eq!(a, b);
        }
    }
}
