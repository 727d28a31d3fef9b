//! Lane-finding configuration: every threshold with a documented default, read from TOML and
//! checked by [`LaneConfig::validate`] before the first frame is processed.
//!
//! Thresholds are expressed in units that do not change with the bird's-eye resolution (metres,
//! fractions of the view, ratios of brightness), so changing `[warp]` sizes needs no retuning.

use serde::{Deserialize, Serialize};

use crate::range::{Expected, RangeError, Section};

use super::light::{Adaptive, LightConfig};

/// All lane-finding parameters. `LaneConfig::default()` is tuned on the Udacity footage but
/// deliberately relies on relative measures (local contrast, saturation) rather than absolute
/// brightness so that it transfers to other cameras and light.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct LaneConfig {
    pub warp: WarpConfig,
    pub masks: MaskConfig,
    pub search: SearchConfig,
    pub checks: CheckConfig,
    pub draw: DrawConfig,
}

/// The bird's-eye view: which road trapezoid of the (undistorted) frame becomes the rectangle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WarpConfig {
    /// Source trapezoid in the undistorted frame as fractions of frame width/height, in the order
    /// top-left, top-right, bottom-right, bottom-left. Default: chosen so the straight lane of
    /// Udacity's `straight_lines1.jpg` becomes two parallel vertical lines.
    pub src: [[f64; 2]; 4],
    /// Fraction of the bird's-eye width at which the left/right source corners land (the right
    /// ones land at `1 - dst_margin`). Default 0.25: the lane fills the middle half, leaving room
    /// for curves and lane changes.
    pub dst_margin: f64,
    /// Bird's-eye width in pixels. Default 400.
    pub width: usize,
    /// Bird's-eye height in pixels. Default 480. Half of it (240) halves the lane finder's
    /// per-frame work and estimates the same view, but loses sharp bends (docs/benchmarks.md).
    pub height: usize,
    /// Real lateral distance between the two trapezoid sides, in metres (the lane width of the
    /// calibration picture; 3.7 m is a US highway lane). Default 3.7.
    pub lane_width_m: f64,
    /// Real distance along the road covered by the bird's-eye height, in metres. Default 30.
    pub view_length_m: f64,
}

impl Default for WarpConfig {
    fn default() -> Self {
        WarpConfig {
            src: [
                [0.4564, 0.64],
                [0.5481, 0.64],
                [0.8190, 0.95],
                [0.2019, 0.95],
            ],
            dst_margin: 0.25,
            width: 400,
            height: 480,
            lane_width_m: 3.7,
            view_length_m: 30.0,
        }
    }
}

impl WarpConfig {
    /// Metres per bird's-eye pixel across the road.
    pub fn xm_per_px(&self) -> f64 {
        self.lane_width_m / ((1.0 - 2.0 * self.dst_margin) * self.width as f64)
    }

    /// Metres per bird's-eye pixel along the road.
    pub fn ym_per_px(&self) -> f64 {
        self.view_length_m / self.height as f64
    }
}

/// Binary masks on the bird's-eye view.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaskConfig {
    /// Widest painted line expected, in metres; the side windows of the local-contrast test start
    /// this far from the pixel. Default 0.35.
    pub line_width_max_m: f64,
    /// Width of each side window of the local-contrast test, in metres. Default 0.4.
    pub side_window_m: f64,
    /// A line pixel's lightness must exceed the brighter side mean by this fraction of it
    /// (Weber contrast, so it holds in shade and at dusk alike). Default 0.12.
    pub white_contrast: f64,
    /// Half-width of the wider "road level" window, metres: paint must also be brighter than the
    /// mean of the road around it by the same contrast, so the clean concrete between two dark
    /// stains (brighter than both neighbours, but not than the road) is not taken for paint.
    /// Default 1.5.
    pub road_window_m: f64,
    /// ... and by at least this many 8-bit levels, so sensor noise on black road is ignored.
    /// Default 10.
    pub white_min_step: f64,
    /// White lines are unsaturated: HLS saturation at most this (0..1). Default 0.45.
    pub white_max_saturation: f64,
    /// Yellow hue range in degrees (HSV/HLS hue, 0 = red, 60 = yellow). Default 28..=65.
    pub yellow_hue_min: f64,
    pub yellow_hue_max: f64,
    /// Minimum HLS saturation (0..1) of yellow paint. Default 0.3.
    pub yellow_min_saturation: f64,
    /// Yellow paint must be more yellow (blue-difference below the sides) than its surroundings by
    /// this many chroma levels, so beige concrete and dry grass are not taken for paint. Default 6.
    pub yellow_min_step: f64,
    /// Sobel-x response relative to local lightness that counts as an edge of a painted line.
    /// Default 0.5 (the 3x3 Sobel sums 4 pixel differences, so 0.5 is a ~12% step).
    pub gradient_contrast: f64,
    /// Minimum Sobel-x response in levels. Default 40.
    pub gradient_min: f64,
    /// Gamma on the bird's-eye luma: `auto` (frames whose median luma is below 50: night,
    /// tunnels), `on` or `off`. Default `auto`.
    pub gamma: Adaptive,
    /// De-hazing (dark-channel prior, one transmission for the view): `auto` (the 1st–99th
    /// percentile spread of the luma below 60: fog, glare on the windscreen), `on` or `off`.
    /// Default `auto`.
    pub dehaze: Adaptive,
    /// CLAHE on the bird's-eye luma: `auto` (tile means 4x apart, deep shade beside sun, or
    /// 15 % of the view bleached white by glare), `on` or `off`. Default `auto`.
    pub clahe: Adaptive,
    /// Scale `white_min_step`, `yellow_min_step` and `gradient_min` with the view's 1st–99th
    /// percentile luma spread (to half at most): `auto` (spread below 120), `on` or `off`.
    /// Default `auto`.
    pub percentile_thresholds: Adaptive,
}

impl MaskConfig {
    /// The light-adaptation keys.
    pub fn light(&self) -> LightConfig {
        LightConfig {
            gamma: self.gamma,
            dehaze: self.dehaze,
            clahe: self.clahe,
            percentile_thresholds: self.percentile_thresholds,
        }
    }
}

impl Default for MaskConfig {
    fn default() -> Self {
        MaskConfig {
            line_width_max_m: 0.35,
            side_window_m: 0.4,
            road_window_m: 1.5,
            white_contrast: 0.12,
            white_min_step: 10.0,
            white_max_saturation: 0.45,
            yellow_hue_min: 28.0,
            yellow_hue_max: 65.0,
            yellow_min_saturation: 0.3,
            yellow_min_step: 6.0,
            gradient_contrast: 0.5,
            gradient_min: 40.0,
            gamma: Adaptive::Auto,
            dehaze: Adaptive::Auto,
            clahe: Adaptive::Auto,
            percentile_thresholds: Adaptive::Auto,
        }
    }
}

/// Base finding, sliding windows and the search around a prior fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SearchConfig {
    /// Number of sliding windows stacked over the bird's-eye height. Default 9.
    pub windows: usize,
    /// Half-width of a sliding window, metres. Default 0.6.
    pub window_margin_m: f64,
    /// A window re-centres on its pixels only if at least this fraction of it is set. Default 0.01.
    pub window_min_fill: f64,
    /// Half-width of the band around a prior fit, metres. Default 0.5.
    pub prior_margin_m: f64,
    /// After the first fit, pixels are collected again within this distance of it (metres) and
    /// refitted, so blobs caught by a window at the edge of its margin do not bend the line.
    /// Default 0.3.
    pub refine_margin_m: f64,
    /// The lines are fitted as parallel curves unless that fits either line worse than its own
    /// fit by more than this RMS distance (metres): then they really diverge. Default 0.05.
    pub parallel_slack_m: f64,
    /// The two bases must be this far apart (metres) ... Default 2.6.
    pub base_min_width_m: f64,
    /// ... and at most this far. Default 4.8.
    pub base_max_width_m: f64,
    /// A row's mask pixels inside a window (or the band around a prior) count only if their
    /// columns' standard deviation is at most this, metres: one painted line (or a double line)
    /// crosses a row as a narrow run, gravel, leaves and a barrier's face spread across it.
    /// Default 0.2.
    pub max_row_spread_m: f64,
    /// The lane centre between the bases may be at most this far from the vehicle, metres.
    /// Default 1.6.
    pub base_max_offset_m: f64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            windows: 9,
            window_margin_m: 0.6,
            window_min_fill: 0.01,
            prior_margin_m: 0.5,
            refine_margin_m: 0.3,
            parallel_slack_m: 0.05,
            base_min_width_m: 2.6,
            base_max_width_m: 4.8,
            max_row_spread_m: 0.2,
            base_max_offset_m: 1.6,
        }
    }
}

/// Sanity checks deciding whether a measurement is `detected`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CheckConfig {
    /// Each line needs at least this fraction of the bird's-eye area in mask pixels. Default 0.0015.
    pub min_line_pixel_fraction: f64,
    /// Each line's pixels must span at least this fraction of the view height. Default 0.3.
    pub min_line_span: f64,
    /// Plausible lane width range, metres. Default 2.6..=4.8.
    pub min_lane_width_m: f64,
    pub max_lane_width_m: f64,
    /// Largest difference between the widest and narrowest lane width along the view (parallel
    /// lines), metres, over the rows where both lines are seen. Default 1.2: a flat-road view of
    /// a road whose grade changes by 1° (a crest, a dip) makes real lines converge or diverge by
    /// about 1 m over 30 m.
    pub max_width_spread_m: f64,
    /// Smallest plausible radius of curvature, metres. Default 40: mountain roads bend down
    /// to 50 m, with room for such a bend measured tight.
    pub min_radius_m: f64,
    /// Largest RMS distance of a line's pixels from its fit, metres. Default 0.25.
    pub max_residual_m: f64,
    /// A painted line is a stripe: mask pixels within `STRIPE_HALF_WIDTH_M` of the fit must be
    /// at least this many times as dense as in the road beside it. Noise, blur and textured
    /// road fill both alike (about 1); paint on asphalt is well above 10. Default 3.
    pub min_stripe_contrast: f64,
}

impl Default for CheckConfig {
    fn default() -> Self {
        CheckConfig {
            min_line_pixel_fraction: 0.0015,
            min_line_span: 0.3,
            min_lane_width_m: 2.6,
            max_lane_width_m: 4.8,
            max_width_spread_m: 1.2,
            min_radius_m: 40.0,
            max_residual_m: 0.25,
            min_stripe_contrast: 3.0,
        }
    }
}

/// Overlay colours and opacity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrawConfig {
    /// Lane area colour, RGB. Default green.
    pub lane_rgb: [u8; 3],
    /// Opacity of the lane area, 0..=1. Default 0.3.
    pub lane_alpha: f64,
    /// Left and right line colours, RGB. Default red and blue.
    pub left_rgb: [u8; 3],
    pub right_rgb: [u8; 3],
    /// Opacity of the lines. Default 0.8.
    pub line_alpha: f64,
    /// Drawn line width, metres on the road. Default 0.3.
    pub line_width_m: f64,
}

impl Default for DrawConfig {
    fn default() -> Self {
        DrawConfig {
            lane_rgb: [0, 220, 0],
            lane_alpha: 0.3,
            left_rgb: [230, 30, 30],
            right_rgb: [30, 60, 240],
            line_alpha: 0.8,
            line_width_m: 0.3,
        }
    }
}

impl LaneConfig {
    /// Check every value against its allowed range.
    ///
    /// # Errors
    /// [`RangeError`] naming the section, the first bad key, its value and its allowed range.
    // Over 120 lines: one range check a key, section by section in the order docs/config.md
    // lists them, so a reader can hold the two side by side; split, the order would be lost.
    pub fn validate(&self) -> Result<(), RangeError> {
        let w = &self.warp;
        let warp = Section("warp");
        const NAMES: [&str; 4] = [
            "src[0] (top-left)",
            "src[1] (top-right)",
            "src[2] (bottom-right)",
            "src[3] (bottom-left)",
        ];
        for (name, p) in NAMES.into_iter().zip(w.src) {
            warp.check(name, p[0], Expected::closed(0.0, 1.0))?;
            warp.check(name, p[1], Expected::closed(0.0, 1.0))?;
        }
        let [tl, tr, br, bl] = w.src;
        if !(tl[0] < tr[0] && bl[0] < br[0] && tl[1] < bl[1] && tr[1] < br[1]) {
            return Err(RangeError::rule(
                "warp",
                "src",
                w.src,
                "top-left, top-right, bottom-right, bottom-left with left < right and top above bottom",
            ));
        }
        warp.check("dst_margin", w.dst_margin, Expected::closed(0.0, 0.45))?;
        warp.check_count("width", w.width, Expected::closed(32.0, 4096.0))?;
        warp.check_count("height", w.height, Expected::closed(32.0, 4096.0))?;
        warp.check("lane_width_m", w.lane_width_m, Expected::closed(1.0, 10.0))?;
        warp.check(
            "view_length_m",
            w.view_length_m,
            Expected::closed(2.0, 500.0),
        )?;

        let m = &self.masks;
        let masks = Section("masks");
        masks.check(
            "line_width_max_m",
            m.line_width_max_m,
            Expected::closed(0.02, 2.0),
        )?;
        masks.check(
            "side_window_m",
            m.side_window_m,
            Expected::closed(0.02, 3.0),
        )?;
        masks.check(
            "road_window_m",
            m.road_window_m,
            Expected::closed(0.1, 20.0),
        )?;
        masks.check(
            "white_contrast",
            m.white_contrast,
            Expected::closed(0.0, 5.0),
        )?;
        masks.check(
            "white_min_step",
            m.white_min_step,
            Expected::closed(0.0, 255.0),
        )?;
        masks.check(
            "white_max_saturation",
            m.white_max_saturation,
            Expected::closed(0.0, 1.0),
        )?;
        masks.check(
            "yellow_hue_min",
            m.yellow_hue_min,
            Expected::closed(0.0, 360.0),
        )?;
        masks.check(
            "yellow_hue_max",
            m.yellow_hue_max,
            Expected::closed(m.yellow_hue_min, 360.0).low_from("yellow_hue_min"),
        )?;
        masks.check(
            "yellow_min_saturation",
            m.yellow_min_saturation,
            Expected::closed(0.0, 1.0),
        )?;
        masks.check(
            "yellow_min_step",
            m.yellow_min_step,
            Expected::closed(0.0, 255.0),
        )?;
        masks.check(
            "gradient_contrast",
            m.gradient_contrast,
            Expected::closed(0.0, 8.0),
        )?;
        masks.check(
            "gradient_min",
            m.gradient_min,
            Expected::closed(0.0, 2040.0),
        )?;

        let s = &self.search;
        let search = Section("search");
        search.check_count("windows", s.windows, Expected::closed(1.0, 64.0))?;
        search.check(
            "window_margin_m",
            s.window_margin_m,
            Expected::closed(0.05, 5.0),
        )?;
        search.check(
            "window_min_fill",
            s.window_min_fill,
            Expected::closed(0.0, 1.0),
        )?;
        search.check(
            "prior_margin_m",
            s.prior_margin_m,
            Expected::closed(0.05, 5.0),
        )?;
        search.check(
            "refine_margin_m",
            s.refine_margin_m,
            Expected::closed(0.02, 5.0),
        )?;
        search.check(
            "parallel_slack_m",
            s.parallel_slack_m,
            Expected::closed(0.0, 5.0),
        )?;
        search.check(
            "base_min_width_m",
            s.base_min_width_m,
            Expected::closed(0.5, 20.0),
        )?;
        search.check(
            "base_max_width_m",
            s.base_max_width_m,
            Expected::closed(s.base_min_width_m, 20.0).low_from("base_min_width_m"),
        )?;
        search.check(
            "max_row_spread_m",
            s.max_row_spread_m,
            Expected::closed(0.01, 10.0),
        )?;
        search.check(
            "base_max_offset_m",
            s.base_max_offset_m,
            Expected::closed(0.0, 20.0),
        )?;

        let c = &self.checks;
        let checks = Section("checks");
        checks.check(
            "min_line_pixel_fraction",
            c.min_line_pixel_fraction,
            Expected::closed(0.0, 0.5),
        )?;
        checks.check("min_line_span", c.min_line_span, Expected::closed(0.0, 1.0))?;
        checks.check(
            "min_lane_width_m",
            c.min_lane_width_m,
            Expected::closed(0.5, 20.0),
        )?;
        checks.check(
            "max_lane_width_m",
            c.max_lane_width_m,
            Expected::closed(c.min_lane_width_m, 20.0).low_from("min_lane_width_m"),
        )?;
        checks.check(
            "max_width_spread_m",
            c.max_width_spread_m,
            Expected::closed(0.0, 20.0),
        )?;
        checks.check("min_radius_m", c.min_radius_m, Expected::closed(0.0, 1e6))?;
        checks.check(
            "max_residual_m",
            c.max_residual_m,
            Expected::closed(0.0, 10.0),
        )?;
        checks.check(
            "min_stripe_contrast",
            c.min_stripe_contrast,
            Expected::closed(0.0, 1e3),
        )?;

        let d = &self.draw;
        let draw = Section("draw");
        draw.check("lane_alpha", d.lane_alpha, Expected::closed(0.0, 1.0))?;
        draw.check("line_alpha", d.line_alpha, Expected::closed(0.0, 1.0))?;
        draw.check("line_width_m", d.line_width_m, Expected::closed(0.0, 5.0))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<LaneConfig, String> {
        let c: LaneConfig = toml::from_str(s).map_err(|e| e.to_string())?;
        c.validate().map_err(|e| e.to_string())?;
        Ok(c)
    }

    #[test]
    fn defaults_are_valid() {
        LaneConfig::default().validate().unwrap();
    }

    #[test]
    fn empty_toml_gives_defaults() {
        assert_eq!(parse("").unwrap(), LaneConfig::default());
    }

    #[test]
    fn partial_toml_overrides_one_value() {
        let c = parse("[search]\nwindows = 12\n").unwrap();
        assert_eq!(c.search.windows, 12);
        assert_eq!(c.masks, MaskConfig::default());
    }

    #[test]
    fn unknown_key_is_an_error() {
        let e = parse("[search]\nwindow = 12\n").unwrap_err();
        assert!(e.contains("window"), "{e}");
    }

    #[test]
    fn bad_value_names_the_section_key_and_range() {
        let e = parse("[draw]\nlane_alpha = 1.5\n").unwrap_err();
        assert_eq!(
            e,
            "[draw] lane_alpha = 1.5 is out of range (expected 0 <= x <= 1)"
        );
        let e = parse("[checks]\nmin_lane_width_m = 3.0\nmax_lane_width_m = 2.0\n").unwrap_err();
        assert_eq!(
            e,
            "[checks] max_lane_width_m = 2 is out of range \
             (expected min_lane_width_m (3) <= x <= 20)"
        );
    }

    #[test]
    fn crossed_trapezoid_is_rejected() {
        let mut c = LaneConfig::default();
        c.warp.src.swap(0, 1);
        let e = c.validate().unwrap_err();
        assert_eq!((e.section, e.key), ("warp", "src"));
    }
}
