//! The camera on the vehicle: where each output pixel's ray meets the ground (tabulated once per
//! video) and the forward projection of ground points into the distorted image.
//!
//! Frames: the camera frame is OpenCV's (x right, y down, z along the optical axis). The level
//! frame is the camera frame with the pitch removed (y straight down, z forward along the
//! ground). The vehicle's ground frame is `(x right, z forward)` on the road plane, origin below
//! the camera.

use crate::camera::CameraModel;

/// How the camera sits on the vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mount {
    /// Height of the optical centre above the road.
    pub height_m: f64,
    /// Rotation about the camera's x axis, positive = optical axis tilted down towards the road.
    pub pitch_rad: f64,
    /// Rotation about the vertical, after the pitch, positive = optical axis turned right of
    /// the direction of travel (a dashcam not quite square on its windscreen).
    pub yaw_rad: f64,
}

impl Default for Mount {
    /// 1.35 m (a saloon's windscreen) tilted 2° up: with the Udacity intrinsics that puts the
    /// horizon at y ≈ 430 of 720, where it sits in the project's footage (below `cy`).
    fn default() -> Self {
        Mount {
            height_m: 1.35,
            pitch_rad: -0.035,
            yaw_rad: 0.0,
        }
    }
}

/// Pose of the vehicle (its camera's ground point) in the world plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehiclePose {
    pub e: f64,
    pub n: f64,
    /// Heading from `e` towards `n`.
    pub theta: f64,
}

impl VehiclePose {
    pub fn forward(&self) -> (f64, f64) {
        (self.theta.cos(), self.theta.sin())
    }

    pub fn right(&self) -> (f64, f64) {
        (self.theta.sin(), -self.theta.cos())
    }

    /// World position of a point `x` right and `z` ahead of the vehicle.
    pub fn world(&self, x: f64, z: f64) -> (f64, f64) {
        let (fe, fnn) = self.forward();
        let (re, rn) = self.right();
        (self.e + x * re + z * fe, self.n + x * rn + z * fnn)
    }

    /// Vehicle ground coordinates `(x right, z ahead)` of a world point.
    pub fn local(&self, e: f64, n: f64) -> (f64, f64) {
        let (de, dn) = (e - self.e, n - self.n);
        let (fe, fnn) = self.forward();
        let (re, rn) = self.right();
        (de * re + dn * rn, de * fe + dn * fnn)
    }
}

/// Ground hits further than this are drawn as the horizon haze: their footprint is kilometres
/// and nothing there can be resolved.
const MAX_GROUND_M: f64 = 3000.0;

/// What one output pixel sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelRay {
    /// The road plane.
    Ground(GroundRay),
    /// Above the horizon: elevation (rad, up positive) and azimuth (rad, right positive) of the
    /// ray in the level frame.
    Sky { elevation: f32, azimuth: f32 },
    /// Behind the vehicle's own bonnet.
    Hood,
}

/// Where a pixel's ray meets the road plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundRay {
    /// Right of the vehicle (m).
    pub x: f32,
    /// Ahead of the vehicle (m).
    pub z: f32,
    /// Ground displacement `(x, z)` for a one-pixel step right: with `dv`, the pixel's
    /// footprint, for antialiasing and texture filtering.
    pub du: [f32; 2],
    /// Ground displacement for a one-pixel step down.
    pub dv: [f32; 2],
    /// Aerial perspective: how much of the colour is haze at this distance (0..1).
    pub haze: f32,
}

/// Distance at which aerial perspective has taken 63% of the contrast.
const HAZE_M: f64 = 700.0;

/// Fraction of a ground point's colour that is haze at `dist` metres from the camera.
pub fn haze_at(dist: f64) -> f32 {
    (1.0 - (-dist / HAZE_M).exp()) as f32
}

/// Per-pixel rays of a whole frame, row-major.
#[derive(Clone, Debug)]
pub struct ViewTable {
    pub width: usize,
    pub height: usize,
    pub rays: Vec<PixelRay>,
}

/// Ideal normalised coordinates `(X/Z, Y/Z)` of the distorted pixel `(u, v)`: the inverse of
/// [`CameraModel::distort_pixel`], by fixed-point iteration (OpenCV's `undistortPoints` scheme).
/// `None` if it does not converge, which happens only far outside a sane calibration's image.
pub fn undistort_normalized(cam: &CameraModel, u: f64, v: f64) -> Option<(f64, f64)> {
    let xd = (u - cam.cx) / cam.fx;
    let yd = (v - cam.cy) / cam.fy;
    let (mut x, mut y) = (xd, yd);
    for _ in 0..50 {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (cam.k1 + r2 * (cam.k2 + r2 * cam.k3));
        let dx = 2.0 * cam.p1 * x * y + cam.p2 * (r2 + 2.0 * x * x);
        let dy = cam.p1 * (r2 + 2.0 * y * y) + 2.0 * cam.p2 * x * y;
        let (nx, ny) = ((xd - dx) / radial, (yd - dy) / radial);
        let moved = (nx - x).abs() + (ny - y).abs();
        (x, y) = (nx, ny);
        // 1e-12 of a normalised unit is ~1e-9 px: converged.
        if moved < 1e-12 {
            break;
        }
    }
    let (cu, cv) = cam.distort_pixel(cam.fx * x + cam.cx, cam.fy * y + cam.cy);
    // A thousandth of a pixel: the iteration has converged, not merely stopped.
    ((cu - u).hypot(cv - v) < 1e-3).then_some((x, y))
}

/// Top edge of the bonnet at column `u`: a shallow arch, highest in the middle, reaching 6% of
/// the height there and half that at the image edges (like the Udacity car's bonnet).
pub fn hood_top(u: f64, width: usize, height: usize) -> f64 {
    let x = (u - 0.5 * width as f64) / (0.5 * width as f64);
    let rise = 0.06 * height as f64 * (1.0 - 0.5 * x * x);
    height as f64 - rise
}

/// Level-frame direction of a camera ray `(x, y, 1)`: the pitch undone, then the yaw.
fn level_ray(mount: &Mount, x: f64, y: f64) -> (f64, f64, f64) {
    let (sp, cp) = mount.pitch_rad.sin_cos();
    let (yl, zl) = (y * cp + sp, -y * sp + cp);
    let (sy, cy) = mount.yaw_rad.sin_cos();
    (x * cy + zl * sy, yl, -x * sy + zl * cy)
}

/// Camera-frame position of the level-frame point `(x, y, z)` (`y` down from the camera): the
/// inverse of [`level_ray`]'s rotation.
fn camera_point(mount: &Mount, x: f64, y: f64, z: f64) -> (f64, f64, f64) {
    let (sy, cy) = mount.yaw_rad.sin_cos();
    let (xl, zl) = (x * cy - z * sy, x * sy + z * cy);
    let (sp, cp) = mount.pitch_rad.sin_cos();
    (xl, y * cp - zl * sp, y * sp + zl * cp)
}

impl ViewTable {
    /// Trace every pixel of the camera's image once.
    pub fn new(cam: &CameraModel, mount: &Mount, hood: bool) -> Self {
        let (w, h) = (cam.image_width as usize, cam.image_height as usize);
        // Ground points first (f64, None for sky), then footprints from neighbour differences.
        let mut ground: Vec<Option<(f64, f64)>> = Vec::with_capacity(w * h);
        let mut rays = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let hidden = hood && (v as f64) >= hood_top(u as f64, w, h);
                let ray = undistort_normalized(cam, u as f64, v as f64)
                    .map(|(x, y)| level_ray(mount, x, y));
                let hit = match ray {
                    Some((x, y, z)) if y > 0.0 && !hidden => {
                        let t = mount.height_m / y;
                        let (gx, gz) = (t * x, t * z);
                        (gz.hypot(gx) < MAX_GROUND_M).then_some((gx, gz))
                    }
                    _ => None,
                };
                ground.push(hit);
                rays.push(match (hidden, ray) {
                    (true, _) | (false, None) => PixelRay::Hood,
                    (false, Some((x, y, z))) => PixelRay::Sky {
                        elevation: (-y).atan2(x.hypot(z)) as f32,
                        azimuth: x.atan2(z) as f32,
                    },
                });
            }
        }
        let at = |u: usize, v: usize| ground[v * w + u];
        // Central difference where both neighbours hit the ground, one-sided otherwise.
        let diff = |c: (f64, f64), prev: Option<(f64, f64)>, next: Option<(f64, f64)>| match (
            prev, next,
        ) {
            (Some(p), Some(n)) => [((n.0 - p.0) / 2.0) as f32, ((n.1 - p.1) / 2.0) as f32],
            (None, Some(n)) => [(n.0 - c.0) as f32, (n.1 - c.1) as f32],
            (Some(p), None) => [(c.0 - p.0) as f32, (c.1 - p.1) as f32],
            // An isolated ground pixel at the horizon: call its footprint huge.
            (None, None) => [1e3, 1e3],
        };
        for v in 0..h {
            for u in 0..w {
                if let Some(c) = at(u, v) {
                    let left = if u > 0 { at(u - 1, v) } else { None };
                    let right = if u + 1 < w { at(u + 1, v) } else { None };
                    let up = if v > 0 { at(u, v - 1) } else { None };
                    let down = if v + 1 < h { at(u, v + 1) } else { None };
                    rays[v * w + u] = PixelRay::Ground(GroundRay {
                        x: c.0 as f32,
                        z: c.1 as f32,
                        du: diff(c, left, right),
                        dv: diff(c, up, down),
                        haze: haze_at(c.0.hypot(c.1)),
                    });
                }
            }
        }
        ViewTable {
            width: w,
            height: h,
            rays,
        }
    }
}

/// Largest normalised radius² we trust the distortion polynomial at: a little beyond the image
/// corners. Past it the polynomial can fold back and map far-off points into the frame.
fn max_r2(cam: &CameraModel) -> f64 {
    let corners = [
        (0.0, 0.0),
        (cam.image_width as f64, 0.0),
        (0.0, cam.image_height as f64),
        (cam.image_width as f64, cam.image_height as f64),
    ];
    corners
        .iter()
        .filter_map(|&(u, v)| undistort_normalized(cam, u, v))
        .map(|(x, y)| x * x + y * y)
        .fold(0.0, f64::max)
        * 1.2
}

/// Forward projection of ground points `(x right, z ahead)` into the distorted image.
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    cam: CameraModel,
    mount: Mount,
    max_r2: f64,
}

impl Projector {
    pub fn new(cam: &CameraModel, mount: &Mount) -> Self {
        Projector {
            cam: *cam,
            mount: *mount,
            max_r2: max_r2(cam),
        }
    }

    /// Ideal (undistorted) pixel `(u, v)` of the ground point, or `None` behind the camera.
    pub fn ground_to_ideal_pixel(&self, x: f64, z: f64) -> Option<(f64, f64)> {
        let (xc, yc, zc) = camera_point(&self.mount, x, self.mount.height_m, z);
        if zc < 0.1 {
            return None;
        }
        Some((
            self.cam.fx * xc / zc + self.cam.cx,
            self.cam.fy * yc / zc + self.cam.cy,
        ))
    }

    /// The bird's-eye warp this camera needs, as `calibrate-warp` would find it on a straight
    /// road: the ground rectangle `lane_width_m` wide (centred on the camera) from the distance
    /// seen at 95 % of the image height to `view_length_m` beyond, as fractions of the undistorted
    /// frame, in the order top-left, top-right, bottom-right, bottom-left.
    pub fn warp_source(&self, lane_width_m: f64, view_length_m: f64) -> Option<[[f64; 2]; 4]> {
        let (w, h) = (self.cam.image_width as f64, self.cam.image_height as f64);
        // The near edge: bisect for the ground distance whose ideal row is 0.95 h.
        let target = 0.95 * h;
        let (mut lo, mut hi) = (0.5, 200.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            match self.ground_to_ideal_pixel(0.0, mid) {
                Some((_, v)) if v > target => lo = mid,
                _ => hi = mid,
            }
        }
        let (near, far, half) = (lo, lo + view_length_m, lane_width_m / 2.0);
        let f = |x: f64, z: f64| {
            self.ground_to_ideal_pixel(x, z)
                .map(|(u, v)| [u / w, v / h])
        };
        Some([
            f(-half, far)?,
            f(half, far)?,
            f(half, near)?,
            f(-half, near)?,
        ])
    }

    /// Distorted pixel `(u, v)` of the ground point, or `None` behind the camera or outside the
    /// range where the distortion model is valid.
    pub fn ground_to_pixel(&self, x: f64, z: f64) -> Option<(f64, f64)> {
        self.point_to_pixel(x, 0.0, z)
    }

    /// Distorted pixel of the point `x` right, `up` above the road and `z` ahead of the
    /// camera's ground point (a lamp, say), with the same validity as [`Self::ground_to_pixel`].
    pub fn point_to_pixel(&self, x: f64, up: f64, z: f64) -> Option<(f64, f64)> {
        // Level → camera is the transpose of `level_ray`'s rotation.
        let (xc, yc, zc) = camera_point(&self.mount, x, self.mount.height_m - up, z);
        if zc < 0.1 {
            return None;
        }
        let (xn, yn) = (xc / zc, yc / zc);
        if xn * xn + yn * yn > self.max_r2 {
            return None;
        }
        let (xd, yd) = self.cam.distort_normalized(xn, yn);
        Some((
            self.cam.fx * xd + self.cam.cx,
            self.cam.fy * yd + self.cam.cy,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::udacity_camera;

    #[test]
    fn undistort_inverts_distort_across_the_image() {
        let cam = udacity_camera();
        for (u, v) in [(0.0, 0.0), (1279.0, 719.0), (640.0, 360.0), (100.0, 600.0)] {
            let (x, y) = undistort_normalized(&cam, u, v).expect("converges");
            let (u2, v2) = cam.distort_pixel(cam.fx * x + cam.cx, cam.fy * y + cam.cy);
            assert!((u2 - u).abs() < 1e-3 && (v2 - v).abs() < 1e-3);
        }
    }

    #[test]
    fn table_ground_points_project_back_to_their_pixels() {
        let cam = udacity_camera();
        let mount = Mount::default();
        let table = ViewTable::new(&cam, &mount, false);
        let proj = Projector::new(&cam, &mount);
        let mut checked = 0;
        for (u, v) in [(640, 700), (50, 600), (1200, 470), (300, 440)] {
            if let PixelRay::Ground(g) = table.rays[v * table.width + u] {
                let (pu, pv) = proj
                    .ground_to_pixel(g.x as f64, g.z as f64)
                    .expect("visible");
                // f32 storage of the ground point limits this, not the maths.
                assert!((pu - u as f64).abs() < 0.05 && (pv - v as f64).abs() < 0.05);
                checked += 1;
            }
        }
        assert_eq!(checked, 4);
        // Pixels above the horizon see sky.
        assert!(matches!(table.rays[100 * 1280 + 640], PixelRay::Sky { .. }));
    }

    #[test]
    fn horizon_sits_where_the_default_mount_says() {
        let cam = udacity_camera();
        let proj = Projector::new(&cam, &Mount::default());
        // A point a few km ahead is essentially on the horizon.
        let (_, v) = proj.ground_to_pixel(0.0, 5000.0).unwrap();
        assert!((420.0..440.0).contains(&v), "horizon at {v}");
    }

    #[test]
    fn hood_hides_the_bottom_centre_only() {
        let cam = udacity_camera();
        let table = ViewTable::new(&cam, &Mount::default(), true);
        assert_eq!(table.rays[719 * 1280 + 640], PixelRay::Hood);
        assert!(matches!(
            table.rays[660 * 1280 + 640],
            PixelRay::Ground { .. }
        ));
    }
}
