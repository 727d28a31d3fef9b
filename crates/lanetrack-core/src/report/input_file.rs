//! The summary's `input_file`: which file a run read, by what it is rather than by its name, so
//! that `--skip-existing` can tell a finished file from a new one with an old name (dashcams
//! call every card's first clip `FILE0001.MP4`).

use std::path::Path;

use serde::{Deserialize, Serialize};

/// A local input as it was when the run opened it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputFile {
    /// The canonical path (symlinks and `..` resolved).
    pub path: String,
    pub bytes: u64,
    /// Modification time, nanoseconds since the Unix epoch.
    pub modified_ns: u64,
}

impl InputFile {
    /// `None` for what is not a regular file of this machine (standard input, a pipe, a URL).
    pub fn of(path: &Path) -> Option<InputFile> {
        let meta = std::fs::metadata(path).ok().filter(|m| m.is_file())?;
        let modified_ns = meta
            .modified()
            .ok()?
            .duration_since(std::time::UNIX_EPOCH)
            .ok()?
            .as_nanos() as u64;
        Some(InputFile {
            path: std::fs::canonicalize(path)
                .ok()?
                .to_string_lossy()
                .into_owned(),
            bytes: meta.len(),
            modified_ns,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_known_by_path_size_and_time() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.mp4");
        std::fs::write(&a, b"one").unwrap();
        let first = InputFile::of(&a).unwrap();
        assert_eq!(
            InputFile::of(&dir.path().join("./a.mp4")),
            Some(first.clone())
        );
        std::fs::write(&a, b"other").unwrap();
        assert_ne!(InputFile::of(&a), Some(first));
        assert_eq!(InputFile::of(dir.path()), None);
        assert_eq!(InputFile::of(Path::new("-")), None);
    }
}
