//! What an input path names (a file, standard input, a URL) and whether a local one can be read,
//! checked before FFmpeg sees it.

use std::path::Path;

use super::error::VideoError;

/// What kind of input a path names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Source {
    /// `-`: standard input.
    Stdin,
    /// `scheme://...`: FFmpeg's own protocols (http, https, rtsp, ...).
    Url,
    /// A path: a file, a pipe or FIFO, a device.
    Local,
}

impl Source {
    pub(super) fn of(path: &Path) -> Source {
        let s = path.to_string_lossy();
        if s == "-" {
            return Source::Stdin;
        }
        // A URL scheme: letters, digits, `+ - .`, starting with a letter, before `://`.
        match s.split_once("://") {
            Some((scheme, _))
                if scheme.len() > 1
                    && scheme.starts_with(|c: char| c.is_ascii_alphabetic())
                    && scheme
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c)) =>
            {
                Source::Url
            }
            _ => Source::Local,
        }
    }
}

/// Check a local input before FFmpeg sees it (its errors say less); `Ok(true)` for a regular
/// file, which may be opened a second time (for its audio), `Ok(false)` for a pipe, FIFO or
/// device, which is read once, as it comes.
pub(super) fn check_readable_file(path: &Path) -> Result<bool, VideoError> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(VideoError::NotFound(path.to_path_buf()))
        }
        Err(e) => {
            return Err(VideoError::Unreadable {
                path: path.to_path_buf(),
                source: e,
            })
        }
    };
    if meta.is_dir() {
        return Err(VideoError::IsDirectory(path.to_path_buf()));
    }
    let unreadable = |source| VideoError::Unreadable {
        path: path.to_path_buf(),
        source,
    };
    if !meta.is_file() {
        // Opening a FIFO blocks until its writer comes, and closing it again could make the
        // writer fail: ask for permission instead. Its size says nothing (always 0).
        let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes())
            .map_err(|e| unreadable(std::io::Error::new(std::io::ErrorKind::InvalidInput, e)))?;
        // SAFETY: access(2) reads the NUL-terminated path and touches nothing else.
        if unsafe { libc::access(c.as_ptr(), libc::R_OK) } != 0 {
            return Err(unreadable(std::io::Error::last_os_error()));
        }
        return Ok(false);
    }
    if meta.len() == 0 {
        return Err(VideoError::Empty(path.to_path_buf()));
    }
    // Open it ourselves first: FFmpeg reports permission problems as a bare errno.
    std::fs::File::open(path).map_err(unreadable)?;
    Ok(true)
}

/// URL schemes that name a stored file, which can be read again from the start; every other
/// scheme FFmpeg knows (udp, rtp, rtsp, rtmp, srt, tcp…) is a live stream.
const STORED_SCHEMES: &[&str] = &["http", "https", "ftp", "sftp", "file", "s3"];

/// Whether a URL names a stored file (see [`STORED_SCHEMES`]).
pub(super) fn is_stored_url(path: &Path) -> bool {
    let s = path.to_string_lossy();
    s.split_once("://")
        .is_some_and(|(scheme, _)| STORED_SCHEMES.contains(&scheme.to_ascii_lowercase().as_str()))
}

/// FFmpeg's options for opening `path`: RTSP over TCP (FFmpeg tries UDP first, whose lost
/// packets tear a dashcam's frames on a busy network and which many cameras behind NAT never
/// deliver at all; `?rtsp_transport=` is not something FFmpeg reads from the URL, so this is the
/// default here), and for an RTSP URL ending in `?listen`, FFmpeg's listen mode: lanetrack is
/// the server a sender pushes the stream to (`ffmpeg ... -f rtsp rtsp://host:port/path`).
pub(super) fn input_options(path: &Path) -> ffmpeg_next::Dictionary<'static> {
    let mut options = ffmpeg_next::Dictionary::new();
    if is_rtsp(path) {
        options.set("rtsp_transport", "tcp");
        if rtsp_listen_split(path).is_some() {
            options.set("rtsp_flags", "listen");
        }
    }
    options
}

/// The URL FFmpeg opens for `path`: the path itself, but for an RTSP URL without the `?listen`
/// that only lanetrack reads (FFmpeg's listener would take it for part of the stream's path).
pub(super) fn ffmpeg_url(path: &Path) -> std::path::PathBuf {
    match rtsp_listen_split(path) {
        Some(url) => url.into(),
        None => path.to_path_buf(),
    }
}

fn is_rtsp(path: &Path) -> bool {
    let s = path.to_string_lossy();
    s.split_once("://")
        .is_some_and(|(scheme, _)| matches!(scheme.to_ascii_lowercase().as_str(), "rtsp" | "rtsps"))
}

/// An RTSP URL's other parameters with `listen` taken out, when `listen` is one of them.
fn rtsp_listen_split(path: &Path) -> Option<String> {
    if !is_rtsp(path) {
        return None;
    }
    let s = path.to_string_lossy();
    let (base, query) = s.split_once('?')?;
    let params: Vec<&str> = query.split('&').collect();
    let rest: Vec<&str> = params
        .iter()
        .copied()
        .filter(|p| *p != "listen" && *p != "listen=1")
        .collect();
    if rest.len() == params.len() {
        return None;
    }
    Some(if rest.is_empty() {
        base.to_string()
    } else {
        format!("{base}?{}", rest.join("&"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rtsp_goes_over_tcp_and_nothing_else_gets_options() {
        let opts = |p: &str| input_options(Path::new(p));
        assert_eq!(opts("rtsp://cam/live").get("rtsp_transport"), Some("tcp"));
        assert_eq!(opts("RTSPS://cam/live").get("rtsp_transport"), Some("tcp"));
        let listen = opts("rtsp://127.0.0.1:8554/live?listen");
        assert_eq!(listen.get("rtsp_flags"), Some("listen"));
        assert_eq!(listen.get("rtsp_transport"), Some("tcp"));
        let url = |p: &str| ffmpeg_url(Path::new(p)).to_string_lossy().into_owned();
        assert_eq!(
            url("rtsp://127.0.0.1:8554/live?listen"),
            "rtsp://127.0.0.1:8554/live"
        );
        assert_eq!(url("rtsp://h/live?a=1&listen&b=2"), "rtsp://h/live?a=1&b=2");
        assert_eq!(url("rtsp://h/live?listening"), "rtsp://h/live?listening");
        assert_eq!(url("udp://h:5000?listen"), "udp://h:5000?listen");
        assert_eq!(opts("rtsp://h/live?listening").get("rtsp_flags"), None);
        for p in [
            "udp://127.0.0.1:5000",
            "drive.mp4",
            "-",
            "http://x/rtsp://y",
        ] {
            assert_eq!(opts(p).iter().count(), 0, "{p}");
        }
    }
}
