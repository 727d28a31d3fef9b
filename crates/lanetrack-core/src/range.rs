//! The one range check every config section uses (`[warp]` … `[tracker]`, `[departure]`,
//! `[hough]`), so a bad value always reads the same way, naming the section, the key, the value
//! and what is allowed: `[tracker] coast_timeout_s = -1 is out of range (expected 0 <= x <= 60)`.
//!
//! A leaf module: the sections depend on it, it depends on none of them, so `config` (which
//! gathers the sections) and the sections do not import each other.

use std::fmt;

/// One end of an allowed interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    Unbounded,
    Inclusive(f64),
    Exclusive(f64),
}

/// What a key accepts.
#[derive(Clone, Debug, PartialEq)]
pub enum Expected {
    /// `low <op> x <op> high`; `low_key`/`high_key` name another key the bound comes from
    /// (`canny_low (50) <= x <= 4080`).
    Interval {
        low: Bound,
        high: Bound,
        low_key: Option<&'static str>,
        high_key: Option<&'static str>,
    },
    /// One of a short list of values.
    OneOf(&'static [f64]),
    /// A rule that is not an interval (the order of a trapezoid's corners).
    Rule(&'static str),
}

impl Expected {
    /// `min <= x <= max`.
    pub const fn closed(min: f64, max: f64) -> Expected {
        Expected::between(Bound::Inclusive(min), Bound::Inclusive(max))
    }

    /// `min < x <= max`.
    pub const fn left_open(min: f64, max: f64) -> Expected {
        Expected::between(Bound::Exclusive(min), Bound::Inclusive(max))
    }

    /// `min < x < max`.
    pub const fn open(min: f64, max: f64) -> Expected {
        Expected::between(Bound::Exclusive(min), Bound::Exclusive(max))
    }

    /// `x >= min`.
    pub const fn at_least(min: f64) -> Expected {
        Expected::between(Bound::Inclusive(min), Bound::Unbounded)
    }

    /// `x > min` (and finite).
    pub const fn above(min: f64) -> Expected {
        Expected::between(Bound::Exclusive(min), Bound::Unbounded)
    }

    pub const fn between(low: Bound, high: Bound) -> Expected {
        Expected::Interval {
            low,
            high,
            low_key: None,
            high_key: None,
        }
    }

    /// The same interval, with its lower bound taken from key `key`.
    pub fn low_from(self, key: &'static str) -> Expected {
        match self {
            Expected::Interval { low, high, .. } => Expected::Interval {
                low,
                high,
                low_key: Some(key),
                high_key: None,
            },
            other => other,
        }
    }

    /// The same interval, with its upper bound taken from key `key`.
    pub fn high_from(self, key: &'static str) -> Expected {
        match self {
            Expected::Interval {
                low, high, low_key, ..
            } => Expected::Interval {
                low,
                high,
                low_key,
                high_key: Some(key),
            },
            other => other,
        }
    }

    /// Whether `value` is allowed; NaN and infinities never are, whatever the bounds.
    pub fn contains(&self, value: f64) -> bool {
        if !value.is_finite() {
            return false;
        }
        match self {
            Expected::Interval { low, high, .. } => {
                let above_low = match *low {
                    Bound::Unbounded => true,
                    Bound::Inclusive(b) => value >= b,
                    Bound::Exclusive(b) => value > b,
                };
                let below_high = match *high {
                    Bound::Unbounded => true,
                    Bound::Inclusive(b) => value <= b,
                    Bound::Exclusive(b) => value < b,
                };
                above_low && below_high
            }
            Expected::OneOf(values) => values.contains(&value),
            // A rule is checked by its caller, which reports it with `RangeError::rule`.
            Expected::Rule(_) => false,
        }
    }
}

impl fmt::Display for Expected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expected::Interval {
                low,
                high,
                low_key,
                high_key,
            } => {
                let end = |b: f64, key: Option<&str>| match key {
                    Some(k) => format!("{k} ({b})"),
                    None => b.to_string(),
                };
                match *low {
                    Bound::Unbounded => {}
                    Bound::Inclusive(b) => write!(f, "{} <= ", end(b, *low_key))?,
                    Bound::Exclusive(b) => write!(f, "{} < ", end(b, *low_key))?,
                }
                f.write_str("x")?;
                match *high {
                    Bound::Unbounded => {}
                    Bound::Inclusive(b) => write!(f, " <= {}", end(b, *high_key))?,
                    Bound::Exclusive(b) => write!(f, " < {}", end(b, *high_key))?,
                }
                if matches!((low, high), (Bound::Unbounded, Bound::Unbounded)) {
                    f.write_str(" finite")?;
                }
                Ok(())
            }
            Expected::OneOf(values) => {
                let names: Vec<String> = values.iter().map(f64::to_string).collect();
                match names.split_last() {
                    Some((last, [])) => f.write_str(last),
                    Some((last, rest)) => write!(f, "{} or {last}", rest.join(", ")),
                    None => f.write_str("nothing"),
                }
            }
            Expected::Rule(rule) => f.write_str(rule),
        }
    }
}

/// A config value outside what its key allows.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("[{section}] {key} = {value} is out of range (expected {expected})")]
pub struct RangeError {
    /// The TOML section, without brackets: `tracker`, `warp`, `hough`…
    pub section: &'static str,
    /// The key inside the section, with a sub-table or index where there is one
    /// (`process.slope_psd`, `src[2]`).
    pub key: &'static str,
    /// The value as read, written as TOML-ish text.
    pub value: String,
    /// Boxed so the error stays small: it travels inside every config and lane error.
    pub expected: Box<Expected>,
}

impl RangeError {
    /// A value that breaks a rule that is not a plain interval.
    pub fn rule(
        section: &'static str,
        key: &'static str,
        value: impl fmt::Debug,
        rule: &'static str,
    ) -> RangeError {
        RangeError {
            section,
            key,
            value: format!("{value:?}"),
            expected: Box::new(Expected::Rule(rule)),
        }
    }
}

/// The checks of one section, so each call names only the key.
#[derive(Clone, Copy, Debug)]
pub struct Section(pub &'static str);

impl Section {
    /// `Ok` when `value` is in `expected`.
    ///
    /// # Errors
    /// [`RangeError`] naming this section, `key`, `value` and `expected`.
    pub fn check(
        self,
        key: &'static str,
        value: impl Into<f64> + Copy,
        expected: Expected,
    ) -> Result<(), RangeError> {
        let v: f64 = value.into();
        if expected.contains(v) {
            Ok(())
        } else {
            Err(RangeError {
                section: self.0,
                key,
                value: v.to_string(),
                expected: Box::new(expected),
            })
        }
    }

    /// As [`check`](Self::check) for counts and sizes (exact as `f64` up to 2^53).
    ///
    /// # Errors
    /// As for [`check`](Self::check).
    pub fn check_count(
        self,
        key: &'static str,
        value: usize,
        expected: Expected,
    ) -> Result<(), RangeError> {
        self.check(key, value as f64, expected)
    }
}

/// A run's setting (a command-line flag, a builder call) outside what it allows, worded as
/// the config's errors are: `invalid --fov 10 (expected 20 <= x <= 170)`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid {name} {value} (expected {expected})")]
pub struct SettingError {
    /// The setting as the caller knows it (`--threads`, or `threads` for the library).
    pub name: String,
    pub value: String,
    pub expected: Box<Expected>,
}

/// `Ok` when setting `name`'s `value` is in `expected`.
///
/// # Errors
/// [`SettingError`] naming the setting, its value and what is allowed.
pub fn check_setting(
    name: impl Into<String>,
    value: impl Into<f64> + Copy,
    expected: Expected,
) -> Result<(), SettingError> {
    let v: f64 = value.into();
    if expected.contains(v) {
        Ok(())
    } else {
        Err(SettingError {
            name: name.into(),
            value: v.to_string(),
            expected: Box::new(expected),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setting_message_names_the_setting_value_and_range() {
        assert_eq!(
            check_setting("--fov", 90.0, Expected::closed(20.0, 170.0)),
            Ok(())
        );
        let e = check_setting("--fov", 10.0, Expected::closed(20.0, 170.0)).unwrap_err();
        assert_eq!(e.to_string(), "invalid --fov 10 (expected 20 <= x <= 170)");
        let nan = check_setting("--timeout", f64::NAN, Expected::left_open(0.0, 1.0));
        assert!(nan.is_err());
    }

    #[test]
    fn message_names_section_key_value_and_range() {
        let e = Section("tracker")
            .check("coast_timeout_s", -1.0, Expected::left_open(0.0, 10.0))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "[tracker] coast_timeout_s = -1 is out of range (expected 0 < x <= 10)"
        );
        let e = Section("hough")
            .check(
                "canny_high",
                10.0,
                Expected::closed(50.0, 4080.0).low_from("canny_low"),
            )
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "[hough] canny_high = 10 is out of range (expected canny_low (50) <= x <= 4080)"
        );
        let e = Section("hough")
            .check_count("downscale", 3, Expected::OneOf(&[1.0, 2.0, 4.0]))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "[hough] downscale = 3 is out of range (expected 1, 2 or 4)"
        );
        let e = Section("x")
            .check("y", 0.5, Expected::above(1.0))
            .unwrap_err();
        assert!(e.to_string().ends_with("(expected 1 < x)"), "{e}");
    }

    #[test]
    fn bounds_are_exact_and_non_finite_values_fail() {
        let s = Section("s");
        assert!(s.check("k", 0.0, Expected::closed(0.0, 1.0)).is_ok());
        assert!(s.check("k", 1.0, Expected::closed(0.0, 1.0)).is_ok());
        assert!(s.check("k", 0.0, Expected::left_open(0.0, 1.0)).is_err());
        assert!(s.check("k", 1.0, Expected::open(0.0, 1.0)).is_err());
        assert!(s.check("k", 1e300, Expected::at_least(0.0)).is_ok());
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = s.check("k", bad, Expected::at_least(0.0)).unwrap_err();
            assert_eq!(e.value, bad.to_string());
        }
    }
}
