//! A decoded picture held as FFmpeg returned it, read in place.

use ffmpeg::format::Pixel;
use ffmpeg_next as ffmpeg;

use crate::color::ColorInfo;
use crate::frame::Planes;

/// A decoded picture as FFmpeg returned it: reference-counted, rows padded to FFmpeg's strides,
/// always 8-bit 4:2:0 at the stream's size (the reader converts other formats). Stages read it
/// where it lies ([`Self::planes`]) instead of a packed copy (1.4 MB per 720p frame), and give
/// it back ([`Self::release`]) as soon as they are done, so FFmpeg's buffer pool stays small.
pub struct DecodedFrame {
    pub(super) frame: ffmpeg::frame::Video,
    pub(super) color: ColorInfo,
}

impl DecodedFrame {
    /// A frame with no picture yet, to decode into.
    pub fn new() -> Self {
        DecodedFrame {
            frame: ffmpeg::frame::Video::empty(),
            color: ColorInfo::default(),
        }
    }

    /// The picture, or `None` before a decode and after [`Self::release`].
    pub fn planes(&self) -> Option<Planes<'_>> {
        let f = &self.frame;
        if !matches!(f.format(), Pixel::YUV420P | Pixel::YUVJ420P) || f.planes() < 3 {
            return None;
        }
        let (w, h) = (f.width() as usize, f.height() as usize);
        // ffmpeg-next sizes `data(i)` as stride × plane height, which `Planes::new` checks
        // covers every row (and that no stride is narrower than its plane).
        Some(Planes::new(
            w,
            h,
            self.color,
            (f.data(0), f.stride(0)),
            (f.data(1), f.stride(1)),
            (f.data(2), f.stride(2)),
        ))
    }

    /// Drop the reference to the picture's buffer (back to FFmpeg's pool); the frame stays
    /// ready for the next decode.
    pub fn release(&mut self) {
        // A fresh AVFrame rather than `av_frame_unref` through the FFI: ffmpeg-next has no safe
        // unref, and the allocation of a few hundred bytes is nothing next to a frame's work.
        self.frame = ffmpeg::frame::Video::empty();
    }
}

impl Default for DecodedFrame {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for DecodedFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DecodedFrame")
            .field("format", &self.frame.format())
            .field("width", &self.frame.width())
            .field("height", &self.frame.height())
            .field("color", &self.color)
            .finish()
    }
}
