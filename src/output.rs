//! Output files that only appear at their target path when they are complete.
//!
//! Everything is written to a hidden temporary file beside the target (same directory, so the
//! final rename is atomic) and renamed on success. If the run fails the temporary file is removed
//! and the target is untouched: nobody finds a half-written file that looks valid.

use std::path::{Path, PathBuf};

/// A file could not be created, written or moved into place.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot write: {source}", path.display())]
pub struct OutputError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

/// A file being written; see the module doc.
#[derive(Debug)]
pub struct PendingFile {
    target: PathBuf,
    temp: PathBuf,
    done: bool,
}

impl PendingFile {
    /// Reserve a temporary path beside `target`, keeping its extension so formats can be guessed
    /// from it. Checks that the directory exists and is writable by creating the file.
    ///
    /// # Errors
    /// The target is a directory, or its directory does not exist or cannot be written.
    pub fn new(target: &Path) -> Result<Self, OutputError> {
        if target.is_dir() {
            return Err(OutputError {
                path: target.to_path_buf(),
                source: std::io::Error::other("is a directory"),
            });
        }
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let (stem, ext) = match name.rsplit_once('.') {
            Some((s, e)) => (s.to_string(), format!(".{e}")),
            None => (name.clone(), String::new()),
        };
        let temp = dir.join(format!(".{stem}.partial-{}{ext}", std::process::id()));
        std::fs::File::create(&temp).map_err(|e| OutputError {
            path: target.to_path_buf(),
            source: e,
        })?;
        Ok(PendingFile {
            target: target.to_path_buf(),
            temp,
            done: false,
        })
    }

    /// Reserve the temporary file and open it for buffered writing.
    ///
    /// # Errors
    /// As for [`new`](Self::new).
    pub fn create_writer(
        target: &Path,
    ) -> Result<(Self, std::io::BufWriter<std::fs::File>), OutputError> {
        let p = Self::new(target)?;
        let f = std::fs::File::create(&p.temp).map_err(|e| OutputError {
            path: target.to_path_buf(),
            source: e,
        })?;
        Ok((p, std::io::BufWriter::new(f)))
    }

    /// Where to write now.
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// Where the file will appear.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Move the finished file into place.
    ///
    /// # Errors
    /// The rename fails (the temporary file is then removed).
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        std::fs::rename(&self.temp, &self.target).map_err(|e| OutputError {
            path: self.target.clone(),
            source: e,
        })?;
        self.done = true;
        Ok(self.target.clone())
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if !self.done {
            // Best effort: the file may never have been created or already be gone.
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropped_pending_file_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.mp4");
        let p = PendingFile::new(&target).unwrap();
        std::fs::write(p.temp_path(), b"partial").unwrap();
        drop(p);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn committed_file_appears_at_target() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.mp4");
        let p = PendingFile::new(&target).unwrap();
        assert!(p.temp_path().extension().is_some_and(|e| e == "mp4"));
        std::fs::write(p.temp_path(), b"done").unwrap();
        p.commit().unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"done");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn missing_directory_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        assert!(PendingFile::new(&dir.path().join("nope/out.mp4")).is_err());
    }
}
