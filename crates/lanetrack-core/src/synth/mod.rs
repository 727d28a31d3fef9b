//! Synthetic dashcam video with known geometry, for measuring the lane pipeline.
//!
//! A flat road whose centre line is a chain of clothoids ([`road`]), 3.7 m lanes with a solid
//! yellow left line and a dashed white right line, seen by a pinhole camera with Brown–Conrady
//! distortion at a known height and pitch ([`view`]), while the vehicle drifts in its lane
//! ([`scenario`]). Each frame comes with a [`TruthRecord`]: radius, offset, and the ego lines'
//! pixel positions at the rows of `h_samples`. Besides daylight, a scenario's look can be
//! night ([`night`]: headlights, streetlamps, oncoming traffic), or a picture degraded after
//! shading ([`post`]: blur, contrast and noise, or no scene at all but grey noise).
//!
//! The generator only produces frames and truth; the binary hands the frames to the encoder.
//! Everything is a pure function of the [`SynthConfig`], so a seed gives byte-identical video.

mod albedo;
pub mod chessboards;
mod error;
pub mod night;
pub mod noise;
pub mod post;
pub mod road;
pub mod scenario;
mod shade;
pub mod truth;
pub mod view;

use crate::camera::CameraModel;
use crate::color::{ColorInfo, Matrix};
use crate::frame::Yuv420;

pub use error::{SynthError, MAX_FRAMES};
pub use scenario::Scenario;
pub use truth::{TruthRecord, NO_POINT};
pub use view::Mount;

use scenario::{Look, VehicleState, World};
use view::{PixelRay, Projector, ViewTable};

/// The Udacity project's dashcam calibration (1280x720), used until the camera file is read
/// from `assets/`.
pub fn udacity_camera() -> CameraModel {
    crate::camera::udacity_reference()
}

/// Everything that determines a synthetic video.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthConfig {
    pub scenario: Scenario,
    pub frames: u32,
    pub fps: f64,
    pub seed: u64,
    pub camera: CameraModel,
    pub mount: Mount,
    /// Colour space the frames are written in (and the encoder is tagged with).
    pub color: ColorInfo,
    /// Draw the bonnet across the bottom of the image (truth points behind it are not visible).
    pub hood: bool,
    /// Standard deviation of the luma sensor grain (code values); 0 for none.
    pub sensor_noise: f32,
    /// Worker threads for shading; the output does not depend on it.
    pub threads: usize,
}

impl SynthConfig {
    /// Ten seconds at 30 fps of `scenario` through the Udacity camera.
    pub fn new(scenario: Scenario) -> Self {
        SynthConfig {
            scenario,
            frames: 300,
            fps: 30.0,
            seed: 1,
            camera: udacity_camera(),
            mount: Mount::default(),
            color: ColorInfo {
                matrix: Matrix::Bt709,
                full_range: false,
            },
            hood: true,
            // About what a dashcam shows in daylight after compression smooths it.
            sensor_noise: 1.5,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }

    /// Check every value against its allowed range.
    ///
    /// # Errors
    /// The first out-of-range value, named with its range.
    pub fn validate(&self) -> Result<(), SynthError> {
        if !(1..=MAX_FRAMES).contains(&self.frames) {
            return Err(SynthError::Frames(self.frames));
        }
        if !(1.0..=240.0).contains(&self.fps) {
            return Err(SynthError::Fps(self.fps));
        }
        let h = self.mount.height_m;
        if !(0.3..=5.0).contains(&h) {
            return Err(SynthError::Height(h));
        }
        let p = self.mount.pitch_rad;
        if !(-0.5..=0.5).contains(&p) {
            return Err(SynthError::Pitch(p));
        }
        let y = self.mount.yaw_rad;
        if !(-0.3..=0.3).contains(&y) {
            return Err(SynthError::Yaw(y));
        }
        let n = self.sensor_noise;
        if !(0.0..=20.0).contains(&n) {
            return Err(SynthError::SensorNoise(n));
        }
        let c = &self.camera;
        let (w, ht) = (c.image_width, c.image_height);
        if !(16..=8192).contains(&w) || !(16..=8192).contains(&ht) {
            return Err(SynthError::ImageSize(w, ht));
        }
        if !(c.fx.is_finite() && c.fy.is_finite() && c.fx > 0.0 && c.fy > 0.0) {
            return Err(SynthError::Focal(c.fx, c.fy));
        }
        Ok(())
    }
}

/// A validated generator: the world and the per-pixel rays are built once, then any frame can
/// be rendered or its truth computed, in any order.
pub struct Generator {
    cfg: SynthConfig,
    world: World,
    table: ViewTable,
    proj: Projector,
}

impl Generator {
    /// # Errors
    /// [`SynthError`] if the configuration is out of range.
    pub fn new(cfg: SynthConfig) -> Result<Self, SynthError> {
        cfg.validate()?;
        let duration = cfg.frames as f64 / cfg.fps;
        let world = World::new(cfg.scenario, cfg.seed, duration);
        let table = ViewTable::new(&cfg.camera, &cfg.mount, cfg.hood);
        let proj = Projector::new(&cfg.camera, &cfg.mount);
        Ok(Generator {
            cfg,
            world,
            table,
            proj,
        })
    }

    pub fn config(&self) -> &SynthConfig {
        &self.cfg
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    fn vehicle(&self, frame: u32) -> VehicleState {
        self.world.vehicle(self.pts_s(frame))
    }

    pub fn pts_s(&self, frame: u32) -> f64 {
        frame as f64 / self.cfg.fps
    }

    /// The truth of frame `frame` (cheap: no pixels are shaded).
    pub fn truth(&self, frame: u32) -> TruthRecord {
        let c = &self.cfg.camera;
        truth::truth_record(
            &self.world,
            &self.vehicle(frame),
            &self.proj,
            frame as u64,
            self.pts_s(frame),
            (c.image_width, c.image_height),
            self.cfg.hood,
        )
    }

    /// Render frame `frame` into `out`, reusing its buffers.
    pub fn render(&self, frame: u32, out: &mut Yuv420) {
        self.render_with(frame, out, &mut post::BlurScratch::default());
    }

    /// [`Self::render`] with the blur's buffers owned by the caller (the `run` loop reuses
    /// one set for the whole video).
    pub fn render_with(&self, frame: u32, out: &mut Yuv420, scratch: &mut post::BlurScratch) {
        let c = &self.cfg.camera;
        let (w, h) = (c.image_width as usize, c.image_height as usize);
        // The noise planes are seeded apart from the scene's textures and the sensor grain.
        let noise_seed = self.cfg.seed ^ 0x0B1u64.rotate_left(40);
        match self.world.look {
            Look::Noise { sigma } => {
                post::fill_grey(out, w, h, self.cfg.color);
                post::add_noise(out, noise_seed, frame, sigma);
                return;
            }
            Look::Day | Look::Night(_) | Look::Blur { .. } => {}
        }
        let veh = self.vehicle(frame);
        let sprites = match &self.world.look {
            Look::Night(night) => night.sprites(
                &self.world.centre,
                &veh.pose,
                veh.s,
                self.pts_s(frame),
                &self.proj,
                h,
            ),
            _ => Vec::new(),
        };
        shade::render(
            &self.world,
            &veh,
            &self.table,
            self.cfg.color,
            noise::Grain::new(self.cfg.seed, frame, self.cfg.sensor_noise),
            &sprites,
            self.cfg.threads,
            out,
        );
        if let Look::Blur {
            sigma_px,
            contrast,
            noise_sigma,
        } = self.world.look
        {
            post::blur_frame(out, sigma_px * h as f64 / 720.0, scratch);
            post::scale_contrast(&mut out.y, contrast);
            post::add_noise(out, noise_seed, frame, noise_sigma);
        }
    }

    /// Render every frame in order into one reused buffer and hand each, with its truth, to
    /// `sink`. Stops at the first error the sink returns.
    ///
    /// # Errors
    /// Whatever `sink` returns.
    pub fn run<E>(
        &self,
        mut sink: impl FnMut(&Yuv420, &TruthRecord) -> Result<(), E>,
    ) -> Result<(), E> {
        let c = &self.cfg.camera;
        let mut frame = Yuv420::new(
            c.image_width as usize,
            c.image_height as usize,
            self.cfg.color,
        );
        let mut scratch = post::BlurScratch::default();
        for i in 0..self.cfg.frames {
            self.render_with(i, &mut frame, &mut scratch);
            sink(&frame, &self.truth(i))?;
        }
        Ok(())
    }

    /// Road coordinates `(s, d)` seen at output pixel `(u, v)` in frame `frame`, or `None` for
    /// sky and bonnet. For tests and debugging: it follows the renderer's own ray table.
    pub fn road_at_pixel(&self, frame: u32, u: usize, v: usize) -> Option<(f64, f64)> {
        let veh = self.vehicle(frame);
        match self.table.rays.get(v * self.table.width + u)? {
            PixelRay::Ground(g) => {
                let (e, n) = veh.pose.world(g.x as f64, g.z as f64);
                Some(self.world.centre.road_coords(e, n, veh.s + g.z as f64))
            }
            _ => None,
        }
    }

    /// Distorted pixel of road point `(s, d)` in frame `frame`, by the forward camera model
    /// (the path the truth takes, independent of the renderer's ray table).
    pub fn pixel_of_road(&self, frame: u32, s: f64, d: f64) -> Option<(f64, f64)> {
        let veh = self.vehicle(frame);
        let (e, n) = self.world.centre.world(s, d);
        let (x, z) = veh.pose.local(e, n);
        self.proj.ground_to_pixel(x, z)
    }
}

#[cfg(test)]
mod looks_tests;
#[cfg(test)]
mod tests;
