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
//! Over 600 lines: a third is the tests, which read best beside the formats they cover; the
//! formats share one tree walk (`from_tree`) and its errors.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::error::CameraError;
use super::model::CameraModel;
use crate::output::PendingFile;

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

/// The common shape of OpenCV and ROS files after parsing.
#[derive(Clone, Debug, PartialEq)]
enum Node {
    /// A scalar, or the text of an XML element (whitespace-separated numbers for a matrix).
    Scalar(String),
    Seq(Vec<String>),
    Map(Vec<(String, Node)>),
}

impl Node {
    fn get(&self, key: &str) -> Option<&Node> {
        match self {
            Node::Map(entries) => entries.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }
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

mod yaml {
    //! The YAML subset OpenCV's FileStorage and ROS's camera_info writer produce.

    use super::{CameraError, Node};
    use std::path::Path;

    pub(super) fn parse(path: &Path, text: &str) -> Result<Node, CameraError> {
        let syntax = |line: usize, problem: String| CameraError::Syntax {
            path: path.to_path_buf(),
            line,
            problem,
        };
        // (line number, indent, content) of meaningful lines, with comments removed.
        let mut lines = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let no = i + 1;
            let l = strip_comment(raw);
            let trimmed = l.trim();
            if trimmed.is_empty()
                || trimmed.starts_with('%')
                || trimmed == "---"
                || trimmed == "..."
            {
                continue;
            }
            if l.contains('\t') {
                return Err(syntax(
                    no,
                    "tab characters are not allowed in YAML indentation".into(),
                ));
            }
            let indent = l.len() - l.trim_start().len();
            lines.push((no, indent, trimmed.to_string()));
        }
        let mut pos = 0;
        let root = parse_map(&lines, &mut pos, 0, &syntax)?;
        if pos < lines.len() {
            return Err(syntax(lines[pos].0, "unexpected indentation".into()));
        }
        Ok(root)
    }

    type Lines = [(usize, usize, String)];

    fn parse_map(
        lines: &Lines,
        pos: &mut usize,
        indent: usize,
        syntax: &dyn Fn(usize, String) -> CameraError,
    ) -> Result<Node, CameraError> {
        let mut entries = Vec::new();
        while *pos < lines.len() {
            let (no, ind, ref content) = lines[*pos];
            if ind < indent {
                break;
            }
            if ind > indent {
                return Err(syntax(no, "unexpected indentation".into()));
            }
            let Some((key, rest)) = content.split_once(':') else {
                return Err(syntax(
                    no,
                    format!("expected `key: value`, found `{content}`"),
                ));
            };
            let key = key.trim().trim_matches('"').to_string();
            let mut rest = rest.trim().to_string();
            *pos += 1;
            // A local tag such as OpenCV's `!!opencv-matrix` only says what the mapping is.
            if rest.starts_with("!!") {
                rest = rest
                    .split_once(char::is_whitespace)
                    .map(|(_, r)| r.trim().to_string())
                    .unwrap_or_default();
            }
            let value = if rest.is_empty() {
                match lines.get(*pos) {
                    Some(&(_, child, _)) if child > indent => parse_map(lines, pos, child, syntax)?,
                    _ => Node::Scalar(String::new()),
                }
            } else if rest.starts_with('[') {
                // Flow sequences (OpenCV wraps long `data:` lists over several lines).
                let mut flow = rest;
                while !flow.contains(']') {
                    let Some((_, _, next)) = lines.get(*pos) else {
                        return Err(syntax(no, format!("unterminated `[` in `{key}`")));
                    };
                    flow.push(' ');
                    flow.push_str(next);
                    *pos += 1;
                }
                let inner = flow.trim_start_matches('[');
                let (inner, after) = inner.split_once(']').unwrap_or((inner, ""));
                if !after.trim().is_empty() {
                    return Err(syntax(no, format!("text after `]` in `{key}`")));
                }
                Node::Seq(
                    inner
                        .split(',')
                        .map(|s| s.trim().to_string())
                        .filter(|s| !s.is_empty())
                        .collect(),
                )
            } else if rest.starts_with('{') {
                // ROS sometimes writes `{rows: 1, cols: 5, data: [...]}` on one line.
                return Err(syntax(
                    no,
                    format!("flow mappings are not supported in `{key}`"),
                ));
            } else {
                Node::Scalar(rest.trim_matches('"').trim_matches('\'').to_string())
            };
            entries.push((key, value));
        }
        Ok(Node::Map(entries))
    }

    fn strip_comment(line: &str) -> &str {
        // `#` starts a comment at line start or after whitespace (values here hold no `#`).
        let bytes = line.as_bytes();
        for i in 0..bytes.len() {
            if bytes[i] == b'#' && (i == 0 || bytes[i - 1].is_ascii_whitespace()) {
                return &line[..i];
            }
        }
        line
    }
}

mod xml {
    //! The XML OpenCV's FileStorage writes: `<opencv_storage>` holding elements whose content
    //! is text or child elements. Parsed by `roxmltree` (well-formedness, entities, comments,
    //! CDATA); attributes (`type_id`) are skipped. Syntax errors give roxmltree's message, which
    //! names the tags at fault, and its line.

    use super::{CameraError, Node};
    use std::path::Path;

    pub(super) fn parse(path: &Path, text: &str) -> Result<Node, CameraError> {
        let syntax = |line: u32, problem: String| CameraError::Syntax {
            path: path.to_path_buf(),
            line: line as usize,
            problem,
        };
        // A byte-order mark before the declaration is common in files saved on Windows.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let doc =
            roxmltree::Document::parse(text).map_err(|e| syntax(e.pos().row, e.to_string()))?;
        let root = doc.root_element();
        let name = root.tag_name().name();
        if name != "opencv_storage" {
            let line = doc.text_pos_at(root.range().start).row;
            return Err(syntax(
                line,
                format!("root element is <{name}>, expected <opencv_storage>"),
            ));
        }
        Ok(node_of(root))
    }

    /// An element with child elements is a map of them (in order, text between them ignored);
    /// any other is the scalar of its text, pieces joined by a space (so a comment inside a
    /// matrix's numbers does not glue two of them together).
    fn node_of(e: roxmltree::Node<'_, '_>) -> Node {
        let children: Vec<(String, Node)> = e
            .children()
            .filter(roxmltree::Node::is_element)
            .map(|c| (c.tag_name().name().to_string(), node_of(c)))
            .collect();
        if !children.is_empty() {
            return Node::Map(children);
        }
        let text: Vec<&str> = e.children().filter_map(|c| c.text()).collect();
        Node::Scalar(text.join(" ").trim().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OPENCV_YAML: &str = r#"%YAML:1.0
---
image_width: 1280
image_height: 720
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.1565e+03, 0., 6.713e+02, 0.,
       1.1513e+03, 3.892e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -2.47e-01, -2.5e-02, -7.0e-04, 1.0e-04,
       1.1e-02 ]
"#;

    const OPENCV_XML: &str = r#"<?xml version="1.0"?>
<opencv_storage>
<image_width>1280</image_width>
<image_height>720</image_height>
<!-- intrinsics -->
<camera_matrix type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    1.1565e+03 0. 6.713e+02 0. 1.1513e+03 3.892e+02 0. 0. 1.</data></camera_matrix>
<dist_coeffs type_id="opencv-matrix">
  <rows>5</rows>
  <cols>1</cols>
  <dt>d</dt>
  <data>
    -2.47e-01 -2.5e-02 -7.0e-04 1.0e-04 1.1e-02</data></dist_coeffs>
</opencv_storage>
"#;

    const ROS_YAML: &str = r#"image_width: 1280
image_height: 720
camera_name: dashcam  # a comment
camera_matrix:
  rows: 3
  cols: 3
  data: [1156.5, 0, 671.3, 0, 1151.3, 389.2, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.247, -0.025, -0.0007, 0.0001, 0.011]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
"#;

    fn check(c: CameraModel) {
        assert_eq!((c.image_width, c.image_height), (1280, 720));
        assert!((c.fx - 1156.5).abs() < 1e-9 && (c.fy - 1151.3).abs() < 1e-9);
        assert!((c.cx - 671.3).abs() < 1e-9 && (c.cy - 389.2).abs() < 1e-9);
        assert!((c.k1 + 0.247).abs() < 1e-12 && (c.k3 - 0.011).abs() < 1e-12);
        assert!((c.p1 + 0.0007).abs() < 1e-12 && (c.p2 - 0.0001).abs() < 1e-12);
    }

    #[test]
    fn reads_opencv_yaml() {
        check(parse_camera_text(Path::new("c.yaml"), OPENCV_YAML).unwrap());
    }

    #[test]
    fn reads_opencv_xml() {
        check(parse_camera_text(Path::new("c.xml"), OPENCV_XML).unwrap());
    }

    #[test]
    fn reads_ros_camera_info() {
        check(parse_camera_text(Path::new("c.yaml"), ROS_YAML).unwrap());
    }

    #[test]
    fn toml_round_trips() {
        let c = parse_camera_text(Path::new("c.yaml"), ROS_YAML).unwrap();
        let f = CameraFile {
            version: CAMERA_FILE_VERSION,
            camera: c,
            rms_px: Some(0.5),
            board_cols: Some(9),
            board_rows: Some(6),
            square_mm: Some(25.0),
            images_used: vec!["a.jpg".into()],
        };
        let text = f.to_toml();
        let back: CameraFile = toml::from_str(&text).unwrap();
        assert_eq!(back, f);
        check(parse_camera_text(Path::new("c.toml"), &text).unwrap());
    }

    #[test]
    fn missing_and_malformed_keys_are_named() {
        let no_dist = ROS_YAML.replace("distortion_coefficients:", "other:");
        let e = parse_camera_text(Path::new("c.yaml"), &no_dist)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.yaml") && e.contains("distortion_coefficients"),
            "{e}"
        );
        let short = OPENCV_YAML.replace("0., 0., 1. ]", "0., 0. ]");
        let e = parse_camera_text(Path::new("c.yaml"), &short)
            .unwrap_err()
            .to_string();
        assert!(e.contains("camera_matrix") && e.contains("3x3"), "{e}");
        let nan = ROS_YAML.replace("1156.5", "abc");
        let e = parse_camera_text(Path::new("c.yaml"), &nan)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`abc` is not a number"), "{e}");
        let model = ROS_YAML.replace("plumb_bob", "equidistant");
        let e = parse_camera_text(Path::new("c.yaml"), &model)
            .unwrap_err()
            .to_string();
        assert!(e.contains("equidistant"), "{e}");
        let xml = OPENCV_XML.replace("</camera_matrix>", "");
        let e = parse_camera_text(Path::new("c.xml"), &xml)
            .unwrap_err()
            .to_string();
        assert!(e.contains("c.xml") && e.contains("line"), "{e}");
        // The message names the element left open.
        assert!(e.contains("camera_matrix"), "{e}");
        let e = parse_camera_text(Path::new("c.xml"), "<?xml version=\"1.0\"?>\n<storage/>\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 2") && e.contains("<storage>") && e.contains("<opencv_storage>"),
            "{e}"
        );
        // Comments and entities are XML, not errors.
        let commented = OPENCV_XML.replace(
            "<image_width>",
            "<!-- from calibrateCamera &amp; co --><image_width>",
        );
        check(parse_camera_text(Path::new("c.xml"), &commented).unwrap());
        let e = parse_camera_text(Path::new("c.toml"), "version = 2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("version 2"), "{e}");
        let e = parse_camera_text(Path::new("c.toml"), "version = 1\nfx = 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("c.toml") && e.contains("missing field"), "{e}");
    }

    /// Issue 19: a type error named no key ("line 1, column 1") and unknown keys were accepted.
    #[test]
    fn toml_type_errors_and_unknown_keys_name_the_key() {
        let good =
            CameraFile::from_model(parse_camera_text(Path::new("c.yaml"), ROS_YAML).unwrap())
                .to_toml();
        let typed = good.replace("fx = 1156.5", "fx = \"1156.5\"");
        assert_ne!(typed, good, "test input");
        let e = parse_camera_text(Path::new("c.toml"), &typed)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.toml") && e.contains("`fx`") && e.contains("expected a number"),
            "{e}"
        );
        let e = parse_camera_text(Path::new("c.toml"), &format!("{good}foo_bar = 1\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`foo_bar`") && e.contains("unknown key"), "{e}");
        let e = parse_camera_text(
            Path::new("c.toml"),
            &good.replace("image_width = ", "image_width = -"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("`image_width`") && e.contains("whole number"),
            "{e}"
        );
    }

    #[test]
    fn write_atomically_leaves_only_the_target_and_nothing_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("cam.toml");
        write_atomically(&target, b"one").unwrap();
        write_atomically(&target, b"two").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["cam.toml"], "temporary files left behind");
        let missing = dir.path().join("no-such-dir").join("cam.toml");
        let e = write_atomically(&missing, b"x").unwrap_err();
        assert!(
            matches!(e, CameraError::Write { ref path, .. } if *path == missing),
            "{e}"
        );
        assert!(!missing.exists());
    }
}
