//! Lane tracking over time: an extended Kalman filter that turns the lane finder's noisy,
//! sometimes missing, sometimes wrong per-frame parabola fits into one smooth lane estimate.
//!
//! # State: the lane as one object
//!
//! The two lines of a lane are not independent: they share heading and curvature and sit one lane
//! width apart. So the state is the lane's centre line in the car's road frame (`s` metres ahead,
//! `x` metres to the right of the car) as a cubic, plus the width, plus how far the view's road
//! plane is off the road's:
//!
//! ```text
//!       ⎡ x_c    ⎤  lateral position of the lane centre at the car, m (offset = −x_c)
//!       ⎢ x_c'   ⎥  slope dx/ds: tangent of the lane heading relative to the car
//!   x = ⎢ x_c''  ⎥  curvature (for small slopes), 1/m
//!       ⎢ x_c''' ⎥  curvature rate along the road (clothoid parameter), 1/m²
//!       ⎢ w      ⎥  lane width across the lane, m
//!       ⎣ p      ⎦  pitch error of the view, 1/m: its lateral scale grows as 1 + p·s
//! ```
//!
//! with the centre at `x_c(s) = x_c + x_c'·s + x_c''·s²/2 + x_c'''·s³/6`. This is the classic
//! clothoid road model: every variable is a physical quantity with a known scale (so noise levels
//! can be set from how roads and drivers behave, not tuned per pixel), one line alone still
//! updates the shared shape, and a lane change is a shift of `x_c` by one width. Two sets of
//! parabola coefficients with a shared-shape constraint would say the same with less meaning and
//! with coefficients whose scales differ by 10⁶.
//!
//! The bird's-eye view is made for one road plane. Where the road ahead rises out of it (a grade
//! change, the car pitching on its springs) the view shows a point `s` metres ahead `p·s` too far
//! to the side, so the two lines spread apart with distance; on the winding Udacity clip a
//! constant-width lane then read 4.1–4.4 m and was drawn outside the paint near the car and
//! inside it far away. `p` ([`model::PITCH`]) is that spread: it moves each boundary sideways by
//! `p·s` times its own offset at the car ([`model::boundary_in_view`]), so with both lines seen it
//! is measured by their divergence, and with one it stays near zero, to which it returns on its
//! own ([`ProcessNoise::pitch_time_constant_s`]).
//!
//! "At the car" means at the road point under the camera ([`BirdsEyeScale::car_row_px`], which
//! the lane finder derives from the warp), several metres before the view's bottom row. It
//! matters: only there does the slope of a car following a bend decay to zero, as `F` assumes
//! (at the view's bottom row a bend of curvature `k` shows a steady slope `k·d`), and only there
//! is `−x_c` the offset a user means. Measured on the synthetic scenarios, counting `s` from the
//! bottom row instead made the offset error 5–7 cm and the radius error ~27 % (docs/accuracy.md).
//!
//! # The filter
//!
//! * `F`, `Q` — [`model::LaneTransition`]: the car drifts laterally by the slope times the
//!   distance travelled `v·dt`; the slope decays towards zero (the driver corrects a heading
//!   error, an Ornstein–Uhlenbeck process with [`ProcessNoise::slope_time_constant_s`]); the
//!   curvature changes by `curvature_rate · v·dt`; curvature rate and width are random walks;
//!   the pitch error decays towards zero, like the slope.
//!   `v` is [`TrackerConfig::speed_mps`] and `dt` the real interval between timestamps. `Q` is
//!   the exact discretisation of white noise on the derivatives, densities in [`ProcessNoise`].
//! * `H`, `R` — [`model::LineModel`]: a measurement is one line's parabola sampled at three
//!   bird's-eye rows (near edge, middle, far end of the view), in pixels. The boundary lies `w/2 · √(1 + x_c'(s)²)`
//!   across from the centre along a row, so `h` is non-linear and `H = ∂h/∂x` is evaluated at the
//!   prediction (tested against finite differences). `R` grows towards the far rows, with the
//!   fit's residual, and when the fit rests on few pixels ([`MeasurementNoise`]).
//! * `P` — the state covariance, started wide from the first plausible pair
//!   ([`InitialSigma`]), grown by `Q` every frame and shrunk by every accepted line. Updates use
//!   the Joseph form and re-symmetrise, so `P` stays symmetric positive definite ([`ekf`]).
//!
//! # Gating and lane changes
//!
//! Each line is compared with the prediction on its own: a line whose squared Mahalanobis
//! distance exceeds [`TrackerConfig::gate_chi2`] is rejected and reported, and the other line can
//! still be accepted. When every valid line misses, the tracker asks whether they fit the lane to
//! the left or right (the lane finder labels lines by which side of the car they are on, so after
//! a lane change it reports the neighbouring lane); if so the state is moved across one width,
//! with its covariance carried through the shift's Jacobian, and the change is reported.
//!
//! # Track life
//!
//! `acquiring` (no track yet, or one started from a pair and not yet confirmed by
//! [`TrackerConfig::confirm_frames`] accepted frames) → `tracking` → `coasting` (no line accepted:
//! predict only, `P` grows) → `lost` after [`TrackerConfig::coast_timeout_s`] without an accepted
//! line, when estimates become `None` and [`Tracker::wants_full_search`] is true until a plausible
//! pair starts a new track. While a track exists, [`Tracker::search_seed`] predicts the fits for
//! the next frame's narrow search.
//!
//! # Per frame
//!
//! ```
//! use lanetrack_core::track::{
//!     BirdsEyeScale, LaneObservation, LineObservation, PerSide, Tracker, TrackerConfig,
//! };
//!
//! let scale = BirdsEyeScale::UDACITY; // 640x720, 3.7 m ≈ 600 px, 30 m ahead
//! let mut tracker = Tracker::new(TrackerConfig::default(), scale)?;
//! for (i, pts_s) in [0.0, 0.04, 0.08].into_iter().enumerate() {
//!     // Before lane finding: a band to search around, or `None` for a full search.
//!     let _seed: Option<PerSide<[f64; 3]>> = tracker.search_seed(pts_s);
//!     let line = |c| LineObservation { fit: [0.0, 0.0, c], pixels: 4000, residual_px: 2.0 };
//!     let obs = LaneObservation { left: Some(line(20.0)), right: Some(line(620.0)) };
//!     let out = tracker.step(pts_s, &obs);
//!     assert!(out.measurement_accepted);
//!     assert!(out.offset_m.unwrap().abs() < 1e-9);
//!     if i == 2 {
//!         assert_eq!(out.status, lanetrack_core::track::TrackStatus::Tracking);
//!     }
//! }
//! # Ok::<(), lanetrack_core::track::TrackerError>(())
//! ```

pub mod config;
pub mod ekf;
mod lifecycle;
pub mod model;
pub mod observation;
mod output;
mod side;
#[cfg(any(test, feature = "test-hooks"))]
pub mod sim;
mod step;
mod tracker;

pub use config::{InitialSigma, MeasurementNoise, ProcessNoise, TrackerConfig};
pub use observation::{BirdsEyeScale, LaneObservation, LineObservation, RawGeometry, ScaleError};
pub use output::{LaneChange, LineReport, LineVerdict, TrackOutput, TrackStatus, TrackerError};
pub use side::{PerSide, Side};
pub use tracker::{Tracker, MAX_RADIUS_M};

#[cfg(test)]
mod tests;
