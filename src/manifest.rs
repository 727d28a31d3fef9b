//! `--inputs-from`: a frozen list of inputs, one path or URL a line.
//!
//! A manifest fixes both what a batch holds and each input's position, which is what a sharded
//! run's assignment is built on ([`crate::shard`]): every task reads the same file, so no task
//! depends on a live directory listing. Blank lines and lines starting with `#` are ignored and
//! take no position; surrounding white space is trimmed, CRLF line ends and a UTF-8 byte-order
//! mark (what Windows Notepad writes) are accepted. A relative path is relative to the
//! manifest's own folder ([`resolve()`](crate::manifest::resolve)), so a list kept beside its videos works from anywhere.

use std::path::{Path, PathBuf};

/// A manifest that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    #[error("{}: cannot read manifest: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{origin}: manifest is not UTF-8 text (line {line})")]
    NotText { origin: String, line: usize },
    #[error("{origin}: manifest names no input (only blank or # lines)")]
    Empty { origin: String },
}

/// The inputs a manifest's text names, in order. `origin` (its path or URL) is for errors.
///
/// # Errors
/// The text is not UTF-8, or names no input.
pub fn parse(bytes: &[u8], origin: &str) -> Result<Vec<String>, ManifestError> {
    let text = std::str::from_utf8(bytes).map_err(|e| ManifestError::NotText {
        origin: origin.to_string(),
        line: 1 + bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count(),
    })?;
    // A byte-order mark is not part of the first path.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let inputs: Vec<String> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(str::to_string)
        .collect();
    if inputs.is_empty() {
        return Err(ManifestError::Empty {
            origin: origin.to_string(),
        });
    }
    Ok(inputs)
}

/// Where a line of the manifest at `manifest` points: URLs and absolute paths as they are, a
/// relative path joined to the manifest's folder.
pub fn resolve(manifest: &Path, line: &str) -> PathBuf {
    let p = Path::new(line);
    if line.contains("://") || p.is_absolute() {
        return p.to_path_buf();
    }
    match manifest.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(p),
        _ => p.to_path_buf(),
    }
}

/// Read and [`parse`] a manifest file.
///
/// # Errors
/// The file cannot be read, is not UTF-8, or names no input.
pub fn read(path: &Path) -> Result<Vec<String>, ManifestError> {
    let bytes = std::fs::read(path).map_err(|source| ManifestError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&bytes, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_trimmed_comments_and_blanks_dropped() {
        let got = parse(
            b"# clips of 2026-12-01\n a.mp4 \n\n s3://bucket/b.mov\r\n#x.mp4\n",
            "m",
        )
        .unwrap();
        assert_eq!(got, ["a.mp4", "s3://bucket/b.mov"]);
    }

    #[test]
    fn bom_and_crlf_are_not_part_of_the_paths() {
        let got = parse(b"\xef\xbb\xbfone.mp4\r\ntwo.mp4\r\n", "m").unwrap();
        assert_eq!(got, ["one.mp4", "two.mp4"]);
    }

    #[test]
    fn relative_lines_are_relative_to_the_manifest() {
        let m = Path::new("/data/lists/day.txt");
        assert_eq!(resolve(m, "a.mp4"), Path::new("/data/lists/a.mp4"));
        assert_eq!(resolve(m, "../b.mp4"), Path::new("/data/lists/../b.mp4"));
        assert_eq!(resolve(m, "/abs/c.mp4"), Path::new("/abs/c.mp4"));
        assert_eq!(resolve(m, "s3://b/k.mp4"), Path::new("s3://b/k.mp4"));
        assert_eq!(resolve(Path::new("day.txt"), "a.mp4"), Path::new("a.mp4"));
    }

    #[test]
    fn empty_or_binary_manifests_are_refused() {
        assert!(matches!(
            parse(b"\n# nothing\n", "m"),
            Err(ManifestError::Empty { .. })
        ));
        match parse(b"a.mp4\nb\xff.mp4\n", "m.txt") {
            Err(e @ ManifestError::NotText { line: 2, .. }) => {
                assert!(e.to_string().contains("m.txt"), "{e}")
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            read(Path::new("/nonexistent/manifest.txt")),
            Err(ManifestError::Read { .. })
        ));
    }
}
