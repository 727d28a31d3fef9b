//! CULane's files: the list of pictures and each picture's `.lines.txt` labels.
//!
//! A list file has one picture per line, its path relative to the data set's root (CULane
//! writes it with a leading `/`); training lists add the segmentation label and four 0/1 flags
//! after it, which are ignored. A picture's labels are beside it, `00000.jpg` →
//! `00000.lines.txt`: one lane per line, `x1 y1 x2 y2 ...` in picture pixels.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use super::error::EvalError;

/// One lane: (x, y) points in picture pixels, in the order given.
pub type Polyline = Vec<(f64, f64)>;

/// The pictures of a list file, relative to the root (leading `/` removed), in order.
///
/// # Errors
/// [`EvalError::Read`] naming the file; [`EvalError::Label`] for a path that leaves the root;
/// [`EvalError::EmptyTruth`] for a list without pictures.
pub fn read_list(path: &Path) -> Result<Vec<String>, EvalError> {
    let read_err = |source| EvalError::Read {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(read_err)?;
    let mut out = Vec::new();
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(read_err)?;
        let Some(first) = line.split_whitespace().next() else {
            continue;
        };
        let rel = first.trim_start_matches('/');
        if rel.split('/').any(|c| c == "..") || rel.is_empty() {
            return Err(EvalError::Label {
                path: path.to_path_buf(),
                line: i + 1,
                reason: format!("picture path {first:?} is not inside the images directory"),
            });
        }
        out.push(rel.to_string());
    }
    if out.is_empty() {
        return Err(EvalError::EmptyTruth(path.to_path_buf()));
    }
    Ok(out)
}

/// Where a picture's labels are: beside it, its extension replaced by `lines.txt`.
pub fn lines_path(picture: &Path) -> PathBuf {
    picture.with_extension("lines.txt")
}

/// Read a `.lines.txt` file. A lane of fewer than two points is dropped (it draws nothing).
///
/// # Errors
/// [`EvalError::Read`] naming the file; [`EvalError::Label`] naming the file and line for a
/// value that is not a finite number or an odd count of values.
pub fn read_lines(path: &Path) -> Result<Vec<Polyline>, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|source| EvalError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut lanes = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let bad = |reason: String| EvalError::Label {
            path: path.to_path_buf(),
            line: i + 1,
            reason,
        };
        let mut values = Vec::new();
        for token in line.split_whitespace() {
            match token.parse::<f64>() {
                Ok(v) if v.is_finite() => values.push(v),
                _ => return Err(bad(format!("{token:?} is not a finite number"))),
            }
        }
        if values.len() % 2 != 0 {
            return Err(bad(format!("{} values (expected x y pairs)", values.len())));
        }
        let lane: Polyline = values.chunks_exact(2).map(|p| (p[0], p[1])).collect();
        if lane.len() >= 2 {
            lanes.push(lane);
        }
    }
    Ok(lanes)
}

/// Write lanes as a `.lines.txt` file (creating its directory).
///
/// # Errors
/// [`EvalError::Write`] naming the file.
pub fn write_lines(path: &Path, lanes: &[Polyline]) -> Result<(), EvalError> {
    let write_err = |source| EvalError::Write {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(write_err)?;
    }
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(write_err)?);
    for lane in lanes {
        let text: Vec<String> = lane.iter().map(|(x, y)| format!("{x:.2} {y:.0}")).collect();
        writeln!(out, "{}", text.join(" ")).map_err(write_err)?;
    }
    out.flush().map_err(write_err)
}

/// A line sampled at rows (TuSimple layout, negative where absent) as a polyline, from the
/// bottom row up as CULane's labels run.
pub fn polyline_from_rows(rows: &[u32], xs: &[f64]) -> Polyline {
    let mut pts: Polyline = rows
        .iter()
        .zip(xs)
        .filter(|(_, &x)| x >= 0.0)
        .map(|(&r, &x)| (x, f64::from(r)))
        .collect();
    pts.sort_by(|a, b| b.1.total_cmp(&a.1));
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_and_labels_read_as_culane_writes_them() {
        let dir = tempfile::tempdir().unwrap();
        let list = dir.path().join("test.txt");
        std::fs::write(
            &list,
            "/driver_1/a.MP4/00000.jpg\n\n/driver_1/a.MP4/00030.jpg /laneseg/x.png 1 1 0 0\n",
        )
        .unwrap();
        assert_eq!(
            read_list(&list).unwrap(),
            ["driver_1/a.MP4/00000.jpg", "driver_1/a.MP4/00030.jpg"]
        );
        assert_eq!(
            lines_path(Path::new("d/00000.jpg")),
            Path::new("d/00000.lines.txt")
        );
        let lines = dir.path().join("a.lines.txt");
        std::fs::write(&lines, "10.5 590 20 580 \n\n7 3\n").unwrap();
        assert_eq!(
            read_lines(&lines).unwrap(),
            vec![vec![(10.5, 590.0), (20.0, 580.0)]]
        );
    }

    #[test]
    fn bad_labels_name_the_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let lines = dir.path().join("a.lines.txt");
        std::fs::write(&lines, "1 2 3 4\n1 2 3\n").unwrap();
        let e = read_lines(&lines).unwrap_err().to_string();
        assert!(
            e.contains("a.lines.txt line 2") && e.contains("3 values"),
            "{e}"
        );
        std::fs::write(&lines, "1 2 x 4\n").unwrap();
        let e = read_lines(&lines).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("\"x\""), "{e}");
        let list = dir.path().join("list.txt");
        std::fs::write(&list, "/a.jpg\n/../b.jpg\n").unwrap();
        let e = read_list(&list).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
        std::fs::write(&list, "\n").unwrap();
        assert!(matches!(read_list(&list), Err(EvalError::EmptyTruth(_))));
    }

    #[test]
    fn rows_become_a_polyline_from_the_bottom() {
        let p = polyline_from_rows(&[100, 110, 120], &[5.0, -2.0, 7.0]);
        assert_eq!(p, vec![(7.0, 120.0), (5.0, 100.0)]);
    }
}
