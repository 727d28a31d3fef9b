//! Capture FFmpeg's own log lines instead of letting them spill onto the terminal.
//!
//! `ffmpeg::Error` alone says little ("Invalid data found when processing input"); the reason
//! ("moov atom not found") only goes to `av_log`. We install a callback that keeps the most recent
//! error-level lines so our typed errors can quote them, and prints nothing itself: the CLI decides
//! what the user sees.

use std::collections::VecDeque;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::sync::{Mutex, MutexGuard, Once};

use ffmpeg::ffi;
use ffmpeg_next as ffmpeg;

/// How many recent lines to keep: enough for the cause of one failure, bounded for long runs.
const KEPT_LINES: usize = 8;

static LINES: Mutex<VecDeque<String>> = Mutex::new(VecDeque::new());
static INIT: Once = Once::new();

/// Initialise FFmpeg once and install the log capture. Safe to call from any thread, repeatedly.
pub fn init() {
    INIT.call_once(|| {
        // ffmpeg::init only registers devices/formats on old FFmpeg; it cannot fail on 5.x, and a
        // failure would surface again as an error on the first open.
        let _ = ffmpeg::init();
        // SAFETY: `capture` matches the callback signature FFmpeg expects and never unwinds.
        unsafe {
            ffi::av_log_set_level(ffi::AV_LOG_ERROR);
            ffi::av_log_set_callback(Some(capture));
        }
    });
}

unsafe extern "C" fn capture(
    avcl: *mut c_void,
    level: c_int,
    fmt: *const c_char,
    vl: *mut ffi::__va_list_tag,
) {
    if level > ffi::av_log_get_level() {
        return;
    }
    let mut buf = [0 as c_char; 1024];
    let mut prefix: c_int = 1;
    // SAFETY: FFmpeg hands us a valid format and va_list; the buffer length is passed along.
    let n = unsafe {
        ffi::av_log_format_line2(
            avcl,
            level,
            fmt,
            vl,
            buf.as_mut_ptr(),
            buf.len() as c_int,
            &mut prefix,
        )
    };
    if n <= 0 {
        return;
    }
    // SAFETY: av_log_format_line2 always NUL-terminates within the buffer.
    let line = unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_string_lossy()
        .trim()
        .to_string();
    if line.is_empty() {
        return;
    }
    if let Ok(mut lines) = LINES.lock() {
        if lines.len() == KEPT_LINES {
            lines.pop_front();
        }
        lines.push_back(line);
    }
}

/// Held while an input is opened: the capture is process-wide, so two files opened at the same
/// time (a batch) would otherwise quote each other's reasons. Decoding does not take it; a line
/// logged by another file's decoder while one opens can still slip in, which is rare and harmless
/// beside a wrong "moov atom not found" on the wrong file.
static OPENING: Mutex<()> = Mutex::new(());

/// Take the opening lock (see [`OPENING`]); a poisoned lock is still a lock.
pub(crate) fn opening() -> MutexGuard<'static, ()> {
    OPENING.lock().unwrap_or_else(|p| p.into_inner())
}

/// Take (and forget) the lines logged since the last call, joined with "; ".
pub(super) fn take_recent() -> Option<String> {
    let mut lines = LINES.lock().ok()?;
    if lines.is_empty() {
        return None;
    }
    let joined = lines.drain(..).collect::<Vec<_>>().join("; ");
    Some(joined)
}

/// Forget anything logged so far (before starting an operation whose errors we want to quote).
pub(super) fn clear() {
    if let Ok(mut lines) = LINES.lock() {
        lines.clear();
    }
}
