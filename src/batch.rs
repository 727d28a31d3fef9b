//! Batch runs: which files a list of inputs stands for, what each one's outputs are called, and
//! the overall summary. Running them (threads, progress bars, signals) is the caller's job; each
//! file is one [`crate::Pipeline`].

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use serde::Serialize;

/// Extensions (compared without case) that make a file in an input directory a video to process.
pub const VIDEO_EXTENSIONS: &[&str] = &[
    "mp4", "m4v", "mov", "mkv", "webm", "avi", "mpg", "mpeg", "ts", "mts", "m2ts", "flv", "wmv",
    "3gp",
];

/// Suffix of lanetrack's own output videos: skipped when listing a directory, so a second batch
/// over a folder that holds the first one's outputs does not process them again.
pub const OUTPUT_SUFFIX: &str = ".lanes.mp4";

/// An input directory that cannot be listed.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot list directory: {source}", path.display())]
pub struct ListError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

/// What a list of command-line inputs stands for.
#[derive(Debug, Default, PartialEq)]
pub struct Inputs {
    /// Files to process, in order: plain files as given, then each directory's videos sorted by
    /// name, a file met twice (same canonical path) kept once.
    pub files: Vec<PathBuf>,
    /// Directories that held no video file (worth a warning).
    pub empty_dirs: Vec<PathBuf>,
    /// Files listed more than once, processed once.
    pub duplicates: Vec<PathBuf>,
}

/// The files `inputs` stand for: a directory means its video files (by [`VIDEO_EXTENSIONS`], not
/// recursive, hidden files and [`OUTPUT_SUFFIX`] outputs skipped); anything else is kept as given,
/// even if it does not exist, so it is reported with the other results instead of stopping the
/// batch.
///
/// # Errors
/// A directory cannot be listed.
pub fn expand_inputs(inputs: &[PathBuf]) -> Result<Inputs, ListError> {
    let mut out = Inputs::default();
    let mut seen = HashSet::new();
    let mut add = |out: &mut Inputs, p: PathBuf| {
        let key = std::fs::canonicalize(&p).unwrap_or_else(|_| p.clone());
        if seen.insert(key) {
            out.files.push(p);
        } else {
            out.duplicates.push(p);
        }
    };
    for input in inputs {
        if !input.is_dir() {
            add(&mut out, input.clone());
            continue;
        }
        let list_err = |source| ListError {
            path: input.clone(),
            source,
        };
        let mut found = Vec::new();
        for entry in std::fs::read_dir(input).map_err(list_err)? {
            let path = entry.map_err(list_err)?.path();
            if path.is_file() && is_video_name(&path) {
                found.push(path);
            }
        }
        found.sort();
        if found.is_empty() {
            out.empty_dirs.push(input.clone());
        }
        for p in found {
            add(&mut out, p);
        }
    }
    Ok(out)
}

/// Whether a directory entry (or an object key) names a video to process: a known extension,
/// not hidden, not one of our outputs.
pub fn is_video_name(path: &Path) -> bool {
    let Some(name) = path.file_name().map(|n| n.to_string_lossy()) else {
        return false;
    };
    if name.starts_with('.') || name.to_ascii_lowercase().ends_with(OUTPUT_SUFFIX) {
        return false;
    }
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.as_str()))
}

/// One distinct name per input, for its output files: the file stem, and for inputs whose stems
/// clash (`a/clip.mp4`, `b/clip.mov`) the first keeps it and the others get `clip-2`, `clip-3`…
/// (skipping any that is another input's stem), in input order.
pub fn unique_names(inputs: &[PathBuf]) -> Vec<String> {
    let stems: Vec<String> = inputs
        .iter()
        .map(|p| {
            p.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .filter(|s| !s.is_empty())
                .unwrap_or_else(|| "input".into())
        })
        .collect();
    let mut count: HashMap<&str, usize> = HashMap::new();
    for s in &stems {
        *count.entry(s).or_default() += 1;
    }
    // Every stem is taken up front, so a suffixed name never lands on another input's stem.
    let mut taken: HashSet<String> = stems.iter().cloned().collect();
    let mut first_seen = HashSet::new();
    stems
        .iter()
        .map(|s| {
            if count[s.as_str()] == 1 || first_seen.insert(s.clone()) {
                return s.clone();
            }
            let name = (2..)
                .map(|n| format!("{s}-{n}"))
                .find(|c| !taken.contains(c))
                .unwrap_or_default();
            taken.insert(name.clone());
            name
        })
        .collect()
}

/// How one file of a batch ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FileStatus {
    /// Processed to the end.
    Ok,
    /// Cut short or unreadable part-way: what could be read was processed and kept.
    Damaged,
    /// Could not be processed (not a video, corrupt, unreadable…); nothing was written for it.
    Failed,
    /// Stopped by a signal; its outputs hold the frames done.
    Interrupted,
    /// Never started because the batch was stopped first.
    NotStarted,
    /// Not run: `--skip-existing` found its completion marker (its summary) from an earlier run.
    Skipped,
}

/// One file's line in the batch summary.
#[derive(Clone, Debug, Serialize)]
pub struct FileEntry {
    pub input: String,
    /// The name its outputs are called by (the stem, made unique).
    pub name: String,
    pub status: FileStatus,
    pub frames: u64,
    pub wall_s: f64,
    pub fps: f64,
    pub output: Option<String>,
    pub report: Option<String>,
    pub summary: Option<String>,
    /// Why it failed (one line), for `failed`.
    pub error: Option<String>,
    pub input_damage: Vec<String>,
    /// What the user should know that did not stop it (a camera rescaled to the video).
    pub warnings: Vec<String>,
    /// For `skipped`: the marker found (`out/a.summary.json exists`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped_because: Option<String>,
}

impl FileEntry {
    /// An entry with nothing done yet.
    pub fn new(input: &Path, name: &str, status: FileStatus) -> Self {
        FileEntry {
            input: input.display().to_string(),
            name: name.to_string(),
            status,
            frames: 0,
            wall_s: 0.0,
            fps: 0.0,
            output: None,
            report: None,
            summary: None,
            error: None,
            input_damage: Vec::new(),
            warnings: Vec::new(),
            skipped_because: None,
        }
    }
}

/// Counts over the whole batch.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Totals {
    pub files: usize,
    pub ok: usize,
    pub damaged: usize,
    pub failed: usize,
    pub interrupted: usize,
    pub not_started: usize,
    pub skipped: usize,
    pub frames: u64,
    /// Wall-clock time of the whole batch (files overlap when run in parallel).
    pub wall_s: f64,
    /// `frames / wall_s`: the batch's throughput.
    pub fps: f64,
}

/// The overall summary of a batch (`batch.json`).
#[derive(Clone, Debug, Serialize)]
pub struct BatchSummary {
    pub files: Vec<FileEntry>,
    pub totals: Totals,
    /// Files processed at the same time, and worker threads each.
    pub jobs: usize,
    pub threads_per_file: usize,
    pub interrupted: bool,
    /// The share of a sharded run this batch was (`--shard`); absent for a whole batch.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardInfo>,
}

/// Which shard a batch ran, and how it was told.
#[derive(Clone, Debug, Serialize)]
pub struct ShardInfo {
    pub index: u32,
    pub count: u32,
    /// `explicit` (`--shard I/N`), `slurm`, `kubernetes` or `aws_batch`.
    pub source: crate::shard::ShardSource,
    /// How many inputs the whole batch has, of which this shard took `totals.files`.
    pub batch_files: usize,
    /// `position` (a manifest's line order) or `name` (the hash of each file name).
    pub assigned_by: &'static str,
}

impl BatchSummary {
    pub fn new(files: Vec<FileEntry>, wall_s: f64, jobs: usize, threads_per_file: usize) -> Self {
        let mut t = Totals {
            files: files.len(),
            wall_s,
            ..Totals::default()
        };
        for f in &files {
            t.frames += f.frames;
            match f.status {
                FileStatus::Ok => t.ok += 1,
                FileStatus::Damaged => t.damaged += 1,
                FileStatus::Failed => t.failed += 1,
                FileStatus::Interrupted => t.interrupted += 1,
                FileStatus::NotStarted => t.not_started += 1,
                FileStatus::Skipped => t.skipped += 1,
            }
        }
        t.fps = t.frames as f64 / wall_s.max(1e-9);
        let interrupted = t.interrupted + t.not_started > 0;
        BatchSummary {
            files,
            totals: t,
            jobs,
            threads_per_file,
            interrupted,
            shard: None,
        }
    }

    /// Record which shard this was.
    pub fn with_shard(mut self, shard: Option<ShardInfo>) -> Self {
        self.shard = shard;
        self
    }

    /// Every file processed to its end, or skipped as done by an earlier run.
    pub fn all_ok(&self) -> bool {
        self.totals.ok + self.totals.skipped == self.totals.files
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paths(v: &[&str]) -> Vec<PathBuf> {
        v.iter().map(PathBuf::from).collect()
    }

    #[test]
    fn unique_stems_are_kept() {
        assert_eq!(unique_names(&paths(&["a/x.mp4", "b/y.mov"])), ["x", "y"]);
    }

    #[test]
    fn clashing_stems_get_numbered_without_hitting_other_stems() {
        // The second "clip" cannot become "clip-2": that is the third input's own stem.
        let names = unique_names(&paths(&[
            "a/clip.mp4",
            "b/clip.mov",
            "clip-2.mp4",
            "c/clip.mp4",
        ]));
        assert_eq!(names, ["clip", "clip-3", "clip-2", "clip-4"]);
        let distinct: HashSet<_> = names.iter().collect();
        assert_eq!(distinct.len(), names.len());
    }

    #[test]
    fn directory_means_its_videos_sorted_without_hidden_files_or_our_outputs() {
        let dir = tempfile::tempdir().unwrap();
        for name in [
            "b.MP4",
            "a.mkv",
            "notes.txt",
            ".partial.mp4",
            "a.lanes.mp4",
            "c.webm",
        ] {
            std::fs::write(dir.path().join(name), b"x").unwrap();
        }
        std::fs::create_dir(dir.path().join("sub.mp4")).unwrap();
        let got = expand_inputs(&[dir.path().to_path_buf()]).unwrap();
        let names: Vec<_> = got
            .files
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.mkv", "b.MP4", "c.webm"]);
        assert!(got.empty_dirs.is_empty());
    }

    #[test]
    fn a_file_named_twice_is_processed_once_and_empty_dirs_are_noted() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("a.mp4");
        std::fs::write(&f, b"x").unwrap();
        let empty = dir.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        let got = expand_inputs(&[f.clone(), dir.path().to_path_buf(), empty.clone()]).unwrap();
        assert_eq!(got.files, std::slice::from_ref(&f));
        assert_eq!(got.duplicates, [f]);
        assert_eq!(got.empty_dirs, [empty]);
    }

    #[test]
    fn totals_count_each_status() {
        let mut ok = FileEntry::new(Path::new("a.mp4"), "a", FileStatus::Ok);
        ok.frames = 10;
        let bad = FileEntry::new(Path::new("b.mp4"), "b", FileStatus::Failed);
        let s = BatchSummary::new(vec![ok, bad], 2.0, 2, 1);
        assert_eq!((s.totals.ok, s.totals.failed, s.totals.frames), (1, 1, 10));
        assert_eq!(s.totals.fps, 5.0);
        assert!(!s.all_ok());
        assert!(!s.interrupted);
    }

    #[test]
    fn skipped_files_count_as_done() {
        let ok = FileEntry::new(Path::new("a.mp4"), "a", FileStatus::Ok);
        let skipped = FileEntry::new(Path::new("b.mp4"), "b", FileStatus::Skipped);
        let s = BatchSummary::new(vec![ok, skipped], 1.0, 1, 1);
        assert_eq!((s.totals.ok, s.totals.skipped), (1, 1));
        assert!(s.all_ok());
        let json = serde_json::to_value(&s).unwrap();
        assert_eq!(json["files"][1]["status"], "skipped");
        assert!(json.get("shard").is_none());
    }
}
