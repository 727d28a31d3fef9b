//! Making every decoded picture what the stages read: 8-bit 4:2:0 at the stream's size (other
//! formats and mid-stream size changes converted with swscale), turned upright as the stream's
//! display matrix asks.

use ffmpeg::format::Pixel;
use ffmpeg::software::scaling;
use ffmpeg_next as ffmpeg;

use super::reader::{Scaler, VideoReader};
use crate::video::decoded::DecodedFrame;
use crate::video::error::VideoError;
use crate::video::rotate::{rotate_plane, Rotation};

impl VideoReader {
    /// Leave `out` 4:2:0 at the stream's size: as decoded when it is (no copy), else converted
    /// (other pixel formats, mid-stream size changes) into a picture of its own.
    pub(super) fn conform(&mut self, out: &mut DecodedFrame) -> Result<(), VideoError> {
        out.color = self.info.color;
        self.conform_format(out)?;
        if self.rotation != Rotation::None {
            self.turn_upright(out);
        }
        Ok(())
    }

    /// Turn `out` (4:2:0 at the decoded size) by the stream's rotation, into a new picture.
    fn turn_upright(&mut self, out: &mut DecodedFrame) {
        let src = std::mem::replace(&mut out.frame, ffmpeg::frame::Video::empty());
        let (w, h) = (src.width() as usize, src.height() as usize);
        let (dw, dh) = self.rotation.size(w, h);
        let mut dst = ffmpeg::frame::Video::new(src.format(), dw as u32, dh as u32);
        for p in 0..3 {
            let (pw, ph) = (src.plane_width(p) as usize, src.plane_height(p) as usize);
            let (ss, ds) = (src.stride(p), dst.stride(p));
            rotate_plane(src.data(p), ss, pw, ph, dst.data_mut(p), ds, self.rotation);
        }
        dst.set_pts(src.pts());
        out.frame = dst;
    }

    /// Leave `out` 4:2:0 at the decoded size (before any rotation).
    fn conform_format(&mut self, out: &mut DecodedFrame) -> Result<(), VideoError> {
        let (w, h) = self.decoded_size;
        let raw = &out.frame;
        let fmt = raw.format();
        let same_size = raw.width() as usize == w && raw.height() as usize == h;
        if same_size && matches!(fmt, Pixel::YUV420P | Pixel::YUVJ420P) {
            return Ok(());
        }
        let target = if self.info.color.full_range {
            Pixel::YUVJ420P
        } else {
            Pixel::YUV420P
        };
        let key = (fmt, raw.width(), raw.height());
        if self.scaler.as_ref().is_none_or(|s| s.key != key) {
            let ctx = scaling::Context::get(
                fmt,
                key.1,
                key.2,
                target,
                w as u32,
                h as u32,
                scaling::Flags::BILINEAR,
            )
            .map_err(|e| VideoError::ffmpeg(&self.path, "set up pixel format conversion", e))?;
            self.scaler = Some(Scaler { ctx, key });
        }
        // The decoded picture is the source; `out` gets a new one, allocated by the scaler
        // (rare formats only: the common case above returns before this).
        let raw = std::mem::replace(&mut out.frame, ffmpeg::frame::Video::empty());
        if let Some(s) = self.scaler.as_mut() {
            s.ctx
                .run(&raw, &mut out.frame)
                .map_err(|e| VideoError::ffmpeg(&self.path, "convert pixel format", e))?;
        }
        Ok(())
    }
}
