//! The input's streams as the reader sees them: which one is the video, how it is described in
//! messages, its colour and display matrix, and which streams the demuxer skips.

use ffmpeg::format::Pixel;
use ffmpeg::{ffi, media};
use ffmpeg_next as ffmpeg;

use crate::color::{ColorInfo, Matrix};

/// Demux only the streams `keep` says (the others are skipped without being read where the
/// container allows, and can neither stop nor slow the ones used).
pub(super) fn set_discard(
    input: &mut ffmpeg::format::context::Input,
    keep: impl Fn(usize) -> bool,
) {
    for i in 0..input.nb_streams() as usize {
        if let Some(mut s) = input.stream_mut(i) {
            let d = if keep(i) {
                ffi::AVDiscard::AVDISCARD_DEFAULT
            } else {
                ffi::AVDiscard::AVDISCARD_ALL
            };
            // SAFETY: the stream belongs to `input`, held mutably; `discard` is a plain field
            // the demuxer reads before each packet.
            unsafe { (*s.as_mut_ptr()).discard = d };
        }
    }
}

/// The stream's coded width and height as its parameters say (0 where unknown or not video).
pub(super) fn coded_size(s: &ffmpeg::format::stream::Stream) -> (usize, usize) {
    let par = s.parameters();
    // SAFETY: the parameters belong to the stream, valid while `s` is.
    let (w, h) = unsafe { ((*par.as_ptr()).width, (*par.as_ptr()).height) };
    (w.max(0) as usize, h.max(0) as usize)
}

/// "stream 1: h264 1280x720", "stream 2: audio aac".
pub(super) fn describe_stream(s: &ffmpeg::format::stream::Stream) -> String {
    let par = s.parameters();
    let codec = par.id().name();
    let (w, h) = coded_size(s);
    match par.medium() {
        media::Type::Video => format!("stream {}: {codec} {w}x{h}", s.index()),
        m => format!(
            "stream {}: {} {codec}",
            s.index(),
            format!("{m:?}").to_lowercase()
        ),
    }
}

pub(super) fn describe_streams(input: &ffmpeg::format::context::Input) -> String {
    let all: Vec<String> = input.streams().map(|s| describe_stream(&s)).collect();
    if all.is_empty() {
        "no streams".into()
    } else {
        all.join(", ")
    }
}

/// A cover picture stored as a video stream (MP4/MKV artwork), never the video.
pub(super) fn is_attached_picture(s: &ffmpeg::format::stream::Stream) -> bool {
    s.disposition()
        .contains(ffmpeg::format::stream::Disposition::ATTACHED_PIC)
}

/// The video stream to decode: `wanted` if it is one; else FFmpeg's best-stream pick
/// (`av_find_best_stream`: default disposition, then streams of several frames before a still,
/// then bitrate), so an unflagged one-frame cover track before the real video is not taken;
/// where that pick is a cover picture, the one with the most pixels (a dashcam's thumbnail
/// track may come first), ties going to the first.
pub(super) fn choose_video_stream(
    input: &ffmpeg::format::context::Input,
    wanted: Option<usize>,
) -> Option<usize> {
    let is_video = |s: &ffmpeg::format::stream::Stream| {
        s.parameters().medium() == media::Type::Video && !is_attached_picture(s)
    };
    if let Some(n) = wanted {
        return input.stream(n).filter(is_video).map(|s| s.index());
    }
    let pixels = |s: &ffmpeg::format::stream::Stream| {
        let (w, h) = coded_size(s);
        w * h
    };
    let best = input.streams().best(media::Type::Video).map(|s| s.index());
    let most = input.streams().filter(is_video).map(|s| pixels(&s)).max()?;
    let tied: Vec<usize> = input
        .streams()
        .filter(|s| is_video(s) && pixels(s) == most)
        .map(|s| s.index())
        .collect();
    match best {
        Some(b) if input.stream(b).is_some_and(|s| is_video(&s)) => Some(b),
        _ => tied.first().copied(),
    }
}

pub(super) fn color_info(
    fmt: Pixel,
    space: ffmpeg::color::Space,
    range: ffmpeg::color::Range,
) -> ColorInfo {
    use ffmpeg::color::{Range, Space};
    let matrix = match space {
        Space::BT709 => Matrix::Bt709,
        Space::BT2020NCL | Space::BT2020CL => Matrix::Bt2020,
        // Untagged and everything else: BT.601, as FFmpeg itself assumes.
        _ => Matrix::Bt601,
    };
    let jpeg_format = matches!(
        fmt,
        Pixel::YUVJ420P | Pixel::YUVJ422P | Pixel::YUVJ444P | Pixel::YUVJ440P
    );
    ColorInfo {
        matrix,
        full_range: jpeg_format || range == Range::JPEG,
    }
}

/// The stream's display matrix side data, if any (phone video's rotation lives there).
pub(super) fn display_matrix(stream: &ffmpeg::format::stream::Stream) -> Option<[i32; 9]> {
    // Read through the FFI: ffmpeg-next's side-data iterator panics on side-data kinds it does
    // not know, and all we need is one well-defined kind.
    // SAFETY: the stream pointer is valid for the life of `stream`; FFmpeg guarantees
    // `side_data` has `nb_side_data` entries and each entry's `data` has `size` bytes.
    unsafe {
        let st = stream.as_ptr();
        let n = (*st).nb_side_data.max(0) as usize;
        for i in 0..n {
            let sd = &*(*st).side_data.add(i);
            if sd.type_ == ffi::AVPacketSideDataType::AV_PKT_DATA_DISPLAYMATRIX && sd.size >= 36 {
                let bytes = std::slice::from_raw_parts(sd.data, 36);
                let mut m = [0i32; 9];
                for (k, v) in m.iter_mut().enumerate() {
                    *v = i32::from_ne_bytes([
                        bytes[4 * k],
                        bytes[4 * k + 1],
                        bytes[4 * k + 2],
                        bytes[4 * k + 3],
                    ]);
                }
                return Some(m);
            }
        }
    }
    None
}
