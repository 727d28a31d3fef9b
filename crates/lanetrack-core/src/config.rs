//! The one configuration file (`--config`): lane finding (`[warp]`, `[masks]`, `[search]`,
//! `[checks]`, `[draw]`), tracking (`[tracker]`), the lane departure warning (`[departure]`) and
//! the straight-lane detector (`[hough]`), every key optional with a documented default. Unknown
//! keys are errors that name the key, so a typo never silently does nothing.

use std::path::{Path, PathBuf};

use crate::departure::DepartureConfig;
use crate::hough::HoughConfig;
use crate::lane::LaneConfig;
use crate::range::RangeError;
use crate::track::TrackerConfig;

/// Every section of the file, for the message about one that is not: `[tracker]`,
/// `[departure]` and `[hough]` are read apart from the lane sections, whose own parser would list
/// only its five.
pub const SECTIONS: [&str; 8] = [
    "warp",
    "masks",
    "search",
    "checks",
    "draw",
    "tracker",
    "departure",
    "hough",
];

/// Everything `--config` can set.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Config {
    pub lane: LaneConfig,
    pub tracker: TrackerConfig,
    pub departure: DepartureConfig,
    pub hough: HoughConfig,
    /// The bird's-eye trapezoid (`[warp] src`) was given, in the file or by the caller: runs use
    /// it as it is. Without it `lanetrack run` estimates the view from the video itself
    /// (`crate::view`), with the rest of `[warp]` (sizes, lane width) as its starting point.
    pub warp_src_given: bool,
}

/// A config file that cannot be used; names the file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigFileError {
    #[error("{}: cannot read config: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    /// A value out of its range, in any section (the error names the section).
    #[error("{}: {source}", path.display())]
    OutOfRange { path: PathBuf, source: RangeError },
}

impl Config {
    /// This config as TOML (every key written out).
    pub fn to_toml(&self) -> String {
        #[derive(serde::Serialize)]
        struct All<'a> {
            #[serde(flatten)]
            lane: &'a LaneConfig,
            tracker: &'a TrackerConfig,
            departure: &'a DepartureConfig,
            hough: &'a HoughConfig,
        }
        toml::to_string(&All {
            lane: &self.lane,
            tracker: &self.tracker,
            departure: &self.departure,
            hough: &self.hough,
        })
        .unwrap_or_else(|e| format!("# cannot serialise the config: {e}\n"))
    }

    /// The defaults as a commented TOML file (`lanetrack config --print-default`).
    pub fn default_toml() -> String {
        let body = Config::default().to_toml();
        format!(
            "# lanetrack configuration: every key is optional; these are the defaults.\n\
             # Meanings and ranges: docs/config.md.\n\n{body}"
        )
    }

    /// Read and validate a TOML config file.
    ///
    /// # Errors
    /// The file cannot be read, is not TOML, has unknown keys or wrong types, or a value is out
    /// of its range; the error names the file and the key.
    pub fn load(path: &Path) -> Result<Config, ConfigFileError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigFileError::Read {
            path: path.to_path_buf(),
            source: e,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parse and validate config text; `path` is only used in error messages.
    ///
    /// # Errors
    /// As for [`load`](Self::load).
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Config, ConfigFileError> {
        let parse = |message: String| ConfigFileError::Parse {
            path: path.to_path_buf(),
            message,
        };
        let mut table: toml::Table = toml::from_str(text).map_err(|e| parse(e.to_string()))?;
        let warp_src_given = table
            .get("warp")
            .and_then(|w| w.as_table())
            .is_some_and(|w| w.contains_key("src"));
        if let Some(key) = table.keys().find(|k| !SECTIONS.contains(&k.as_str())) {
            let all: Vec<String> = SECTIONS.iter().map(|s| format!("[{s}]")).collect();
            return Err(parse(format!(
                "unknown section `{key}` (expected one of {})",
                all.join(", ")
            )));
        }
        let tracker: TrackerConfig = match table.remove("tracker") {
            Some(v) => v
                .try_into()
                .map_err(|e: toml::de::Error| parse(format!("[tracker]: {e}")))?,
            None => TrackerConfig::default(),
        };
        let departure: DepartureConfig = match table.remove("departure") {
            Some(v) => v
                .try_into()
                .map_err(|e: toml::de::Error| parse(format!("[departure]: {e}")))?,
            None => DepartureConfig::default(),
        };
        let hough: HoughConfig = match table.remove("hough") {
            Some(v) => v
                .try_into()
                .map_err(|e: toml::de::Error| parse(format!("[hough]: {e}")))?,
            None => HoughConfig::default(),
        };
        let lane: LaneConfig = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| parse(e.to_string()))?;
        let invalid = |source| ConfigFileError::OutOfRange {
            path: path.to_path_buf(),
            source,
        };
        lane.validate().map_err(invalid)?;
        tracker.validate().map_err(invalid)?;
        departure.validate().map_err(invalid)?;
        hough.validate().map_err(invalid)?;
        Ok(Config {
            lane,
            tracker,
            departure,
            hough,
            warp_src_given,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Config, ConfigFileError> {
        Config::from_toml_str(s, Path::new("my.toml"))
    }

    #[test]
    fn printed_defaults_parse_back_to_the_defaults() {
        // The printed file sets the trapezoid, so runs with it use that one.
        assert_eq!(
            parse(&Config::default_toml()).unwrap(),
            Config {
                warp_src_given: true,
                ..Config::default()
            }
        );
    }

    #[test]
    fn empty_file_is_the_defaults() {
        assert_eq!(parse("").unwrap(), Config::default());
    }

    #[test]
    fn sections_set_their_values() {
        let c = parse("[warp]\nlane_width_m = 3.5\n[tracker]\ncoast_timeout_s = 1.5\n").unwrap();
        assert_eq!(c.lane.warp.lane_width_m, 3.5);
        assert_eq!(c.tracker.coast_timeout_s, 1.5);
        let c = parse("[departure]\nwarn_tlc_s = 0.8\n").unwrap();
        assert_eq!(c.departure.warn_tlc_s, 0.8);
        assert_eq!(
            c.departure.clear_tlc_s,
            DepartureConfig::default().clear_tlc_s
        );
        let e = parse("[departure]\nwarn_tlc = 0.8\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("my.toml") && e.contains("warn_tlc"), "{e}");
        let e = parse("[departure]\nmin_hold_s = -1.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("my.toml") && e.contains("[departure] min_hold_s = -1"),
            "{e}"
        );
    }

    /// Issue 19: the unknown-section error listed 5 of the 8 sections.
    #[test]
    fn unknown_section_lists_every_section() {
        let e = parse("[wrap]\nlane_width_m = 3.5\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("my.toml") && e.contains("`wrap`"), "{e}");
        for s in SECTIONS {
            assert!(e.contains(&format!("[{s}]")), "{s} missing: {e}");
        }
        // The list is every section the defaults write, and nothing else.
        let defaults: toml::Table = toml::from_str(&Config::default().to_toml()).unwrap();
        let mut written: Vec<&str> = defaults.keys().map(String::as_str).collect();
        let mut listed = SECTIONS.to_vec();
        written.sort_unstable();
        listed.sort_unstable();
        assert_eq!(written, listed);
    }

    #[test]
    fn unknown_keys_wrong_types_and_ranges_are_named() {
        let e = parse("[warp]\nlane_widht_m = 3.5\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("my.toml") && e.contains("lane_widht_m"), "{e}");
        let e = parse("[tracker]\nbogus = 1\n").unwrap_err().to_string();
        assert!(e.contains("bogus"), "{e}");
        let e = parse("[tracker]\ncoast_timeout_s = \"long\"\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("coast_timeout_s") || e.contains("invalid type"),
            "{e}"
        );
        let e = parse("[tracker]\ngate_chi2 = -1.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("my.toml") && e.contains("gate_chi2"), "{e}");
        // Issue 19: this once read "tracker.invalid coast_timeout_s".
        let e = parse("[tracker]\ncoast_timeout_s = -1.0\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "my.toml: [tracker] coast_timeout_s = -1 is out of range (expected 0 <= x <= 60)"
        );
        let e = parse("[warp]\nwidth = 0\n").unwrap_err().to_string();
        assert!(e.contains("my.toml") && e.contains("width"), "{e}");
        let e = parse("[hough]\ndownscale = 3\n").unwrap_err().to_string();
        assert!(
            e.contains("my.toml") && e.contains("[hough] downscale = 3"),
            "{e}"
        );
        let e = parse("[hough]\ndetector = \"sobel\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("detector"), "{e}");
        let c = parse("[hough]\ndetector = \"hough\"\nturn_threshold = 0.1\n").unwrap();
        assert_eq!(c.hough.detector, crate::hough::DetectorKind::Hough);
        assert_eq!(c.hough.turn_threshold, 0.1);
        let e = parse("not toml = = 3").unwrap_err().to_string();
        assert!(e.contains("my.toml"), "{e}");
    }
}
