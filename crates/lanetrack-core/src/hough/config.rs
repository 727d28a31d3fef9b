//! The `[hough]` section: the straight-lane detector's region of interest, edge and Hough
//! thresholds, outlier rule, turn thresholds and line tracker, each with a documented default
//! and range (`docs/config.md`), checked by [`HoughConfig::validate`] before the first frame.
//!
//! Lengths are fractions of the frame height and the region a polygon in fractions of the frame,
//! so one config serves any resolution of the same camera mount.

use serde::{Deserialize, Serialize};

use crate::range::{Bound, Expected, RangeError, Section};

/// Which detector `lanetrack run` uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DetectorKind {
    /// Bird's-eye view, masks, sliding windows, parabola fits, lane EKF (the default).
    #[default]
    Birdseye,
    /// Canny + probabilistic Hough on the luma plane: two straight lines and a turn hint.
    Hough,
}

impl std::str::FromStr for DetectorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "birdseye" => Ok(DetectorKind::Birdseye),
            "hough" => Ok(DetectorKind::Hough),
            _ => Err(format!(
                "invalid detector {s:?} (expected birdseye or hough)"
            )),
        }
    }
}

/// Every setting of the straight-lane detector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HoughConfig {
    /// Detector used by `lanetrack run` unless `--detector` says otherwise. Default `birdseye`.
    pub detector: DetectorKind,
    /// Region of interest: a convex quadrilateral (top-left, top-right, bottom-right,
    /// bottom-left) in fractions of frame width and height. Default: the road ahead of the
    /// Udacity camera, below the horizon and above the bonnet.
    pub roi: [[f64; 2]; 4],
    /// The luma is averaged over `downscale x downscale` blocks before edge detection (1, 2 or
    /// 4). Default 2: painted lines are 20+ px wide at 720p, so half resolution keeps every line
    /// and makes the detector four times cheaper.
    pub downscale: usize,
    /// Canny hysteresis thresholds on the L1 Sobel magnitude (`|gx| + |gy|`) of the blurred
    /// luma, in 8-bit levels (a clean step of `d` levels reads about `2.5·d` after the blur).
    /// Defaults 60 and 140.
    pub canny_low: f64,
    pub canny_high: f64,
    /// Votes a Hough line needs before it is followed, in working pixels. Default 10.
    pub hough_votes: u32,
    /// Shortest segment kept and longest gap bridged along one, as fractions of the frame
    /// height. Defaults 0.025 (18 px at 720p: the near half of a short dash) and 0.03.
    pub min_segment: f64,
    pub max_gap: f64,
    /// Segments leaning less than this from the horizontal (degrees) are not lane lines.
    /// Default 25; `max_lean_deg` (default 80) excludes near-vertical edges (poles, car sides).
    pub min_lean_deg: f64,
    pub max_lean_deg: f64,
    /// Paint test: beside a segment, the near sample on its brighter side must exceed both the
    /// other side and the same side a little further out by this many luma levels, averaged
    /// along the segment (a painted band is brighter than the road on both sides; a crack,
    /// seam or barrier foot is not). Default 15; 0 turns the test off.
    pub paint_contrast: f64,
    /// Interquartile-range rule: per side, a segment whose slope or bottom crossing lies more
    /// than `iqr_k` interquartile ranges outside the quartiles is an outlier. Default 1.5.
    pub iqr_k: f64,
    /// Turn hint: the vanishing point more than this fraction of the frame width left (right) of
    /// the centre column reads "Turn left" ("Turn right"). Default 0.06.
    pub turn_threshold: f64,
    /// Line tracker: squared Mahalanobis distance above which a measured line is rejected
    /// (chi-square, 2 degrees of freedom; 13.8 ≈ 0.1 %). Default 13.8.
    pub gate_chi2: f64,
    /// Seconds a line may go unmeasured before the track is dropped. Default 0.5.
    pub coast_timeout_s: f64,
}

impl Default for HoughConfig {
    fn default() -> Self {
        HoughConfig {
            detector: DetectorKind::Birdseye,
            roi: [[0.42, 0.62], [0.58, 0.62], [0.94, 0.93], [0.10, 0.93]],
            downscale: 2,
            canny_low: 60.0,
            canny_high: 140.0,
            hough_votes: 10,
            min_segment: 0.025,
            max_gap: 0.03,
            min_lean_deg: 25.0,
            max_lean_deg: 80.0,
            paint_contrast: 15.0,
            iqr_k: 1.5,
            turn_threshold: 0.06,
            gate_chi2: 13.8,
            coast_timeout_s: 0.5,
        }
    }
}

impl HoughConfig {
    /// # Errors
    /// [`RangeError`] naming `[hough]`, the first key whose value is out of range, the value and
    /// the range.
    pub fn validate(&self) -> Result<(), RangeError> {
        let h = Section("hough");
        let r = &self.roi;
        if r.iter().flatten().any(|v| !(0.0..=1.0).contains(v))
            || !(r[0][1] < r[3][1] && r[1][1] < r[2][1] && r[0][0] < r[1][0] && r[3][0] < r[2][0])
        {
            return Err(RangeError::rule(
                "hough",
                "roi",
                r,
                "4 corners in 0..=1, top-left, top-right, bottom-right, bottom-left, tops above bottoms",
            ));
        }
        h.check(
            "downscale",
            self.downscale as f64,
            Expected::OneOf(&[1.0, 2.0, 4.0]),
        )?;
        h.check(
            "canny_low",
            self.canny_low,
            Expected::left_open(0.0, 4080.0),
        )?;
        h.check(
            "canny_high",
            self.canny_high,
            Expected::closed(self.canny_low, 4080.0).low_from("canny_low"),
        )?;
        h.check(
            "hough_votes",
            self.hough_votes as f64,
            Expected::closed(2.0, 10_000.0),
        )?;
        h.check(
            "min_segment",
            self.min_segment,
            Expected::left_open(0.0, 1.0),
        )?;
        h.check("max_gap", self.max_gap, Expected::closed(0.0, 0.5))?;
        h.check(
            "min_lean_deg",
            self.min_lean_deg,
            Expected::between(Bound::Inclusive(1.0), Bound::Exclusive(self.max_lean_deg))
                .high_from("max_lean_deg"),
        )?;
        h.check(
            "max_lean_deg",
            self.max_lean_deg,
            Expected::left_open(self.min_lean_deg, 89.0).low_from("min_lean_deg"),
        )?;
        h.check(
            "paint_contrast",
            self.paint_contrast,
            Expected::closed(0.0, 255.0),
        )?;
        h.check("iqr_k", self.iqr_k, Expected::closed(0.0, 10.0))?;
        h.check(
            "turn_threshold",
            self.turn_threshold,
            Expected::open(0.0, 0.5),
        )?;
        h.check("gate_chi2", self.gate_chi2, Expected::above(0.0))?;
        h.check(
            "coast_timeout_s",
            self.coast_timeout_s,
            Expected::closed(0.0, 60.0),
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        HoughConfig::default().validate().unwrap();
        let mut c = HoughConfig {
            downscale: 3,
            ..HoughConfig::default()
        };
        assert_eq!(c.validate().unwrap_err().key, "downscale");
        c.downscale = 2;
        c.roi[0][1] = 0.99;
        assert_eq!(c.validate().unwrap_err().key, "roi");
        c = HoughConfig {
            canny_high: 10.0,
            ..HoughConfig::default()
        };
        let e = c.validate().unwrap_err();
        assert_eq!(e.key, "canny_high");
        assert_eq!(
            e.to_string(),
            "[hough] canny_high = 10 is out of range (expected canny_low (60) <= x <= 4080)"
        );
    }
}
