//! Tracker configuration: noise levels, gates and timings, with documented defaults and a
//! [`TrackerConfig::validate`] that runs before the first frame.
//!
//! Every field has a default, so a config file only names what it changes, and unknown fields are
//! an error so that a misspelt name is not silently ignored.

use crate::range::{Bound, Expected, RangeError, Section};
use serde::{Deserialize, Serialize};

/// Spectral densities of the white noise driving each random-walk state variable (see
/// [`super::model::LaneTransition`]). Over `dt` seconds a variable with density `q` gains
/// variance `q·dt`, i.e. a standard deviation of `√q` after one second.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProcessNoise {
    /// Direct lateral jitter of the lane centre (camera shake, pitch, bumps), m²/s.
    /// Default `1e-3`: 3 cm after one second.
    pub centre_psd: f64,
    /// Change of the lane's heading relative to the car (steering), 1/s.
    /// Default `4e-4`: a slope change of 0.02 (about 1.1°) in one second.
    pub slope_psd: f64,
    /// How quickly the driver steers a heading error away, s: the slope decays towards zero with
    /// this time constant (an Ornstein–Uhlenbeck process), which keeps a coasting prediction from
    /// extrapolating a momentary swerve for seconds. Default `1.0`; large values approach a
    /// pure random walk.
    pub slope_time_constant_s: f64,
    /// Direct change of curvature, 1/(m²·s). Default `1e-9`: 3e-5 /m in a second.
    pub curvature_psd: f64,
    /// Change of the curvature rate (how clothoid segments join), 1/(m⁴·s).
    /// Default `1e-10`: 1e-5 /m² in a second, i.e. curvature varying by 1e-3 /m over 100 m.
    pub curvature_rate_psd: f64,
    /// Change of lane width, m²/s. Default `1e-3`: 3 cm after one second.
    pub width_psd: f64,
    /// Change of the view's pitch error (`track::model::PITCH`: the road ahead rising or
    /// falling out of the plane the view was made for), 1/(m²·s). Default `1.5e-5`: with the
    /// time constant below, a typical excursion of 0.0047 /m (a grade change of about 0.4° seen
    /// from 1.5 m); larger ones are followed as they last.
    pub pitch_psd: f64,
    /// How quickly the pitch error returns to the view's plane, s (the view is estimated on the
    /// average road). Default `3.0`: a grade change lasts a few seconds of driving.
    pub pitch_time_constant_s: f64,
}

impl Default for ProcessNoise {
    fn default() -> Self {
        ProcessNoise {
            centre_psd: 1e-3,
            slope_psd: 4e-4,
            slope_time_constant_s: 1.0,
            curvature_psd: 1e-9,
            curvature_rate_psd: 1e-10,
            width_psd: 1e-3,
            pitch_psd: 1.5e-5,
            pitch_time_constant_s: 3.0,
        }
    }
}

/// How much a lane finder's fit is trusted (see [`super::model::LineModel`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasurementNoise {
    /// Standard deviation of a fit's column at the car, px. Default `4`.
    pub sigma_near_px: f64,
    /// Standard deviation of a fit's column at the far end of the view, px. Default `15`.
    pub sigma_far_px: f64,
    /// A fit from fewer pixels than this has its variance scaled up by `reference_pixels/pixels`.
    /// Stated for a 400x480 bird's-eye view and scaled with the view's area. Default `2000`.
    pub reference_pixels: f64,
    /// Fits from fewer pixels than this are not used at all (400x480 view, scaled like
    /// `reference_pixels`). Default `50`.
    pub min_pixels: usize,
}

impl Default for MeasurementNoise {
    fn default() -> Self {
        MeasurementNoise {
            sigma_near_px: 4.0,
            sigma_far_px: 15.0,
            reference_pixels: 2000.0,
            min_pixels: 50,
        }
    }
}

/// Initial standard deviations when a track starts from one frame's pair of fits. Wide enough that
/// the first few frames settle the state, narrow enough that the gate is meaningful at once.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSigma {
    /// Default `0.3` m.
    pub centre_m: f64,
    /// Default `0.05`.
    pub slope: f64,
    /// Default `2e-3` /m (a 500 m radius either way).
    pub curvature_per_m: f64,
    /// Default `5e-5` /m².
    pub curvature_rate_per_m2: f64,
    /// Default `0.3` m.
    pub width_m: f64,
    /// Default `0.005` /m: a track starts on the view's own plane.
    pub pitch_per_m: f64,
}

impl Default for InitialSigma {
    fn default() -> Self {
        InitialSigma {
            centre_m: 0.3,
            slope: 0.05,
            curvature_per_m: 2e-3,
            curvature_rate_per_m2: 5e-5,
            width_m: 0.3,
            pitch_per_m: 0.005,
        }
    }
}

/// Everything the tracker can be told.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// Assumed vehicle speed, m/s, which turns time into distance travelled. Default `25`
    /// (90 km/h). Only the curvature-rate and heading-drift terms depend on it.
    pub speed_mps: f64,
    pub process: ProcessNoise,
    pub measurement: MeasurementNoise,
    pub initial: InitialSigma,
    /// Chi-square bound on one line's squared Mahalanobis distance (3 degrees of freedom) above
    /// which that line is rejected. Default `16.27`, the 99.9 % point.
    pub gate_chi2: f64,
    /// Seconds without an accepted measurement after which the track is lost. Default `2.0`.
    pub coast_timeout_s: f64,
    /// Consecutive accepted frames that turn `acquiring` into `tracking`. Default `3`.
    pub confirm_frames: u32,
    /// Consecutive frames in which the lane finder's checked lane, rejected by the gate, agrees
    /// with itself (same place, width and heading within a frame's motion) after which the track
    /// is given up and started again from it: a wrong lock is left within a fraction of a
    /// second. Default `5`; `0` never switches.
    pub switch_frames: u32,
    /// Seconds without an accepted measurement after which a checked pair that the gate rejects
    /// (the second such pair since the last accepted one) ends the track, which starts again
    /// from that pair. A coasting prediction that checked measurements keep contradicting is
    /// the wrong one, even while those measurements do not agree with each other well enough
    /// to win as a second hypothesis. Default `0.8`, longer than a burst of outliers that a gate
    /// should ride out, shorter than the 1 s in which a wrong lock must be left; at least
    /// `coast_timeout_s` never gives up early.
    pub contradicted_after_s: f64,
    /// Plausible lane widths, metres; a pair outside this cannot start a track. Defaults `2.5`
    /// and `5.0`.
    pub min_lane_width_m: f64,
    pub max_lane_width_m: f64,
    /// Time constant of the recent-acceptance average that feeds `confidence`, s. Default `0.5`.
    pub acceptance_time_constant_s: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            speed_mps: 25.0,
            process: ProcessNoise::default(),
            measurement: MeasurementNoise::default(),
            initial: InitialSigma::default(),
            gate_chi2: 16.27,
            coast_timeout_s: 2.0,
            confirm_frames: 3,
            switch_frames: 5,
            contradicted_after_s: 0.8,
            min_lane_width_m: 2.5,
            max_lane_width_m: 5.0,
            acceptance_time_constant_s: 0.5,
        }
    }
}

impl TrackerConfig {
    /// Check every value against the range the filter can work with.
    ///
    /// # Errors
    /// [`RangeError`] naming `[tracker]`, the first bad key, its value and its allowed range.
    pub fn validate(&self) -> Result<(), RangeError> {
        let p = &self.process;
        let m = &self.measurement;
        let i = &self.initial;
        let t = Section("tracker");
        // Ranges are generous: they exclude what breaks the maths (zero or negative variances,
        // overflow when squared), not what is merely unusual.
        let checks: [(&'static str, f64, f64, f64); 24] = [
            ("speed_mps", self.speed_mps, 0.0, 100.0),
            ("process.centre_psd", p.centre_psd, 1e-12, 1e3),
            ("process.slope_psd", p.slope_psd, 1e-14, 1.0),
            (
                "process.slope_time_constant_s",
                p.slope_time_constant_s,
                0.1,
                1e3,
            ),
            ("process.curvature_psd", p.curvature_psd, 1e-20, 1e-2),
            (
                "process.curvature_rate_psd",
                p.curvature_rate_psd,
                1e-24,
                1e-4,
            ),
            ("process.width_psd", p.width_psd, 1e-12, 1e2),
            ("process.pitch_psd", p.pitch_psd, 1e-20, 1e-2),
            (
                "process.pitch_time_constant_s",
                p.pitch_time_constant_s,
                0.1,
                1e3,
            ),
            ("measurement.sigma_near_px", m.sigma_near_px, 0.01, 1e3),
            ("measurement.sigma_far_px", m.sigma_far_px, 0.01, 1e3),
            ("measurement.reference_pixels", m.reference_pixels, 1.0, 1e9),
            ("initial.centre_m", i.centre_m, 1e-4, 10.0),
            ("initial.slope", i.slope, 1e-6, 1.0),
            ("initial.curvature_per_m", i.curvature_per_m, 1e-8, 1.0),
            (
                "initial.curvature_rate_per_m2",
                i.curvature_rate_per_m2,
                1e-12,
                1.0,
            ),
            ("initial.width_m", i.width_m, 1e-4, 10.0),
            ("initial.pitch_per_m", i.pitch_per_m, 1e-8, 0.1),
            ("gate_chi2", self.gate_chi2, 0.1, 1e6),
            ("coast_timeout_s", self.coast_timeout_s, 0.0, 60.0),
            ("contradicted_after_s", self.contradicted_after_s, 0.0, 60.0),
            ("min_lane_width_m", self.min_lane_width_m, 0.5, 20.0),
            ("max_lane_width_m", self.max_lane_width_m, 0.5, 20.0),
            (
                "acceptance_time_constant_s",
                self.acceptance_time_constant_s,
                1e-3,
                60.0,
            ),
        ];
        for (key, value, min, max) in checks {
            t.check(key, value, Expected::closed(min, max))?;
        }
        t.check(
            "max_lane_width_m",
            self.max_lane_width_m,
            Expected::between(
                Bound::Exclusive(self.min_lane_width_m),
                Bound::Inclusive(20.0),
            )
            .low_from("min_lane_width_m"),
        )?;
        t.check(
            "confirm_frames",
            self.confirm_frames,
            Expected::closed(1.0, 1000.0),
        )?;
        t.check(
            "switch_frames",
            self.switch_frames,
            Expected::closed(0.0, 1000.0),
        )?;
        t.check_count(
            "measurement.min_pixels",
            m.min_pixels,
            Expected::at_least(1.0),
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        TrackerConfig::default().validate().unwrap();
    }

    #[test]
    fn bad_value_is_named_with_its_range() {
        let mut c = TrackerConfig::default();
        c.process.slope_psd = -1.0;
        let msg = c.validate().unwrap_err().to_string();
        assert_eq!(
            msg,
            "[tracker] process.slope_psd = -1 is out of range \
             (expected 0.00000000000001 <= x <= 1)"
        );
        c = TrackerConfig::default();
        c.gate_chi2 = f64::NAN;
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("gate_chi2 = NaN"));
        c = TrackerConfig::default();
        c.max_lane_width_m = 2.0;
        let e = c.validate().unwrap_err();
        assert_eq!(e.key, "max_lane_width_m");
        assert!(e.to_string().contains("min_lane_width_m (2.5) < x"), "{e}");
        c = TrackerConfig::default();
        c.coast_timeout_s = -1.0;
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "[tracker] coast_timeout_s = -1 is out of range (expected 0 <= x <= 60)"
        );
    }

    #[test]
    fn partial_toml_keeps_defaults_and_unknown_fields_fail() {
        let c: TrackerConfig =
            toml::from_str("coast_timeout_s = 1.5\n[process]\nwidth_psd = 0.01\n").unwrap();
        assert_eq!(c.coast_timeout_s, 1.5);
        assert_eq!(c.process.width_psd, 0.01);
        assert_eq!(c.process.slope_psd, ProcessNoise::default().slope_psd);
        assert!(toml::from_str::<TrackerConfig>("coast_timout_s = 1.5").is_err());
        assert!(toml::from_str::<TrackerConfig>("[process]\nslope = 1.0").is_err());
    }
}
