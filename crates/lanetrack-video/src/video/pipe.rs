//! Pipes (standard input, a FIFO) handed to FFmpeg so that a stop or `--timeout` can end a wait
//! for data: FFmpeg reads them through its `pipe:N` protocol over a non-blocking descriptor. A
//! read with no data then gets `EAGAIN`, and FFmpeg waits in its own retry loop, which polls the
//! interrupt callback ([`ReadWatch`]) every millisecond. A blocking `read(2)` never returns while
//! the writer keeps the pipe open and sends nothing (`(cat s.ts; sleep 45) | lanetrack run -`),
//! and FFmpeg's own `open(2)` of a FIFO blocks until a writer comes (`mkfifo f; lanetrack run
//! f`); the callback is not asked during either, and a signal does not end them (the signal
//! handler restarts interrupted calls).

use std::fs::File;
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use super::error::VideoError;
use super::watch::ReadWatch;

/// How long one wait for a FIFO's first data lasts before the watch is asked again: a stop is
/// seen within this (far inside the 2 s the CLI promises), and the wake-ups cost nothing.
const FIFO_POLL_MS: i32 = 50;

/// A pipe FFmpeg reads as `pipe:N`.
#[derive(Debug)]
pub(super) enum Pipe {
    /// Standard input (descriptor 0), made non-blocking in place.
    Stdin,
    /// A FIFO opened here. FFmpeg's `pipe:` protocol does not own the descriptor it is given
    /// (FFmpeg 5.1 never closes it; later versions close a duplicate), so the reader keeps this
    /// until the input context is gone.
    Fifo(File),
}

impl Pipe {
    /// The name to hand FFmpeg.
    pub(super) fn ffmpeg_name(&self) -> PathBuf {
        let fd: RawFd = match self {
            Pipe::Stdin => 0,
            Pipe::Fifo(f) => f.as_raw_fd(),
        };
        PathBuf::from(format!("pipe:{fd}"))
    }

    /// Standard input as a pipe, non-blocking when it is a pipe or socket (a terminal or a file
    /// there is left alone: its flags are shared with the shell, and it cannot stall as a pipe
    /// does).
    pub(super) fn stdin() -> Pipe {
        // SAFETY: fstat and fcntl on file descriptor 0 with a stat buffer we own; nothing else
        // is touched, and an error leaves the descriptor as it was.
        unsafe {
            let mut st: libc::stat = std::mem::zeroed();
            if libc::fstat(0, &mut st) == 0 {
                let kind = st.st_mode & libc::S_IFMT;
                if kind == libc::S_IFIFO || kind == libc::S_IFSOCK {
                    let flags = libc::fcntl(0, libc::F_GETFL);
                    if flags >= 0 {
                        libc::fcntl(0, libc::F_SETFL, flags | libc::O_NONBLOCK);
                    }
                }
            }
        }
        Pipe::Stdin
    }

    /// `path` opened as a FIFO once its writer has sent something (or has come and gone), else
    /// `Ok(None)` when `path` is not a FIFO. Opened non-blocking, so the open itself never
    /// waits; the wait for a writer is ours, asking `watch` every [`FIFO_POLL_MS`], and the
    /// descriptor stays non-blocking for FFmpeg's reads. The caller marks the read under way on
    /// `watch`, so its timeout counts this wait.
    ///
    /// # Errors
    /// The FIFO cannot be opened or polled, or `watch` ended the wait (stopped, or no data within
    /// its timeout): [`VideoError::OpenStopped`], [`VideoError::OpenTimedOut`].
    pub(super) fn fifo(path: &Path, watch: &ReadWatch) -> Result<Option<Pipe>, VideoError> {
        let is_fifo = std::fs::metadata(path).is_ok_and(|m| m.file_type().is_fifo());
        if !is_fifo {
            return Ok(None);
        }
        let unreadable = |source| VideoError::Unreadable {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
            .map_err(unreadable)?;
        // Before any writer came, a read would say end of file (0 bytes) and FFmpeg would give
        // up on an empty input: wait for data first. On Linux a FIFO that never had a writer
        // since this open is not "hung up", so poll waits for the first data; once a writer
        // has come and gone it reports POLLHUP, and FFmpeg reads what was left, then the end.
        let mut ended = watch.callback();
        loop {
            if ended() {
                return Err(open_ended(path, watch));
            }
            let mut p = libc::pollfd {
                fd: file.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            };
            // SAFETY: one pollfd we own, for a descriptor `file` holds open.
            let n = unsafe { libc::poll(&mut p, 1, FIFO_POLL_MS) };
            if n > 0 {
                return Ok(Some(Pipe::Fifo(file)));
            }
            if n < 0 {
                let e = std::io::Error::last_os_error();
                // A signal (Ctrl-C) ends poll early whatever the handler's flags: ask again.
                if e.kind() != std::io::ErrorKind::Interrupted {
                    return Err(unreadable(e));
                }
            }
        }
    }
}

/// What an open ended by `watch` was: stopped, or waited longer than its timeout.
pub(super) fn open_ended(path: &Path, watch: &ReadWatch) -> VideoError {
    if watch.timed_out() {
        VideoError::OpenTimedOut {
            path: path.to_path_buf(),
            secs: watch.timeout().map_or(0.0, |t| t.as_secs_f64()),
        }
    } else {
        VideoError::OpenStopped {
            path: path.to_path_buf(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    fn mkfifo(path: &Path) {
        let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: mkfifo reads the NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    }

    #[test]
    fn a_fifo_nobody_writes_to_waits_until_stopped_or_timed_out() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("f");
        mkfifo(&f);
        let watch = ReadWatch::new(Some(Duration::from_millis(200)));
        watch.begin_read();
        let start = Instant::now();
        let e = Pipe::fifo(&f, &watch).unwrap_err();
        assert!(matches!(e, VideoError::OpenTimedOut { .. }), "{e}");
        assert!(start.elapsed() < Duration::from_secs(2));
        let watch = ReadWatch::default();
        let w = watch.clone();
        let stopper = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(100));
            w.stop();
        });
        let e = Pipe::fifo(&f, &watch).unwrap_err();
        assert!(matches!(e, VideoError::OpenStopped { .. }), "{e}");
        stopper.join().unwrap();
    }

    #[test]
    fn a_fifo_opens_once_its_writer_sends_and_a_file_is_no_fifo() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("f");
        mkfifo(&f);
        let g = f.clone();
        let writer = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(100));
            std::fs::write(g, b"data").unwrap();
        });
        let pipe = Pipe::fifo(&f, &ReadWatch::default()).unwrap().unwrap();
        assert!(pipe.ffmpeg_name().to_string_lossy().starts_with("pipe:"));
        writer.join().unwrap();
        let plain = dir.path().join("plain");
        std::fs::write(&plain, b"x").unwrap();
        assert!(Pipe::fifo(&plain, &ReadWatch::default()).unwrap().is_none());
    }
}
