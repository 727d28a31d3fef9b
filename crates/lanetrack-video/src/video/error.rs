//! Everything that can go wrong reading or writing video: a leaf of its own, so that the reader,
//! the writer and their helpers return it without importing the module root that re-exports
//! them.

use std::path::{Path, PathBuf};

use ffmpeg_next as ffmpeg;

use super::log;

/// Everything that can go wrong reading or writing video. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("{}: no such file", .0.display())]
    NotFound(PathBuf),
    #[error("{}: is a directory, not a video file", .0.display())]
    IsDirectory(PathBuf),
    #[error("{}: file is empty", .0.display())]
    Empty(PathBuf),
    #[error("{}: cannot read: {source}", path.display())]
    Unreadable {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {action}: {source}{}", path.display(), detail_suffix(.detail))]
    Ffmpeg {
        path: PathBuf,
        action: &'static str,
        source: ffmpeg::Error,
        /// What FFmpeg logged about it, when it said anything.
        detail: Option<String>,
    },
    /// The input sent nothing for longer than the read timeout while it was being opened (a
    /// live stream whose sender is not running, a pipe nobody writes to).
    #[error("{}: no data came for {secs} s while opening it (--timeout); nothing was read", path.display())]
    OpenTimedOut { path: PathBuf, secs: f64 },
    /// The run was stopped (Ctrl-C) while the input was being opened.
    #[error("{}: stopped while opening it; nothing was read", path.display())]
    OpenStopped { path: PathBuf },
    /// The system would not start a thread to read the input with (out of threads or memory).
    #[error("{}: cannot start a thread to read it: {source}", path.display())]
    Thread {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: no video stream (found: {found})", path.display())]
    NoVideoStream { path: PathBuf, found: String },
    #[error("{}: stream {index} is not a video stream (the file has: {streams})", path.display())]
    NoSuchStream {
        path: PathBuf,
        index: usize,
        streams: String,
    },
    #[error("{}: unsupported video: {reason}", path.display())]
    Unsupported { path: PathBuf, reason: String },
    #[error("{}: cannot write output: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

fn detail_suffix(detail: &Option<String>) -> String {
    match detail {
        Some(d) => format!(" ({d})"),
        None => String::new(),
    }
}

impl VideoError {
    /// Wrap an FFmpeg error with what we were doing, quoting FFmpeg's own log if it said why.
    pub(crate) fn ffmpeg(path: &Path, action: &'static str, source: ffmpeg::Error) -> Self {
        VideoError::Ffmpeg {
            path: path.to_path_buf(),
            action,
            source,
            detail: log::take_recent(),
        }
    }
}
