//! Levenberg–Marquardt refinement of intrinsics, distortion and every view's pose, minimising
//! the sum of squared reprojection errors (OpenCV's objective, so its RMS is comparable).
//!
//! Written here rather than with the `levenberg-marquardt` crate: the problem is small (9 + 6
//! per view parameters, ~100 views at most) and has a block structure the solver exploits
//! (a pose only moves its own view's residuals), and the crate would add a dependency to save
//! about a hundred lines.
//!
//! The Jacobian is by central differences. Each column costs two evaluations of the projection
//! of one view (for pose columns) or of all views (for the 9 intrinsic columns), which is
//! cheap at these sizes, and the truncation error, O(h²) with the steps below, is ~1e-9
//! relative: far below what LM needs for its step direction. The minimum itself is defined by
//! the residuals, not by the Jacobian, so its accuracy does not depend on that error. An
//! analytic Jacobian of the Brown–Conrady chain would be faster but is easy to get subtly wrong.

use nalgebra::{DMatrix, DVector, Rotation3, Vector3};

use crate::camera::CameraModel;

/// Number of camera parameters: fx, fy, cx, cy, k1, k2, p1, p2, k3.
pub const N_INTRINSICS: usize = 9;
const POSE_LEN: usize = 6;
const MAX_ITERS: usize = 200;
/// Stop when an accepted step lowers the cost by less than this fraction.
const REL_TOL: f64 = 1e-12;

/// One board view: board-plane points (Z = 0, millimetres) and their detected pixels.
#[derive(Clone, Debug)]
pub struct Observations {
    pub obj: Vec<[f64; 2]>,
    pub img: Vec<[f64; 2]>,
}

/// The parameter vector: intrinsics, then `[rx ry rz tx ty tz]` per view (Rodrigues vector and
/// translation, board → camera).
#[derive(Clone, Debug)]
pub struct Params {
    pub intrinsics: [f64; N_INTRINSICS],
    pub poses: Vec<[f64; POSE_LEN]>,
}

impl Params {
    pub fn camera(&self, width: u32, height: u32) -> CameraModel {
        let k = &self.intrinsics;
        CameraModel {
            fx: k[0],
            fy: k[1],
            cx: k[2],
            cy: k[3],
            k1: k[4],
            k2: k[5],
            p1: k[6],
            p2: k[7],
            k3: k[8],
            image_width: width,
            image_height: height,
        }
    }

    pub fn pose(&self, view: usize) -> (Rotation3<f64>, Vector3<f64>) {
        let p = &self.poses[view];
        (
            Rotation3::from_scaled_axis(Vector3::new(p[0], p[1], p[2])),
            Vector3::new(p[3], p[4], p[5]),
        )
    }
}

/// Residuals (projected − observed, x then y per point) of one view into `out`.
fn view_residuals(
    k: &[f64; N_INTRINSICS],
    pose: &[f64; POSE_LEN],
    obs: &Observations,
    out: &mut [f64],
) {
    let cam = Params {
        intrinsics: *k,
        poses: Vec::new(),
    }
    .camera(0, 0);
    let r = Rotation3::from_scaled_axis(Vector3::new(pose[0], pose[1], pose[2]));
    let t = Vector3::new(pose[3], pose[4], pose[5]);
    for (i, (o, p)) in obs.obj.iter().zip(&obs.img).enumerate() {
        let pc = r * Vector3::new(o[0], o[1], 0.0) + t;
        let (u, v) = cam.project([pc.x, pc.y, pc.z]);
        out[2 * i] = u - p[0];
        out[2 * i + 1] = v - p[1];
    }
}

fn all_residuals(p: &Params, views: &[Observations], offsets: &[usize], out: &mut [f64]) {
    for (v, obs) in views.iter().enumerate() {
        let (a, b) = (offsets[v], offsets[v + 1]);
        view_residuals(&p.intrinsics, &p.poses[v], obs, &mut out[a..b]);
    }
}

/// Sum of squared residuals per view, for per-image RMS.
pub fn squared_errors(p: &Params, views: &[Observations]) -> Vec<f64> {
    views
        .iter()
        .enumerate()
        .map(|(v, obs)| {
            let mut r = vec![0.0; 2 * obs.obj.len()];
            view_residuals(&p.intrinsics, &p.poses[v], obs, &mut r);
            r.iter().map(|e| e * e).sum()
        })
        .collect()
}

/// Finite-difference step for parameter `i` of the intrinsics (pixels for the first four,
/// dimensionless coefficients after).
fn intrinsic_step(i: usize, value: f64) -> f64 {
    if i < 4 {
        1e-4 * value.abs().max(1.0)
    } else {
        1e-6
    }
}

fn pose_step(i: usize, value: f64) -> f64 {
    if i < 3 {
        1e-6
    } else {
        1e-6 * value.abs().max(1.0)
    }
}

/// Refine `init` in place. `free` says which intrinsics may move (e.g. `k3` fixed at 0).
/// Returns the number of iterations taken.
pub fn refine(views: &[Observations], init: &mut Params, free: [bool; N_INTRINSICS]) -> usize {
    let mut offsets = vec![0];
    for v in views {
        let last = *offsets.last().unwrap_or(&0);
        offsets.push(last + 2 * v.obj.len());
    }
    let m = *offsets.last().unwrap_or(&0);
    let free_k: Vec<usize> = (0..N_INTRINSICS).filter(|&i| free[i]).collect();
    let n = free_k.len() + POSE_LEN * views.len();

    let mut p = init.clone();
    let mut r = vec![0.0; m];
    all_residuals(&p, views, &offsets, &mut r);
    let mut cost: f64 = r.iter().map(|e| e * e).sum();
    let mut mu = 1e-3;
    let mut iters = 0;
    let mut plus = vec![0.0; m];
    let mut minus = vec![0.0; m];
    for it in 0..MAX_ITERS {
        iters = it + 1;
        let mut j = DMatrix::<f64>::zeros(m, n);
        for (c, &i) in free_k.iter().enumerate() {
            let h = intrinsic_step(i, p.intrinsics[i]);
            let mut q = p.clone();
            q.intrinsics[i] += h;
            all_residuals(&q, views, &offsets, &mut plus);
            q.intrinsics[i] -= 2.0 * h;
            all_residuals(&q, views, &offsets, &mut minus);
            for row in 0..m {
                j[(row, c)] = (plus[row] - minus[row]) / (2.0 * h);
            }
        }
        for (v, obs) in views.iter().enumerate() {
            let (a, b) = (offsets[v], offsets[v + 1]);
            for k in 0..POSE_LEN {
                let col = free_k.len() + POSE_LEN * v + k;
                let h = pose_step(k, p.poses[v][k]);
                let mut pose = p.poses[v];
                pose[k] += h;
                view_residuals(&p.intrinsics, &pose, obs, &mut plus[a..b]);
                pose[k] -= 2.0 * h;
                view_residuals(&p.intrinsics, &pose, obs, &mut minus[a..b]);
                for row in a..b {
                    j[(row, col)] = (plus[row] - minus[row]) / (2.0 * h);
                }
            }
        }
        let jtj = j.tr_mul(&j);
        let g = j.tr_mul(&DVector::from_column_slice(&r));
        let mut accepted = false;
        // Marquardt's scaling by diag(JᵀJ) makes the damping independent of parameter units
        // (pixels, millimetres, radians, unitless coefficients).
        for _ in 0..30 {
            let mut a = jtj.clone();
            for d in 0..n {
                a[(d, d)] += mu * jtj[(d, d)].max(1e-12);
            }
            let Some(chol) = a.cholesky() else {
                mu *= 10.0;
                continue;
            };
            let delta = chol.solve(&(-&g));
            let mut q = p.clone();
            for (c, &i) in free_k.iter().enumerate() {
                q.intrinsics[i] += delta[c];
            }
            for v in 0..views.len() {
                for k in 0..POSE_LEN {
                    q.poses[v][k] += delta[free_k.len() + POSE_LEN * v + k];
                }
            }
            all_residuals(&q, views, &offsets, &mut plus);
            let new_cost: f64 = plus.iter().map(|e| e * e).sum();
            if new_cost.is_finite() && new_cost < cost {
                let gain = (cost - new_cost) / cost.max(f64::MIN_POSITIVE);
                p = q;
                std::mem::swap(&mut r, &mut plus);
                cost = new_cost;
                mu = (mu / 3.0).max(1e-12);
                accepted = true;
                if gain < REL_TOL {
                    *init = p;
                    return iters;
                }
                break;
            }
            mu *= 4.0;
        }
        if !accepted {
            break;
        }
    }
    *init = p;
    iters
}
