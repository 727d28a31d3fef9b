//! No output of a run may be one of its inputs: a `--summary` naming the video, the camera or
//! the config turned it into JSON with exit 0. Checked once, before anything is opened, over
//! every output (video, report, plot, summary, saved view, batch summary) and every input
//! (videos, camera, config, manifest), by what the paths lead to rather than how they are
//! spelt: the same file reached through `./`, `..`, a symlink or a hard link is one file.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::cli::usage;

/// What a path leads to: its canonical form (the parent's, plus the name, for a file that does
/// not exist yet) and, for an existing file, its device and inode (which a hard link shares).
#[derive(Clone, Debug, PartialEq, Eq)]
struct FileId {
    canonical: Option<PathBuf>,
    inode: Option<(u64, u64)>,
}

fn file_id(p: &Path) -> Option<FileId> {
    use std::os::unix::fs::MetadataExt;
    let text = p.to_string_lossy();
    // Standard input and URLs are not files of this machine; nothing can be written over them.
    if text == "-" || text.contains("://") {
        return None;
    }
    let canonical = std::fs::canonicalize(p).ok().or_else(|| {
        let name = p.file_name()?;
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        Some(std::fs::canonicalize(dir).ok()?.join(name))
    });
    // `metadata` follows symlinks: an output path that is a link to the input is the input.
    let inode = std::fs::metadata(p).ok().map(|m| (m.dev(), m.ino()));
    Some(FileId { canonical, inode })
}

/// The inputs of a run, each with what it is (for the message), indexed by what it leads to.
pub(crate) struct Inputs {
    by_path: HashMap<PathBuf, (String, PathBuf)>,
    by_inode: HashMap<(u64, u64), (String, PathBuf)>,
}

impl Inputs {
    pub fn new() -> Self {
        Inputs {
            by_path: HashMap::new(),
            by_inode: HashMap::new(),
        }
    }

    /// Add `path`, an input of kind `what` ("input video", "--camera"…).
    pub fn add(&mut self, what: &str, path: &Path) {
        let Some(id) = file_id(path) else { return };
        let entry = (what.to_string(), path.to_path_buf());
        if let Some(c) = id.canonical {
            self.by_path.entry(c).or_insert_with(|| entry.clone());
        }
        if let Some(i) = id.inode {
            self.by_inode.entry(i).or_insert(entry);
        }
    }

    fn find(&self, out: &Path) -> Option<&(String, PathBuf)> {
        let id = file_id(out)?;
        id.inode
            .and_then(|i| self.by_inode.get(&i))
            .or_else(|| id.canonical.as_ref().and_then(|c| self.by_path.get(c)))
    }
}

/// Fail with a usage error (exit 2) naming both paths when any of `outputs` (each with its
/// flag) is one of `inputs`, or when two outputs are the same file.
///
/// # Errors
/// The usage error.
pub(crate) fn check(inputs: &Inputs, outputs: &[(&str, &Path)]) -> anyhow::Result<()> {
    let mut seen: HashMap<PathBuf, &str> = HashMap::new();
    for &(flag, out) in outputs {
        if let Some((what, input)) = inputs.find(out) {
            usage!(
                "{flag} {}: would overwrite the {what} {}; choose another path",
                out.display(),
                input.display()
            );
        }
        let Some(key) = file_id(out).and_then(|id| id.canonical) else {
            continue;
        };
        if let Some(other) = seen.insert(key, flag) {
            usage!(
                "{flag} {}: {other} writes the same file; give each output its own path",
                out.display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_and_spellings_of_an_input_are_the_input() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let input = d.join("in.mp4");
        std::fs::write(&input, b"video").unwrap();
        std::fs::hard_link(&input, d.join("hard.json")).unwrap();
        std::os::unix::fs::symlink(&input, d.join("soft.json")).unwrap();
        std::fs::create_dir(d.join("sub")).unwrap();
        let mut inputs = Inputs::new();
        inputs.add("input video", &input);
        for out in ["hard.json", "soft.json", "sub/../in.mp4", "./in.mp4"] {
            let out = d.join(out);
            let e = check(&inputs, &[("--summary", &out)])
                .unwrap_err()
                .to_string();
            assert!(e.contains("in.mp4") && e.contains("--summary"), "{e}");
        }
        let new = d.join("new.json");
        check(&inputs, &[("--summary", &new), ("-o", &d.join("o.mp4"))]).unwrap();
        let e = check(&inputs, &[("--summary", &new), ("--report", &new)]).unwrap_err();
        assert!(e.to_string().contains("same file"), "{e}");
    }
}
