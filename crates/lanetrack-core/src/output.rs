//! Output files that only appear at their target path when they are complete.
//!
//! Everything is written to a hidden temporary file beside the target (same directory, so the
//! final rename is atomic) and renamed on success. If the run fails the temporary file is removed
//! and the target is untouched: nobody finds a half-written file that looks valid.
//!
//! The temporary name holds the writer's process id (`.NAME.partial-PID.EXT`), and the writer
//! holds an advisory lock (`flock`) on it while it lives; the kernel drops the lock when the
//! process ends, however it ends. So [`PendingFile::new`] for a target can tell, among the
//! temporaries beside it: an unlocked one was left by a process that was killed outright
//! (SIGKILL, power loss) and is removed; a locked one belongs to a process writing the same
//! target right now, and the new writer refuses rather than have the last one silently win.
//! A process that must exit at once (a second Ctrl-C) calls [`abandon_all`], which removes
//! every temporary it still has.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// Temporary files of this process not yet committed or removed (for [`abandon_all`]).
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> MutexGuard<'static, Vec<PathBuf>> {
    // A panic while holding the lock leaves a list that is still right.
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

/// Remove every temporary file this process is writing, and keep the registry locked so no new
/// one can start: for a process about to exit without unwinding (a second Ctrl-C). Returns how
/// many were removed. The guard must be held until the process exits.
pub fn abandon_all() -> (usize, MutexGuard<'static, Vec<PathBuf>>) {
    let mut files = live();
    let n = files
        .drain(..)
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count();
    (n, files)
}

/// Take the advisory lock on `file` without waiting: `Ok(false)` if another process holds it.
fn try_lock(file: &std::fs::File) -> std::io::Result<bool> {
    use std::os::fd::AsRawFd;
    // SAFETY: flock on a file descriptor we own; no memory is involved.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Ok(false)
    } else {
        Err(e)
    }
}

/// Look at the other `.STEM.partial-PID.EXT` files in `dir`: remove those nobody holds (left by
/// processes that are gone); return the PID of one that is held (being written right now).
/// Best effort: a file that cannot be opened or removed is left alone.
fn sweep_siblings(dir: &Path, stem: &str, ext: &str, ours: &Path) -> Option<u32> {
    let prefix = format!(".{stem}.partial-");
    let entries = std::fs::read_dir(dir).ok()?;
    let mut busy = None;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(&prefix))
            .and_then(|rest| rest.strip_suffix(ext))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let path = e.path();
        if path == ours {
            continue;
        }
        let Ok(file) = std::fs::OpenOptions::new().read(true).open(&path) else {
            continue;
        };
        match try_lock(&file) {
            Ok(true) => {
                let _ = std::fs::remove_file(&path);
            }
            Ok(false) => busy = Some(pid),
            Err(_) => {}
        }
    }
    busy
}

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
    /// Holds the advisory lock on `temp` (see the module doc) until the file is done.
    _lock: std::fs::File,
}

impl PendingFile {
    /// Reserve a temporary path beside `target`, keeping its extension so formats can be guessed
    /// from it. Checks that the directory exists and is writable by creating the file.
    ///
    /// # Errors
    /// The target is a directory, its directory does not exist or cannot be written, or
    /// another process is writing the same target right now.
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
        let err = |source| OutputError {
            path: target.to_path_buf(),
            source,
        };
        let mut files = live();
        let lock = std::fs::File::create(&temp).map_err(err)?;
        // Ours first, then the others': two writers starting together both see the other's
        // lock and both refuse, rather than both going on.
        let locked = try_lock(&lock);
        files.push(temp.clone());
        drop(files);
        let pending = PendingFile {
            target: target.to_path_buf(),
            temp,
            done: false,
            _lock: lock,
        };
        if !locked.map_err(err)? {
            return Err(err(std::io::Error::other("cannot lock its temporary file")));
        }
        if let Some(pid) = sweep_siblings(&dir, &stem, &ext, &pending.temp) {
            return Err(err(std::io::Error::other(format!(
                "another process (pid {pid}) is writing it right now; not overwriting its work"
            ))));
        }
        Ok(pending)
    }

    /// Write straight at `target` (emptied now) instead of a temporary: for a file that is valid
    /// wherever it is cut (a fragmented MP4 holds every fragment finished), so a run killed
    /// outright, or a power cut, leaves what it had written there. Dropped uncommitted (a failed
    /// run), it is removed, as a temporary is; [`commit`](Self::commit) leaves it in place.
    ///
    /// # Errors
    /// The target is a directory or cannot be created, or another process is writing it.
    pub fn in_place(target: &Path) -> Result<Self, OutputError> {
        let err = |source| OutputError {
            path: target.to_path_buf(),
            source,
        };
        if target.is_dir() {
            return Err(err(std::io::Error::other("is a directory")));
        }
        // Opened without truncating, so another writer's file is not emptied before its lock
        // is seen.
        let lock = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .open(target)
            .map_err(err)?;
        if !try_lock(&lock).map_err(err)? {
            return Err(err(std::io::Error::other(
                "another process is writing it right now; not overwriting its work",
            )));
        }
        lock.set_len(0).map_err(err)?;
        live().push(target.to_path_buf());
        Ok(PendingFile {
            target: target.to_path_buf(),
            temp: target.to_path_buf(),
            done: false,
            _lock: lock,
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
        // Written in place: already there.
        let in_place = self.temp == self.target;
        let renamed = if in_place {
            Ok(())
        } else {
            std::fs::rename(&self.temp, &self.target)
        };
        renamed.map_err(|e| OutputError {
            path: self.target.clone(),
            source: e,
        })?;
        self.done = true;
        forget(&self.temp);
        Ok(self.target.clone())
    }
}

/// Take `temp` off the list of live temporaries.
fn forget(temp: &Path) {
    let mut files = live();
    if let Some(i) = files.iter().position(|p| p == temp) {
        files.swap_remove(i);
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if !self.done {
            // Best effort: the file may never have been created or already be gone.
            let _ = std::fs::remove_file(&self.temp);
            forget(&self.temp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_place_file_is_at_its_target_while_written_and_removed_only_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.mp4");
        std::fs::write(&target, b"old").unwrap();
        let p = PendingFile::in_place(&target).unwrap();
        assert_eq!(p.temp_path(), target);
        assert_eq!(std::fs::read(&target).unwrap(), b"", "emptied at once");
        // A second writer of the same target refuses while the first holds it.
        let e = PendingFile::in_place(&target).err().unwrap().to_string();
        assert!(e.contains("another process"), "{e}");
        std::fs::write(&target, b"frames").unwrap();
        assert_eq!(p.commit().unwrap(), target);
        assert_eq!(std::fs::read(&target).unwrap(), b"frames");
        let failed = PendingFile::in_place(&target).unwrap();
        drop(failed);
        assert!(!target.exists());
    }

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
    fn leftovers_nobody_holds_are_removed_and_held_ones_refuse_the_target() {
        let dir = tempfile::tempdir().unwrap();
        let dead = dir.path().join(".out.partial-4999999.mp4");
        let other = dir.path().join(".other.partial-4999999.mp4");
        for p in [&dead, &other] {
            std::fs::write(p, b"left over").unwrap();
        }
        let target = dir.path().join("out.mp4");
        let p = PendingFile::new(&target).unwrap();
        assert!(!dead.exists(), "a temporary nobody holds is removed");
        assert!(
            other.exists(),
            "only the same target's temporaries are touched"
        );
        // A held temporary of the same target (another writer, here faked with a lock of our
        // own on a file named for another pid) makes a second writer refuse.
        let busy = dir.path().join(".out.partial-4999998.mp4");
        let f = std::fs::File::create(&busy).unwrap();
        assert!(try_lock(&f).unwrap());
        drop(p);
        let e = PendingFile::new(&target).unwrap_err().to_string();
        assert!(e.contains("out.mp4") && e.contains("pid 4999998"), "{e}");
        assert!(busy.exists());
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().collect();
        assert_eq!(left.len(), 2, "the refused writer left nothing: {left:?}");
        drop(f);
        PendingFile::new(&target).unwrap();
    }

    #[test]
    fn missing_directory_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        assert!(PendingFile::new(&dir.path().join("nope/out.mp4")).is_err());
    }
}
