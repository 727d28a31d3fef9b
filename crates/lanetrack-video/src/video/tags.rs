//! What the output stream says about itself: its time base, frame rate, colour tags and display
//! matrix, chosen from the input's so a player shows the output as it showed the input.

use ffmpeg::{ffi, Dictionary, Rational};
use ffmpeg_next as ffmpeg;

use super::info::VideoInfo;

/// The input's own time base, so every frame keeps its input time exactly, unless it is coarser
/// than a frame (then several frames would share a tick): 1/frame rate.
pub(super) fn encoder_time_base(info: &VideoInfo, frame_rate: Rational) -> Rational {
    let tb = info.time_base;
    let usable = tb.numerator() > 0
        && tb.denominator() > 0
        && f64::from(tb) <= f64::from(frame_rate.invert()) * 1.000_001;
    if usable {
        tb.reduce()
    } else {
        frame_rate.invert()
    }
}

/// r_frame_rate when it is sane, else the average rate, else 25 fps.
pub(super) fn usable_frame_rate(info: &VideoInfo) -> Rational {
    let sane = |r: Rational| {
        r.numerator() > 0 && r.denominator() > 0 && (0.1..=1000.0).contains(&f64::from(r))
    };
    if sane(info.frame_rate) {
        info.frame_rate.reduce()
    } else if sane(info.avg_frame_rate) {
        info.avg_frame_rate.reduce()
    } else {
        Rational::new(25, 1)
    }
}

pub(super) fn color_tags(info: &VideoInfo) -> (ffmpeg::color::Space, ffmpeg::color::Range) {
    use crate::color::Matrix;
    use ffmpeg::color::{Range, Space};
    let space = match info.color.matrix {
        Matrix::Bt601 => Space::BT470BG,
        Matrix::Bt709 => Space::BT709,
        Matrix::Bt2020 => Space::BT2020NCL,
    };
    let range = if info.color.full_range {
        Range::JPEG
    } else {
        Range::MPEG
    };
    (space, range)
}

/// Put the display matrix `m` on the output stream, so a player turns the picture as it did the input.
pub(super) fn set_display_matrix(ost: &mut ffmpeg::format::stream::StreamMut, m: &[i32; 9]) {
    // SAFETY: av_stream_new_side_data returns a buffer of the requested size owned by the stream
    // (or null on allocation failure, in which case rotation is simply not kept).
    unsafe {
        let p = ffi::av_stream_new_side_data(
            ost.as_mut_ptr(),
            ffi::AVPacketSideDataType::AV_PKT_DATA_DISPLAYMATRIX,
            36,
        );
        if !p.is_null() {
            let bytes: Vec<u8> = m.iter().flat_map(|v| v.to_ne_bytes()).collect();
            std::ptr::copy_nonoverlapping(bytes.as_ptr(), p, 36);
        }
    }
}

/// Container tags carried to the output: the recording time, which dashcam users sort and
/// search by, where it was recorded, and the first frame's timecode (some formats keep it here).
const CONTAINER_TAGS: &[&str] = &["creation_time", "location", "location-eng", "timecode"];
/// Stream tags carried to the output stream made from each input stream. `timecode` on the
/// video stream is what the MP4 and MOV muxers write as a timecode track; it is the first
/// frame's, and the output starts at the first frame.
const STREAM_TAGS: &[&str] = &["language", "creation_time", "timecode"];

/// Copy the input's [`CONTAINER_TAGS`] to `octx`, and each `(input, output)` stream pair's
/// [`STREAM_TAGS`] (before the header is written, which is when the muxer reads them).
pub(super) fn carry_metadata(
    octx: &mut ffmpeg::format::context::Output,
    input: &ffmpeg::format::context::Input,
    streams: &[(usize, usize)],
) {
    let pick = |from: ffmpeg::DictionaryRef<'_>, keys: &[&str]| {
        let mut d = Dictionary::new();
        for &k in keys {
            if let Some(v) = from.get(k) {
                d.set(k, v);
            }
        }
        d
    };
    octx.set_metadata(pick(input.metadata(), CONTAINER_TAGS));
    for &(i, o) in streams {
        let Some(ist) = input.stream(i) else { continue };
        let tags = pick(ist.metadata(), STREAM_TAGS);
        if let Some(mut ost) = octx.stream_mut(o) {
            ost.set_metadata(tags);
        }
    }
}

/// Copy the input's chapters (with their titles) to `octx`, `shift_s` seconds earlier: the
/// output's time zero is the input's first frame. A chapter that ends before it is dropped, one
/// that straddles it starts at zero. A chapter the muxer will not take is left out: chapters
/// are worth keeping, not worth failing a run over.
pub(super) fn carry_chapters(
    octx: &mut ffmpeg::format::context::Output,
    input: &ffmpeg::format::context::Input,
    shift_s: f64,
) {
    for ch in input.chapters() {
        let tb = ch.time_base();
        if tb.numerator() <= 0 || tb.denominator() <= 0 {
            continue;
        }
        let shift = (shift_s / f64::from(tb)).round() as i64;
        let (start, end) = ((ch.start() - shift).max(0), ch.end() - shift);
        if end <= start {
            continue;
        }
        let title = ch.metadata().get("title").unwrap_or_default().to_string();
        let _ = octx.add_chapter(ch.id(), tb, start, end, title);
    }
}
