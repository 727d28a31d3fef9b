//! Synthetic drives with known truth, for the tracker's tests and benchmark.
//!
//! A road whose curvature varies smoothly along its length, a car drifting within its lane (and
//! optionally changing lanes), and what a lane finder would report: the true boundaries fitted
//! with parabolas in the bird's-eye view, then corrupted with noise, dropouts and wild outliers.
//! The true boundaries are built as exact perpendicular offsets of the centre line and fitted by
//! least squares, so the truth is *not* drawn from the tracker's own measurement model.
//!
//! The random numbers come from a small seeded generator so that every run is the same.

use crate::rng::SplitMix64;
use std::ops::Range;

use super::model::{centre_at, State, CENTRE, CURVATURE, CURVATURE_RATE, PITCH, SLOPE, WIDTH};
use super::observation::{
    curvature_of, fit_through, BirdsEyeScale, LaneObservation, LineObservation,
};

/// A scripted drive.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub seed: u64,
    pub fps: f64,
    pub frames: usize,
    pub speed_mps: f64,
    /// Mean road curvature, 1/m (`1e-3` is the Udacity highway's ~1 km radius).
    pub mean_curvature: f64,
    /// Amplitude of the car's drift within the lane, metres.
    pub drift_m: f64,
    /// Standard deviation of the measured columns at the car, the middle and the far row, px.
    pub noise_px: [f64; 3],
    /// Frames with no lines at all.
    pub dropouts: Vec<Range<usize>>,
    /// Frames whose lines are replaced by random garbage.
    pub outliers: Vec<Range<usize>>,
    /// Probability that one of the two lines is missing on a frame.
    pub single_line_loss: f64,
    /// `(start time s, duration s, lanes)`: a smooth move of `lanes` lane widths to the right.
    pub lane_change: Option<(f64, f64, f64)>,
    /// Amplitude of the view's pitch error, 1/m ([`super::model::PITCH`]): a road rolling over
    /// hills, the grade relative to the car swinging with a 7 s period. The view then shows
    /// each true point at `s/(1 − p·s)` ahead and `1/(1 − p·s)` times as far to the side, the
    /// exact projection rather than the tracker's second-order model of it.
    pub view_pitch_per_m: f64,
}

impl Default for Scenario {
    /// Thirty seconds of the Udacity highway: 25 fps, 25 m/s, ~1 km radius, ±0.3 m drift.
    fn default() -> Self {
        Scenario {
            seed: 1,
            fps: 25.0,
            frames: 750,
            speed_mps: 25.0,
            mean_curvature: 1e-3,
            drift_m: 0.3,
            noise_px: [3.0, 5.0, 10.0],
            dropouts: Vec::new(),
            outliers: Vec::new(),
            single_line_loss: 0.05,
            lane_change: None,
            view_pitch_per_m: 0.0,
        }
    }
}

/// What was really there on a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Car offset from the centre of the lane it is in, metres, positive = right of centre.
    pub offset_m: f64,
    /// Signed curvature of the lane centre at the car, 1/m.
    pub curvature_per_m: f64,
    /// The same lane in the tracker's state coordinates.
    pub state: State,
    /// Which lane the car is in, counted to the right from where it started.
    pub lane: i64,
    /// True `(left, right)` fits, bird's-eye px.
    pub fits: ([f64; 3], [f64; 3]),
}

/// One frame of a drive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimFrame {
    pub index: usize,
    pub pts_s: f64,
    pub truth: Truth,
    pub obs: LaneObservation,
}

/// Generate every frame of `scenario` as seen through `scale`.
pub fn generate(scenario: &Scenario, scale: &BirdsEyeScale) -> Vec<SimFrame> {
    let mut rng = SplitMix64::new(scenario.seed);
    (0..scenario.frames)
        .map(|index| {
            let t = index as f64 / scenario.fps;
            let truth = truth_at(scenario, scale, t);
            let obs = if in_any(&scenario.dropouts, index) {
                LaneObservation::default()
            } else if in_any(&scenario.outliers, index) {
                LaneObservation {
                    left: Some(garbage_line(&mut rng, scale)),
                    right: Some(garbage_line(&mut rng, scale)),
                }
            } else {
                let mut left = Some(noisy_line(&mut rng, scale, &truth.fits.0, scenario));
                let mut right = Some(noisy_line(&mut rng, scale, &truth.fits.1, scenario));
                if rng.next_f64() < scenario.single_line_loss {
                    if rng.next_f64() < 0.5 {
                        left = None;
                    } else {
                        right = None;
                    }
                }
                LaneObservation { left, right }
            };
            SimFrame {
                index,
                pts_s: t,
                truth,
                obs,
            }
        })
        .collect()
}

fn in_any(ranges: &[Range<usize>], i: usize) -> bool {
    ranges.iter().any(|r| r.contains(&i))
}

/// Road curvature `s` metres along the road and its derivative.
fn road_curvature(mean: f64, s: f64) -> (f64, f64) {
    use std::f64::consts::TAU;
    let (l1, l2) = (1500.0, 600.0);
    let (a1, a2) = (0.5 * mean, 3e-4);
    let k = mean + a1 * (TAU * s / l1).sin() + a2 * (TAU * s / l2 + 1.0).sin();
    let dk = a1 * TAU / l1 * (TAU * s / l1).cos() + a2 * TAU / l2 * (TAU * s / l2 + 1.0).cos();
    (k, dk)
}

/// The car's lateral position relative to the centre of the lane it started in, metres right.
fn lateral(scenario: &Scenario, width: f64, t: f64) -> f64 {
    use std::f64::consts::TAU;
    // Two weaves, 9 s and 4.1 s: at ±0.3 m the lateral acceleration peaks near 0.3 m/s², a
    // restless but ordinary highway driver.
    let drift =
        scenario.drift_m * (0.7 * (TAU * t / 9.0).sin() + 0.3 * (TAU * t / 4.1 + 0.5).sin());
    let change = scenario
        .lane_change
        .map_or(0.0, |(start, duration, lanes)| {
            let u = ((t - start) / duration).clamp(0.0, 1.0);
            lanes * width * u * u * (3.0 - 2.0 * u)
        });
    drift + change
}

fn lane_width(t: f64) -> f64 {
    3.7 + 0.05 * (std::f64::consts::TAU * t / 20.0).sin()
}

fn truth_at(scenario: &Scenario, scale: &BirdsEyeScale, t: f64) -> Truth {
    let w = lane_width(t);
    let total = lateral(scenario, w, t);
    let lane = (total / w).round();
    let d = total - lane * w;
    // The car-frame slope of the lane centre is how fast the car moves across it per metre.
    let h = 1e-4;
    let rate = (lateral(scenario, w, t + h) - lateral(scenario, w, t - h)) / (2.0 * h);
    let (k, dk) = road_curvature(scenario.mean_curvature, scenario.speed_mps * t);
    let mut state = State::zeros();
    state[CENTRE] = -d;
    state[SLOPE] = -rate / scenario.speed_mps;
    state[CURVATURE] = k;
    state[CURVATURE_RATE] = dk;
    state[WIDTH] = w;
    state[PITCH] = scenario.view_pitch_per_m * (std::f64::consts::TAU * t / 7.0).sin();
    Truth {
        offset_m: d,
        curvature_per_m: curvature_of(state[SLOPE], state[CURVATURE]),
        state,
        lane: lane as i64,
        fits: (true_fit(&state, scale, -1.0), true_fit(&state, scale, 1.0)),
    }
}

/// Least-squares parabola through the exact perpendicular offset of the centre line.
fn true_fit(x: &State, scale: &BirdsEyeScale, sign: f64) -> [f64; 3] {
    const SAMPLES: usize = 32;
    // The true distance the view's far edge shows (the view's own reach with no pitch error).
    let reach = scale.look_ahead_m() / (1.0 + x[PITCH] * scale.look_ahead_m()).max(0.1);
    let half = 0.5 * x[WIDTH];
    // Normal equations of x = a y² + b y + c in a centred, scaled row variable u for conditioning.
    let y_mid = 0.5 * scale.bottom_row();
    let y_scale = y_mid;
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for i in 0..SAMPLES {
        let s = reach * i as f64 / (SAMPLES - 1) as f64;
        let (pos, slope) = centre_at(x, s);
        let root = (1.0 + slope * slope).sqrt();
        let s_off = s - sign * half * slope / root;
        let x_off = pos + sign * half / root;
        // Where a view made for another road plane shows the point (1 with no pitch error).
        let stretch = 1.0 / (1.0 - x[PITCH] * s_off).max(0.1);
        let u = (scale.row_of_s(s_off * stretch) - y_mid) / y_scale;
        let col = scale.col_of_metres(x_off * stretch);
        let row = nalgebra::Vector3::new(u * u, u, 1.0);
        ata += row * row.transpose();
        atb += row * col;
    }
    let p = ata
        .lu()
        .solve(&atb)
        .unwrap_or_else(nalgebra::Vector3::zeros);
    // Back from u = (y − y_mid)/y_scale to y by sampling the fit at three rows.
    let ys = [0.0, y_mid, scale.bottom_row()];
    let xs = ys.map(|y| {
        let u = (y - y_mid) / y_scale;
        p[0] * u * u + p[1] * u + p[2]
    });
    fit_through(ys, xs)
}

fn noisy_line(
    rng: &mut SplitMix64,
    scale: &BirdsEyeScale,
    fit: &[f64; 3],
    sc: &Scenario,
) -> LineObservation {
    let ys = [scale.bottom_row(), 0.5 * scale.bottom_row(), 0.0];
    let xs = [0, 1, 2].map(|i| {
        let y = ys[i];
        (fit[0] * y + fit[1]) * y + fit[2] + sc.noise_px[i] * rng.normal()
    });
    LineObservation {
        fit: fit_through(ys, xs),
        pixels: 2000 + (rng.next_f64() * 6000.0) as usize,
        residual_px: 1.0 + 3.0 * rng.next_f64(),
    }
}

/// A fit that a lane finder confused by shadows or a crossing car might return.
fn garbage_line(rng: &mut SplitMix64, scale: &BirdsEyeScale) -> LineObservation {
    let w = scale.width_px as f64;
    let h = scale.bottom_row();
    let xs = [
        rng.next_f64() * w,
        rng.next_f64() * w,
        (rng.next_f64() * 2.0 - 0.5) * w,
    ];
    LineObservation {
        fit: fit_through([h, 0.5 * h, 0.0], xs),
        pixels: 500 + (rng.next_f64() * 4000.0) as usize,
        residual_px: 5.0 + 20.0 * rng.next_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::observation::RawGeometry;

    #[test]
    fn noiseless_fits_read_back_the_truth() {
        let scale = BirdsEyeScale::UDACITY;
        let sc = Scenario::default();
        for t in [0.0, 3.3, 11.0] {
            let truth = truth_at(&sc, &scale, t);
            let g = RawGeometry::from_pair(&truth.fits.0, &truth.fits.1, &scale);
            assert!(
                (g.offset_m() - truth.offset_m).abs() < 0.01,
                "{g:?} {truth:?}"
            );
            assert!((g.width_m - truth.state[WIDTH]).abs() < 0.01);
            // A parabola over 30 m cannot follow a clothoid exactly; 1e-4 /m is a 10 % radius
            // error at 1 km, well below the noise the tracker must remove.
            assert!((g.curvature_per_m() - truth.curvature_per_m).abs() < 1e-4);
        }
    }

    #[test]
    fn lane_change_moves_the_lane_index() {
        let scale = BirdsEyeScale::UDACITY;
        let sc = Scenario {
            lane_change: Some((2.0, 3.0, 1.0)),
            ..Scenario::default()
        };
        assert_eq!(truth_at(&sc, &scale, 1.0).lane, 0);
        assert_eq!(truth_at(&sc, &scale, 6.0).lane, 1);
        assert!(truth_at(&sc, &scale, 6.0).offset_m.abs() < 1.0);
    }
}
