//! Zhang's closed-form initialisation: one homography per view, intrinsics from the
//! homographies' orthogonality constraints, then each view's pose. Distortion starts at zero;
//! the refinement in [`super::lm`] takes it from there.

use nalgebra::{DMatrix, Matrix3, Rotation3, SymmetricEigen, Vector3};

use super::error::CalibError;

/// Planar homography `H` with `[u v 1]ᵀ ~ H [X Y 1]ᵀ`, from ≥ 4 correspondences by the
/// normalised DLT (Hartley): both point sets are centred and scaled to unit mean distance
/// first, which keeps the 9x9 normal matrix well conditioned for pixel-sized numbers.
pub fn homography(obj: &[[f64; 2]], img: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    let n = obj.len();
    if n < 4 || img.len() != n {
        return None;
    }
    let to = normaliser(obj)?;
    let ti = normaliser(img)?;
    let mut ata = nalgebra::SMatrix::<f64, 9, 9>::zeros();
    for (o, p) in obj.iter().zip(img) {
        let a = to * Vector3::new(o[0], o[1], 1.0);
        let b = ti * Vector3::new(p[0], p[1], 1.0);
        let (x, y) = (a.x, a.y);
        let (u, v) = (b.x, b.y);
        let r1 = [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u];
        let r2 = [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v];
        for r in [r1, r2] {
            for i in 0..9 {
                for j in 0..9 {
                    ata[(i, j)] += r[i] * r[j];
                }
            }
        }
    }
    let h = smallest_eigenvector(DMatrix::from_column_slice(9, 9, ata.as_slice()));
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let h = ti.try_inverse()? * hn * to;
    let s = h[(2, 2)];
    if !s.is_finite() || s.abs() < 1e-15 {
        return None;
    }
    Some(h / s)
}

/// Similarity taking the points to centroid 0 and mean distance √2.
fn normaliser(p: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    let n = p.len() as f64;
    let (mx, my) = p
        .iter()
        .fold((0.0, 0.0), |(a, b), q| (a + q[0] / n, b + q[1] / n));
    let d = p.iter().map(|q| (q[0] - mx).hypot(q[1] - my)).sum::<f64>() / n;
    if d <= 0.0 || !d.is_finite() {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / d;
    Some(Matrix3::new(
        s,
        0.0,
        -s * mx,
        0.0,
        s,
        -s * my,
        0.0,
        0.0,
        1.0,
    ))
}

fn smallest_eigenvector(m: DMatrix<f64>) -> Vec<f64> {
    let eig = SymmetricEigen::new(m);
    let (mut best, mut idx) = (f64::INFINITY, 0);
    for (i, &l) in eig.eigenvalues.iter().enumerate() {
        if l < best {
            best = l;
            idx = i;
        }
    }
    eig.eigenvectors.column(idx).iter().copied().collect()
}

/// Intrinsics `[fx, fy, cx, cy]` from ≥ 2 view homographies, assuming zero skew.
///
/// Each homography gives two linear constraints on `B = K⁻ᵀK⁻¹`; with zero skew `B` has five
/// unknowns (up to scale), so three views determine it and two views do with the skew term
/// forced to zero as an extra equation. The homographies are first moved into coordinates
/// scaled by the image size, so the entries of `B` are of similar magnitude.
///
/// # Errors
/// [`CalibError::Degenerate`] when the views do not determine a valid `K` (e.g. all boards
/// parallel to the image plane).
pub fn intrinsics(
    homographies: &[Matrix3<f64>],
    width: u32,
    height: u32,
) -> Result<[f64; 4], CalibError> {
    let s = width.max(height) as f64;
    let (w2, h2) = (width as f64 / 2.0, height as f64 / 2.0);
    // N maps pixels to roughly [-0.5, 0.5]; H' = N H, K' = N K.
    let n = Matrix3::new(1.0 / s, 0.0, -w2 / s, 0.0, 1.0 / s, -h2 / s, 0.0, 0.0, 1.0);
    let v = |h: &Matrix3<f64>, i: usize, j: usize| -> [f64; 6] {
        let (hi, hj) = (h.column(i), h.column(j));
        [
            hi[0] * hj[0],
            hi[0] * hj[1] + hi[1] * hj[0],
            hi[1] * hj[1],
            hi[2] * hj[0] + hi[0] * hj[2],
            hi[2] * hj[1] + hi[1] * hj[2],
            hi[2] * hj[2],
        ]
    };
    let mut vtv = DMatrix::<f64>::zeros(6, 6);
    let mut add = |row: [f64; 6]| {
        for i in 0..6 {
            for j in 0..6 {
                vtv[(i, j)] += row[i] * row[j];
            }
        }
    };
    for h in homographies {
        let h = n * h;
        let h = h / h.norm();
        let v12 = v(&h, 0, 1);
        let v11 = v(&h, 0, 0);
        let v22 = v(&h, 1, 1);
        add(v12);
        add(std::array::from_fn(|k| v11[k] - v22[k]));
    }
    // Zero skew: B12 = 0, weighted like one view's constraint.
    add([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    let b = smallest_eigenvector(vtv);
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let degenerate = || CalibError::Degenerate {
        what: "intrinsics from the board homographies (tilt the board more between views)",
    };
    if den.abs() < 1e-300 || b11.abs() < 1e-300 {
        return Err(degenerate());
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let a2 = lambda / b11;
    let be2 = lambda * b11 / den;
    if !(a2 > 0.0 && be2 > 0.0) {
        return Err(degenerate());
    }
    let alpha = a2.sqrt();
    let beta = be2.sqrt();
    let gamma = -b12 * alpha * alpha * beta / lambda;
    let u0 = gamma * v0 / beta - b13 * alpha * alpha / lambda;
    // Back from normalised to pixel units.
    let k = [alpha * s, beta * s, u0 * s + w2, v0 * s + h2];
    if k.iter().all(|x| x.is_finite()) {
        Ok(k)
    } else {
        Err(degenerate())
    }
}

/// Board-to-camera pose `(R, t)` from a homography and the intrinsics (Zhang §3.1), with `R`
/// projected onto the nearest rotation and the board in front of the camera.
pub fn pose(h: &Matrix3<f64>, k: &Matrix3<f64>) -> Option<(Rotation3<f64>, Vector3<f64>)> {
    let ki = k.try_inverse()?;
    let m = ki * h;
    let mut lambda = 1.0 / m.column(0).norm();
    if m[(2, 2)] * lambda < 0.0 {
        // The homography's overall sign is arbitrary; choose the one with t_z > 0.
        lambda = -lambda;
    }
    let r1: Vector3<f64> = m.column(0) * lambda;
    let r2: Vector3<f64> = m.column(1) * lambda;
    let t: Vector3<f64> = m.column(2) * lambda;
    let r3 = r1.cross(&r2);
    let q = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = q.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut r = u * vt;
    if r.determinant() < 0.0 {
        r = -r;
    }
    if !t.iter().all(|x| x.is_finite()) {
        return None;
    }
    Some((Rotation3::from_matrix_unchecked(r), t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn homography_recovers_a_known_one() {
        let h = Matrix3::new(1.2, 0.1, 30.0, -0.05, 0.9, 12.0, 1e-4, 2e-4, 1.0);
        let obj: Vec<[f64; 2]> = (0..20)
            .map(|i| [(i % 5) as f64 * 10.0, (i / 5) as f64 * 10.0])
            .collect();
        let img: Vec<[f64; 2]> = obj
            .iter()
            .map(|o| {
                let p = h * Vector3::new(o[0], o[1], 1.0);
                [p.x / p.z, p.y / p.z]
            })
            .collect();
        let e = homography(&obj, &img).unwrap();
        assert!((e - h).norm() < 1e-8, "{e}");
    }
}
