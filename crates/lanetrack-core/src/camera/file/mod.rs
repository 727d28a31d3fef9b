//! Camera files: lanetrack's own versioned TOML, OpenCV FileStorage (YAML and XML) and ROS
//! `camera_info` YAML.
//!
//! XML is read with `roxmltree` into the same small tree the YAML files become. The YAML files
//! are read by a small hand-written parser of the subset those tools write (top-level
//! `key: value`, one level of nested mapping, flow sequences that may span lines). A general
//! YAML crate does not help: OpenCV's `%YAML:1.0` directive and its `!!opencv-matrix` local tag
//! are rejected or need pre-processing, and the subset is small enough to parse with exact line
//! numbers in errors.
//!
//! The YAML subset (`yaml`) and the XML (`xml`) become one tree, walked by `from_tree`, which
//! all formats share with its errors; the tests are in `tests`.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::error::CameraError;
use super::model::CameraModel;
use crate::output::PendingFile;
use node::Node;

/// The version of the TOML layout written by [`CameraFile::save`].
pub const CAMERA_FILE_VERSION: u32 = 1;

/// lanetrack's camera file: the model plus how it was obtained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraFile {
    pub version: u32,
    #[serde(flatten)]
    pub camera: CameraModel,
    /// RMS reprojection error of the calibration, pixels (OpenCV's definition).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_px: Option<f64>,
    /// Inner-corner count of the chessboard, columns x rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board_cols: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board_rows: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub square_mm: Option<f64>,
    /// File names of the calibration images that contributed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub images_used: Vec<String>,
}

impl CameraFile {
    /// A file holding just `camera` (no calibration provenance), at the current version.
    pub fn from_model(camera: CameraModel) -> Self {
        CameraFile {
            version: CAMERA_FILE_VERSION,
            camera,
            rms_px: None,
            board_cols: None,
            board_rows: None,
            square_mm: None,
            images_used: Vec::new(),
        }
    }

    /// Serialise to TOML text.
    pub fn to_toml(&self) -> String {
        // Serialising plain numbers, strings and a string array cannot fail.
        let body = toml::to_string(self).unwrap_or_default();
        format!("# lanetrack camera model (pinhole + Brown-Conrady, OpenCV convention)\n{body}")
    }

    /// Write atomically: to a temporary file beside `path`, then rename, so a failed or
    /// interrupted run never leaves a half-written camera file behind.
    ///
    /// # Errors
    /// [`CameraError::Write`] with the path.
    pub fn save(&self, path: &Path) -> Result<(), CameraError> {
        write_atomically(path, self.to_toml().as_bytes())
    }
}

/// Write `bytes` to `path` through a [`PendingFile`] (a hidden sibling, renamed into place), so
/// a failed write never leaves a half-written file at `path`. The data is synced before the
/// rename: a camera file is small, and one that survives a crash as empty would be worse than a
/// slower save.
///
/// # Errors
/// [`CameraError::Write`] naming `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), CameraError> {
    let err = |source| CameraError::Write {
        path: path.to_path_buf(),
        source,
    };
    let (pending, mut writer) = PendingFile::create_writer(path).map_err(|e| err(e.source))?;
    writer.write_all(bytes).map_err(err)?;
    let file = writer.into_inner().map_err(|e| err(e.into_error()))?;
    file.sync_all().map_err(err)?;
    drop(file);
    pending.commit().map_err(|e| err(e.source))?;
    Ok(())
}

impl CameraModel {
    /// Read a camera model from lanetrack TOML, OpenCV YAML/XML or ROS camera_info YAML,
    /// recognised by content (then extension), and validate it.
    ///
    /// # Errors
    /// A [`CameraError`] naming the file and, where there is one, the key at fault.
    pub fn load(path: &Path) -> Result<CameraModel, CameraError> {
        let text = std::fs::read_to_string(path).map_err(|source| CameraError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let camera = parse_camera_text(path, &text)?;
        camera.validate(&path.display().to_string())?;
        Ok(camera)
    }
}

/// Parse the text of a camera file (any supported format) without validating the numbers.
///
/// # Errors
/// A [`CameraError`] naming `path` and the problem.
pub fn parse_camera_text(path: &Path, text: &str) -> Result<CameraModel, CameraError> {
    let head = text.trim_start_matches('\u{feff}').trim_start();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if head.starts_with("<?xml") || head.starts_with("<opencv_storage") || ext == "xml" {
        let root = xml::parse(path, text)?;
        from_tree(path, &root)
    } else if head.starts_with("%YAML") || ext == "yaml" || ext == "yml" {
        let root = yaml::parse(path, text)?;
        from_tree(path, &root)
    } else if ext == "toml" || head.starts_with('#') || head.starts_with("version") {
        from_toml(path, text)
    } else {
        Err(CameraError::UnknownFormat {
            path: path.to_path_buf(),
        })
    }
}

fn from_toml(path: &Path, text: &str) -> Result<CameraModel, CameraError> {
    // Check the version first so a future layout gets "unsupported version", not a confusing
    // "missing field" from serde.
    let value: toml::Table = toml::from_str(text).map_err(|source| CameraError::Toml {
        path: path.to_path_buf(),
        source,
    })?;
    match value.get("version") {
        None => {
            return Err(CameraError::MissingKey {
                path: path.to_path_buf(),
                key: "version".into(),
            })
        }
        Some(toml::Value::Integer(v)) if *v == CAMERA_FILE_VERSION as i64 => {}
        Some(toml::Value::Integer(v)) => {
            return Err(CameraError::Version {
                path: path.to_path_buf(),
                version: (*v).clamp(0, u32::MAX as i64) as u32,
                expected: CAMERA_FILE_VERSION,
            })
        }
        Some(other) => {
            return Err(CameraError::BadValue {
                path: path.to_path_buf(),
                key: "version".into(),
                problem: format!("expected an integer, found {other}"),
            })
        }
    }
    check_toml_keys(path, &value)?;
    let file: CameraFile = toml::from_str(text).map_err(|source| CameraError::Toml {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(file.camera)
}

/// What each key of a lanetrack camera file holds.
#[derive(Clone, Copy)]
enum KeyKind {
    Number,
    Count,
    Names,
}

const TOML_KEYS: [(&str, KeyKind); 17] = [
    ("version", KeyKind::Count),
    ("fx", KeyKind::Number),
    ("fy", KeyKind::Number),
    ("cx", KeyKind::Number),
    ("cy", KeyKind::Number),
    ("k1", KeyKind::Number),
    ("k2", KeyKind::Number),
    ("p1", KeyKind::Number),
    ("p2", KeyKind::Number),
    ("k3", KeyKind::Number),
    ("image_width", KeyKind::Count),
    ("image_height", KeyKind::Count),
    ("rms_px", KeyKind::Number),
    ("board_cols", KeyKind::Count),
    ("board_rows", KeyKind::Count),
    ("square_mm", KeyKind::Number),
    ("images_used", KeyKind::Names),
];

/// Unknown keys and values of the wrong type, named. serde cannot: the model's keys are
/// flattened into the file's, and a flattened struct's errors point at line 1, column 1
/// without a key (and it accepts any key it does not know).
fn check_toml_keys(path: &Path, table: &toml::Table) -> Result<(), CameraError> {
    for (key, value) in table {
        let bad = |problem: String| CameraError::BadValue {
            path: path.to_path_buf(),
            key: key.clone(),
            problem,
        };
        let Some(&(_, kind)) = TOML_KEYS.iter().find(|(k, _)| k == key) else {
            let known: Vec<&str> = TOML_KEYS.iter().map(|(k, _)| *k).collect();
            return Err(bad(format!(
                "unknown key (expected one of: {})",
                known.join(", ")
            )));
        };
        let ok = match (kind, value) {
            (KeyKind::Number, toml::Value::Float(_) | toml::Value::Integer(_)) => true,
            (KeyKind::Count, toml::Value::Integer(v)) => u32::try_from(*v).is_ok(),
            (KeyKind::Names, toml::Value::Array(a)) => a.iter().all(toml::Value::is_str),
            _ => false,
        };
        if !ok {
            let expected = match kind {
                KeyKind::Number => "a number",
                KeyKind::Count => "a whole number from 0 to 4294967295",
                KeyKind::Names => "a list of file names",
            };
            return Err(bad(format!("expected {expected}, found {value}")));
        }
    }
    Ok(())
}

fn from_tree(path: &Path, root: &Node) -> Result<CameraModel, CameraError> {
    let missing = |key: &str| CameraError::MissingKey {
        path: path.to_path_buf(),
        key: key.to_string(),
    };
    let bad = |key: &str, problem: String| CameraError::BadValue {
        path: path.to_path_buf(),
        key: key.to_string(),
        problem,
    };
    let int = |key: &str| -> Result<u32, CameraError> {
        match root.get(key) {
            Some(Node::Scalar(s)) => s
                .trim()
                .parse::<u32>()
                .map_err(|_| bad(key, format!("expected a positive integer, found `{s}`"))),
            Some(_) => Err(bad(key, "expected a number".into())),
            None => Err(missing(key)),
        }
    };
    let image_width = int("image_width")?;
    let image_height = int("image_height")?;

    if let Some(model) = root.get("distortion_model") {
        let Node::Scalar(m) = model else {
            return Err(bad("distortion_model", "expected a name".into()));
        };
        let m = m.trim().trim_matches('"').trim_matches('\'');
        if m != "plumb_bob" && m != "rational_polynomial" {
            return Err(CameraError::UnsupportedModel {
                path: path.to_path_buf(),
                model: m.to_string(),
            });
        }
    }

    let k = matrix_data(path, root, "camera_matrix")?.ok_or_else(|| missing("camera_matrix"))?;
    if k.len() != 9 {
        return Err(bad(
            "camera_matrix",
            format!("expected 9 numbers (3x3), found {}", k.len()),
        ));
    }
    // OpenCV and ROS write K = [fx s cx; 0 fy cy; 0 0 1]. Skew is not in our model: refuse a
    // matrix that has it rather than silently dropping it.
    if k[1].abs() > 1e-6 * k[0].abs().max(1.0)
        || k[3] != 0.0
        || k[6] != 0.0
        || k[7] != 0.0
        || (k[8] - 1.0).abs() > 1e-9
    {
        return Err(bad(
            "camera_matrix",
            format!("expected [fx 0 cx; 0 fy cy; 0 0 1], found {k:?}"),
        ));
    }

    let (dkey, d) = match matrix_data(path, root, "distortion_coefficients")? {
        Some(d) => ("distortion_coefficients", d),
        None => match matrix_data(path, root, "dist_coeffs")? {
            Some(d) => ("dist_coeffs", d),
            None => return Err(missing("distortion_coefficients")),
        },
    };
    if !matches!(d.len(), 4 | 5 | 8 | 12 | 14) {
        return Err(bad(
            dkey,
            format!("expected 4, 5, 8, 12 or 14 coefficients, found {}", d.len()),
        ));
    }
    // Beyond k3, OpenCV's rational and thin-prism terms: acceptable only when all zero.
    if d.iter().skip(5).any(|&c| c != 0.0) {
        return Err(bad(
            dkey,
            "terms beyond k1 k2 p1 p2 k3 (rational/thin-prism/tilted model) are not supported"
                .into(),
        ));
    }
    Ok(CameraModel {
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
        k1: d[0],
        k2: d[1],
        p1: d[2],
        p2: d[3],
        k3: d.get(4).copied().unwrap_or(0.0),
        image_width,
        image_height,
    })
}

/// The `data` of a matrix node (`{rows, cols, data}`), checked against `rows * cols`.
fn matrix_data(path: &Path, root: &Node, key: &str) -> Result<Option<Vec<f64>>, CameraError> {
    let bad = |problem: String| CameraError::BadValue {
        path: path.to_path_buf(),
        key: key.to_string(),
        problem,
    };
    let Some(node) = root.get(key) else {
        return Ok(None);
    };
    let data = match node {
        Node::Map(_) => node.get("data").ok_or_else(|| CameraError::MissingKey {
            path: path.to_path_buf(),
            key: format!("{key}.data"),
        })?,
        // A bare list is accepted too (some hand-written files).
        other => other,
    };
    let words: Vec<&str> = match data {
        Node::Seq(items) => items.iter().map(|s| s.as_str()).collect(),
        Node::Scalar(s) => s
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|w| !w.is_empty())
            .collect(),
        Node::Map(_) => return Err(bad("`data` must be a list of numbers".into())),
    };
    let mut values = Vec::with_capacity(words.len());
    for w in words {
        let v = parse_number(w).ok_or_else(|| bad(format!("`{w}` is not a number")))?;
        values.push(v);
    }
    let dim = |k: &str| -> Result<Option<usize>, CameraError> {
        match node.get(k) {
            Some(Node::Scalar(s)) => s
                .trim()
                .parse()
                .map(Some)
                .map_err(|_| bad(format!("{k} `{s}` is not an integer"))),
            _ => Ok(None),
        }
    };
    if let (Some(r), Some(c)) = (dim("rows")?, dim("cols")?) {
        if r * c != values.len() {
            return Err(bad(format!(
                "rows x cols = {r}x{c} but data has {} numbers",
                values.len()
            )));
        }
    }
    Ok(Some(values))
}

/// A number as OpenCV writes it, including YAML's `.nan`/`.inf` (which `validate` then
/// rejects with the key's name, rather than the parser with a vaguer message).
fn parse_number(word: &str) -> Option<f64> {
    let w = word.trim();
    match w.to_ascii_lowercase().as_str() {
        ".nan" => Some(f64::NAN),
        ".inf" | "+.inf" => Some(f64::INFINITY),
        "-.inf" => Some(f64::NEG_INFINITY),
        _ => w.parse().ok(),
    }
}

mod node;
mod xml;
mod yaml;

#[cfg(test)]
mod tests;
