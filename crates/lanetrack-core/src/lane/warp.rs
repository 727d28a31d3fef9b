//! The bird's-eye warp: a plane homography solved by DLT, composed with the camera's lens
//! distortion into one remap table per video.
//!
//! Coordinates are pixel centres throughout (pixel `(0, 0)` is at `(0.0, 0.0)`), matching
//! `crate::remap`. Three spaces are involved: the *frame* (as decoded, distorted), the
//! *undistorted* frame (ideal pinhole; where the source trapezoid is defined) and the
//! *bird's-eye* view.

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::camera::CameraModel;
use crate::remap::Yuv420Remap;

use super::config::WarpConfig;
use super::error::LaneError;

/// A 3x3 projective map between two planes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography {
    pub m: Matrix3<f64>,
}

impl Homography {
    /// The homography taking each `src[i]` to `dst[i]`, by the direct linear transform on
    /// Hartley-normalised points (centroid at the origin, mean distance √2) so the 8x9 system is
    /// well conditioned whatever the pixel scale.
    ///
    /// # Errors
    /// [`LaneError::DegenerateWarp`] if three points are collinear (no unique solution).
    pub fn from_points(src: [(f64, f64); 4], dst: [(f64, f64); 4]) -> Result<Self, LaneError> {
        let (ts, ns) = normalising_transform(&src);
        let (td, nd) = normalising_transform(&dst);
        // Rows [x y 1 0 0 0 -u·x -u·y -u] and [0 0 0 x y 1 -v·x -v·y -v] per correspondence; the
        // ninth, zero, row makes the matrix square so the SVD returns the full right null space.
        let mut a = SMatrix::<f64, 9, 9>::zeros();
        for i in 0..4 {
            let (x, y) = ns[i];
            let (u, v) = nd[i];
            let r = 2 * i;
            let row0 = [x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y, -u];
            let row1 = [0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y, -v];
            for c in 0..9 {
                a[(r, c)] = row0[c];
                a[(r + 1, c)] = row1[c];
            }
        }
        let svd = a.svd(false, true);
        let v_t = svd.v_t.ok_or(LaneError::DegenerateWarp)?;
        let sv = svd.singular_values;
        // The smallest singular value's right vector is the solution; a second (near-)zero one
        // means the points do not determine the map.
        let (mut imin, mut second) = (0, f64::INFINITY);
        for i in 1..9 {
            if sv[i] < sv[imin] {
                imin = i;
            }
        }
        for i in 0..9 {
            if i != imin {
                second = second.min(sv[i]);
            }
        }
        if second < 1e-9 * sv.max() {
            return Err(LaneError::DegenerateWarp);
        }
        let h = v_t.row(imin);
        let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
        let td_inv = td.try_inverse().ok_or(LaneError::DegenerateWarp)?;
        let m = td_inv * hn * ts;
        if !m.iter().all(|v| v.is_finite()) || m[(2, 2)].abs() < 1e-12 {
            return Err(LaneError::DegenerateWarp);
        }
        Ok(Homography { m: m / m[(2, 2)] })
    }

    /// The inverse map.
    ///
    /// # Errors
    /// [`LaneError::DegenerateWarp`] if the matrix is singular.
    pub fn inverse(&self) -> Result<Self, LaneError> {
        let inv = self.m.try_inverse().ok_or(LaneError::DegenerateWarp)?;
        Ok(Homography { m: inv })
    }

    /// Map a point; `None` when it maps to (or behind) the line at infinity.
    pub fn apply(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let p = self.m * Vector3::new(x, y, 1.0);
        if p.z.abs() < 1e-12 {
            return None;
        }
        Some((p.x / p.z, p.y / p.z))
    }
}

/// Similarity moving the centroid to the origin and scaling mean distance to √2, and the
/// transformed points.
fn normalising_transform(p: &[(f64, f64); 4]) -> (Matrix3<f64>, [(f64, f64); 4]) {
    let cx = p.iter().map(|q| q.0).sum::<f64>() / 4.0;
    let cy = p.iter().map(|q| q.1).sum::<f64>() / 4.0;
    let d = p
        .iter()
        .map(|q| ((q.0 - cx).powi(2) + (q.1 - cy).powi(2)).sqrt())
        .sum::<f64>()
        / 4.0;
    let s = if d > 0.0 {
        std::f64::consts::SQRT_2 / d
    } else {
        1.0
    };
    let t = Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0);
    let mut out = [(0.0, 0.0); 4];
    for (o, q) in out.iter_mut().zip(p) {
        *o = (s * (q.0 - cx), s * (q.1 - cy));
    }
    (t, out)
}

/// How far beyond the far edge of the view, in view lengths, reported lines are carried.
pub const FAR_EXTENSION: f64 = 1.6;

/// Which picture a drawing or a point refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The frame as decoded (lens distortion still in it).
    Decoded,
    /// The frame after undistortion.
    Undistorted,
}

/// Everything geometric about one video's bird's-eye view: the homography both ways, the lens
/// model, and the composed remap table.
#[derive(Clone, Debug)]
pub struct BirdsEyeWarp {
    /// Undistorted frame pixel → bird's-eye pixel.
    pub birdseye_from_undistorted: Homography,
    /// Bird's-eye pixel → undistorted frame pixel.
    pub undistorted_from_birdseye: Homography,
    /// The lens model rescaled to the frame size, if any.
    pub camera: Option<CameraModel>,
    pub width: usize,
    pub height: usize,
    pub frame_width: usize,
    pub frame_height: usize,
    /// Bird's-eye pixel → source frame sample, tabulated for both plane resolutions.
    pub remap: Yuv420Remap,
}

impl BirdsEyeWarp {
    /// Solve the homography for `cfg` on a `frame_w x frame_h` video and tabulate the composed
    /// map. Costs a few milliseconds; do it once per video.
    ///
    /// # Errors
    /// [`LaneError::DegenerateWarp`] for a degenerate trapezoid, [`LaneError::CameraSize`] when
    /// the camera was calibrated at a different aspect ratio than the video.
    pub fn new(
        cfg: &WarpConfig,
        frame_w: usize,
        frame_h: usize,
        camera: Option<&CameraModel>,
    ) -> Result<Self, LaneError> {
        let camera = camera
            .map(|c| camera_for_frame(c, frame_w, frame_h))
            .transpose()?;
        let (fw, fh) = (frame_w as f64, frame_h as f64);
        let src = cfg.src.map(|p| (p[0] * fw, p[1] * fh));
        let (w, h) = (cfg.width as f64, cfg.height as f64);
        let (xl, xr) = (cfg.dst_margin * w, (1.0 - cfg.dst_margin) * w);
        // Corner pixel centres: row 0 is the top (far) edge, row h-1 the bottom (near) edge.
        let dst = [(xl, 0.0), (xr, 0.0), (xr, h - 1.0), (xl, h - 1.0)];
        let birdseye_from_undistorted = Homography::from_points(src, dst)?;
        let undistorted_from_birdseye = birdseye_from_undistorted.inverse()?;
        let remap = Yuv420Remap::from_fn(cfg.width, cfg.height, frame_w, frame_h, |x, y| {
            frame_from_birdseye(&undistorted_from_birdseye, camera.as_ref(), x, y)
                .unwrap_or((f64::NAN, f64::NAN))
        });
        Ok(BirdsEyeWarp {
            birdseye_from_undistorted,
            undistorted_from_birdseye,
            camera,
            width: cfg.width,
            height: cfg.height,
            frame_width: frame_w,
            frame_height: frame_h,
            remap,
        })
    }

    /// The forward map used for drawing: bird's-eye pixel → pixel of the decoded frame.
    pub fn frame_from_birdseye(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        frame_from_birdseye(&self.undistorted_from_birdseye, self.camera.as_ref(), x, y)
    }

    /// Bird's-eye pixel → pixel of the picture `onto` (the decoded frame, or its undistorted
    /// version when the pipeline corrects the lens before drawing).
    pub fn to_target(&self, onto: Target, x: f64, y: f64) -> Option<(f64, f64)> {
        match onto {
            Target::Decoded => self.frame_from_birdseye(x, y),
            Target::Undistorted => self.undistorted_from_birdseye.apply(x, y),
        }
    }

    /// [`Self::to_target`] for a bird's-eye point anywhere on the road plane, also outside the
    /// view: `None` for a point on or past the horizon, or behind the camera.
    pub fn ground_point(&self, onto: Target, x: f64, y: f64) -> Option<(f64, f64)> {
        // A bird's-eye point is in front of the camera when its homogeneous depth has the sign
        // the view's own points have; beyond the horizon (or behind the car) it flips, and the
        // projected point would land on the wrong side of the picture.
        let m = &self.undistorted_from_birdseye.m;
        let depth = |x: f64, y: f64| m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)];
        let (cx, h) = (self.width as f64 / 2.0, (self.height - 1) as f64);
        let front = depth(cx, h / 2.0).signum();
        // A margin keeps points right at the horizon (huge coordinates) out.
        if depth(x, y) * front <= 1e-6 * depth(cx, h).abs() {
            return None;
        }
        self.to_target(onto, x, y)
    }

    /// Frame x where the bird's-eye curve `x = fit(y)` crosses each frame row of `rows`
    /// (TuSimple layout: `-2` where the curve does not reach that row). `onto` picks which
    /// picture's rows and columns.
    ///
    /// Labelled rows (TuSimple's, the synthetic truth's) run from near the horizon down to the
    /// bonnet, beyond both ends of the view, so the curve is carried past them: up to
    /// [`FAR_EXTENSION`] view lengths beyond the far edge (the painted lines go on towards the
    /// horizon; on a 1 km bend the parabola stays within a few pixels there) and towards the
    /// car until it leaves the bottom of the picture.
    pub fn curve_at_rows(&self, onto: Target, fit: &[f64; 3], rows: &[u32]) -> Vec<f64> {
        self.curve(onto, fit).at_rows(rows)
    }

    /// The curve `x = fit(y)` in `onto`'s picture, carried past the view as
    /// [`Self::curve_at_rows`] says, to be read at any number of rows.
    pub fn curve(&self, onto: Target, fit: &[f64; 3]) -> PictureCurve {
        PictureCurve {
            pts: self.curve_polyline(onto, fit),
            frame_width: self.frame_width,
        }
    }

    /// A dense polyline of the curve in `onto`'s coordinates, from far to near, with image rows
    /// strictly increasing: points past the horizon or behind the camera (where the homography
    /// folds over) are cut off rather than joined across.
    fn curve_polyline(&self, onto: Target, fit: &[f64; 3]) -> Vec<(f64, f64)> {
        // Steps per view length; a bird's-eye pixel row or so at the default sizes.
        const STEPS: usize = 144;
        let h = (self.height - 1) as f64;
        let step = h / STEPS as f64;
        let at = |y: f64| self.ground_point(onto, fit[0] * y * y + fit[1] * y + fit[2], y);
        let far_steps = (FAR_EXTENSION * STEPS as f64).round() as usize;
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(far_steps + STEPS * 2);
        // From the far end inwards, a point joins only if it lies below the previous one.
        for i in 0..=(far_steps + STEPS) {
            let y = -(far_steps as f64) * step + i as f64 * step;
            if let Some(p) = at(y) {
                match pts.last() {
                    Some(&(_, v)) if p.1 <= v => pts.clear(),
                    _ => {}
                }
                pts.push(p);
            }
        }
        // Towards the car, until the picture's bottom row is passed or the map folds over.
        let bottom = (self.frame_height - 1) as f64;
        for i in 1..=STEPS {
            let Some(p) = at(h + i as f64 * step) else {
                break;
            };
            match pts.last() {
                Some(&(_, v)) if p.1 <= v => break,
                _ => pts.push(p),
            }
            if p.1 > bottom {
                break;
            }
        }
        pts
    }

    /// Bird's-eye column and row of the road point under the camera, for a camera whose
    /// principal point is at column `cx` of the undistorted frame.
    ///
    /// It is outside the picture, but the homography still knows it: the rays parallel to the
    /// image plane (the undistorted frame's line at infinity) meet the road on a line through the
    /// point under the camera (exactly, for a level camera; `height · tan(pitch)` away otherwise,
    /// a few centimetres), and the principal point's column is the road line straight ahead.
    /// The two lines' intersection in bird's-eye coordinates is the point. `None` when the warp
    /// is not a view of a plane seen from above it (parallel lines, a point at infinity).
    pub fn camera_ground_point(&self, cx: f64) -> Option<(f64, f64)> {
        let mt = self.undistorted_from_birdseye.m.transpose();
        // An image line l (l · p = 0) is the bird's-eye line Mᵀ l.
        let ahead = mt * Vector3::new(1.0, 0.0, -cx);
        let at_infinity = mt * Vector3::new(0.0, 0.0, 1.0);
        let p = ahead.cross(&at_infinity);
        if p.z.abs() < 1e-12 {
            return None;
        }
        let (x, y) = (p.x / p.z, p.y / p.z);
        (x.is_finite() && y.is_finite()).then_some((x, y))
    }

    /// Bird's-eye column and row of an undistorted frame pixel.
    pub fn birdseye_from_undistorted(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        self.birdseye_from_undistorted.apply(u, v)
    }
}

/// A bird's-eye curve drawn into a picture ([`BirdsEyeWarp::curve`]): a dense polyline whose
/// rows strictly increase.
#[derive(Clone, Debug)]
pub struct PictureCurve {
    pts: Vec<(f64, f64)>,
    frame_width: usize,
}

impl PictureCurve {
    /// x at each of `rows` (TuSimple layout: `-2` where the curve does not reach the row or is
    /// outside the picture), to the hundredth of a pixel.
    pub fn at_rows(&self, rows: &[u32]) -> Vec<f64> {
        rows.iter().map(|&r| self.x_at(r)).collect()
    }

    /// x at row `r`, as [`Self::at_rows`].
    pub fn x_at(&self, r: u32) -> f64 {
        let (pts, r) = (&self.pts, r as f64);
        // The polyline's rows strictly increase, so the segment holding row `r` is found by
        // bisection (the first point at or below it and the one before), not by a scan of every
        // segment per row; a row on a vertex takes the segment ending there, as a scan from the
        // far end would.
        let i = pts.partition_point(|p| p.1 < r).max(1);
        let (Some(&(x0, y0)), Some(&(x1, y1))) = (pts.get(i - 1), pts.get(i)) else {
            return -2.0;
        };
        if r < y0 || r > y1 || (y1 - y0).abs() < 1e-9 {
            return -2.0;
        }
        let x = x0 + (r - y0) / (y1 - y0) * (x1 - x0);
        if x >= 0.0 && x <= (self.frame_width - 1) as f64 {
            (x * 100.0).round() / 100.0
        } else {
            -2.0
        }
    }
}

fn frame_from_birdseye(
    undistorted_from_birdseye: &Homography,
    camera: Option<&CameraModel>,
    x: f64,
    y: f64,
) -> Option<(f64, f64)> {
    let (u, v) = undistorted_from_birdseye.apply(x, y)?;
    Some(match camera {
        Some(c) => c.distort_pixel(u, v),
        None => (u, v),
    })
}

/// The camera model for a video of `w x h`: [`CameraModel::scaled_to`] (the one rule, and the
/// one tolerance, for using a calibration at another resolution of the same sensor), without
/// its warning; callers that should tell the user scale with `scaled_to` first, as the CLI and
/// the video crate's `Pipeline` do, and then this is the identity.
///
/// # Errors
/// [`LaneError::CameraSize`] when the aspect ratios differ.
pub fn camera_for_frame(c: &CameraModel, w: usize, h: usize) -> Result<CameraModel, LaneError> {
    let size_error = || LaneError::CameraSize {
        camera: (c.image_width, c.image_height),
        frame: (w, h),
    };
    let (w32, h32) = (
        u32::try_from(w).map_err(|_| size_error())?,
        u32::try_from(h).map_err(|_| size_error())?,
    );
    c.scaled_to(w32, h32)
        .map(|(scaled, _warning)| scaled)
        .map_err(|_| size_error())
}

/// A remap from the decoded frame to the undistorted frame (same size); for `--stages` pictures
/// and tests. The pipeline never needs it: the bird's-eye table already includes it.
pub fn undistort_remap(
    camera: Option<&CameraModel>,
    w: usize,
    h: usize,
) -> Result<Yuv420Remap, LaneError> {
    Ok(
        match camera.map(|c| camera_for_frame(c, w, h)).transpose()? {
            Some(c) => crate::camera::undistort_remap(&c),
            None => Yuv420Remap::from_fn(w, h, w, h, |u, v| (u, v)),
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: (f64, f64), b: (f64, f64), tol: f64) -> bool {
        (a.0 - b.0).abs() < tol && (a.1 - b.1).abs() < tol
    }

    #[test]
    fn maps_the_four_corners() {
        let src = [
            (585.0, 460.0),
            (695.0, 460.0),
            (1127.0, 720.0),
            (203.0, 720.0),
        ];
        let dst = [(100.0, 0.0), (300.0, 0.0), (300.0, 599.0), (100.0, 599.0)];
        let h = Homography::from_points(src, dst).unwrap();
        for i in 0..4 {
            assert!(close(h.apply(src[i].0, src[i].1).unwrap(), dst[i], 1e-6));
        }
    }

    #[test]
    fn identity_points_give_identity() {
        let p = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        let h = Homography::from_points(p, p).unwrap();
        assert!((h.m - Matrix3::identity()).abs().max() < 1e-9);
    }

    #[test]
    fn collinear_points_are_degenerate() {
        let src = [(0.0, 0.0), (1.0, 1.0), (2.0, 2.0), (3.0, 3.0)];
        let dst = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        assert!(Homography::from_points(src, dst).is_err());
    }

    #[test]
    fn camera_scales_to_half_resolution() {
        let c = CameraModel {
            fx: 1000.0,
            fy: 1000.0,
            cx: 639.5,
            cy: 359.5,
            k1: 0.0,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
            image_width: 1280,
            image_height: 720,
        };
        let h = camera_for_frame(&c, 640, 360).unwrap();
        assert_eq!((h.fx, h.cx, h.cy), (500.0, 319.5, 179.5));
        assert!(camera_for_frame(&c, 640, 640).is_err());
        // One tolerance with CameraModel::scaled_to: 0.4 % off is a resample, 0.7 % a crop.
        for (w, h) in [(1280, 723), (1280, 725), (1920, 1088)] {
            assert_eq!(
                camera_for_frame(&c, w, h).is_ok(),
                c.scaled_to(w as u32, h as u32).is_ok(),
                "{w}x{h}"
            );
        }
        assert!(camera_for_frame(&c, 1280, 723).is_ok());
        assert!(camera_for_frame(&c, 1280, 725).is_err());
        assert_eq!(camera_for_frame(&c, 1280, 720).unwrap(), c);
    }

    #[test]
    fn default_birdseye_warp_is_smooth_enough_for_the_grid() {
        // The remap's grid form is verified against the exact map when built; the default
        // warp's luma through the reference lens must pass it (else it costs the slower table).
        // Chroma, at half the output resolution, may keep its table: each of its pixels spans
        // twice the source, and the smallest cells are too coarse for that.
        let cam = crate::camera::udacity_reference();
        let w = BirdsEyeWarp::new(&WarpConfig::default(), 1280, 720, Some(&cam)).unwrap();
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        assert_eq!(w.remap.luma.is_grid(), avx2);
    }

    proptest! {
        /// The bisection in `curve_at_rows` against a scan of every segment (the form it
        /// replaced), on curves through the reference lens, both pictures, every row.
        #[test]
        fn curve_rows_by_bisection_equal_a_full_scan(
            a in -3e-4f64..3e-4, b in -0.1f64..0.1, c in 120.0f64..280.0,
            undistorted in any::<bool>(),
        ) {
            let cam = crate::camera::udacity_reference();
            let w = BirdsEyeWarp::new(&WarpConfig::default(), 1280, 720, Some(&cam)).unwrap();
            let onto = if undistorted { Target::Undistorted } else { Target::Decoded };
            let fit = [a, b, c];
            let rows: Vec<u32> = (0..720).collect();
            let pts = w.curve_polyline(onto, &fit);
            let scan: Vec<f64> = rows.iter().map(|&r| {
                let r = r as f64;
                pts.windows(2).find_map(|s| {
                    let ((x0, y0), (x1, y1)) = (s[0], s[1]);
                    let (lo, hi) = if y0 <= y1 { (y0, y1) } else { (y1, y0) };
                    if r < lo || r > hi || (y1 - y0).abs() < 1e-9 {
                        return None;
                    }
                    let x = x0 + (r - y0) / (y1 - y0) * (x1 - x0);
                    (0.0..=1279.0).contains(&x).then_some((x * 100.0).round() / 100.0)
                }).unwrap_or(-2.0)
            }).collect();
            let got = w.curve_at_rows(onto, &fit, &rows);
            prop_assert!(got.iter().any(|&x| x != -2.0));
            prop_assert_eq!(got, scan);
        }

        #[test]
        fn forward_then_inverse_is_identity(
            dx in prop::array::uniform4(-40.0f64..40.0),
            dy in prop::array::uniform4(-40.0f64..40.0),
            px in 0.0f64..1280.0, py in 400.0f64..720.0,
        ) {
            let src = [
                (585.0 + dx[0], 460.0 + dy[0]),
                (695.0 + dx[1], 460.0 + dy[1]),
                (1127.0 + dx[2], 720.0 + dy[2]),
                (203.0 + dx[3], 720.0 + dy[3]),
            ];
            let dst = [(100.0, 0.0), (300.0, 0.0), (300.0, 599.0), (100.0, 599.0)];
            let h = Homography::from_points(src, dst).unwrap();
            let inv = h.inverse().unwrap();
            if let Some((bx, by)) = h.apply(px, py) {
                let back = inv.apply(bx, by).unwrap();
                prop_assert!(close(back, (px, py), 1e-6 * (1.0 + bx.abs() + by.abs())));
            }
        }
    }
}
