//! What happens to each frame: the stateless per-frame work, the in-order work, and drawing.
//!
//! The pipeline only moves [`WorkItem`]s between threads; this module decides what is done to
//! them, so the lane stages plug in here without touching the threading.

use crate::color::Rgb;
use crate::frame::Yuv420;
use crate::overlay::{self, TextRenderer};
use crate::remap::Yuv420Remap;
use crate::report::FrameRecord;
use crate::video::{FrameTime, VideoInfo};

/// One frame and its scratch buffers, recycled from the encoder back to the decoder.
#[derive(Debug)]
pub struct WorkItem {
    pub index: u64,
    pub time: FrameTime,
    /// The picture: decoded into, undistorted in place (via `scratch`), drawn on, encoded.
    pub frame: Yuv420,
    scratch: Yuv420,
}

impl WorkItem {
    pub fn new(info: &VideoInfo) -> Self {
        WorkItem {
            index: 0,
            time: FrameTime { pts: 0, pts_s: 0.0 },
            frame: Yuv420::new(info.width, info.height, info.color),
            scratch: Yuv420::new(info.width, info.height, info.color),
        }
    }
}

/// The processing chosen for a run, built once before the first frame and shared read-only.
pub struct Processing {
    undistort: Option<Yuv420Remap>,
    text: TextRenderer,
    /// Draw the frame number and throughput (useful to see the pipeline work).
    pub show_stats: bool,
}

/// State carried from frame to frame by the in-order stage.
#[derive(Debug, Default)]
pub struct SequentialState {}

impl Processing {
    /// `undistort`: the remap table from the camera model, if one was given.
    pub fn new(undistort: Option<Yuv420Remap>, frame_height: usize) -> Self {
        // Text about 1/24 of the frame height: readable at 480p, not huge at 1080p.
        let px = (frame_height as f32 / 24.0).clamp(12.0, 64.0);
        Processing {
            undistort,
            text: TextRenderer::new(px),
            show_stats: true,
        }
    }

    pub(super) fn new_sequential_state(&self) -> SequentialState {
        SequentialState::default()
    }

    /// Stateless per-frame work (runs on any worker, in any order).
    pub fn prepare(&self, item: &mut WorkItem) {
        if let Some(map) = &self.undistort {
            map.apply(&item.frame, &mut item.scratch);
            std::mem::swap(&mut item.frame, &mut item.scratch);
        }
    }

    /// In-order work: sees frames strictly by index.
    pub fn sequential(&self, _state: &mut SequentialState, item: &mut WorkItem) -> FrameRecord {
        FrameRecord {
            frame: item.index,
            pts_s: item.time.pts_s,
        }
    }

    /// Draw the overlay onto the frame.
    pub fn render(&self, item: &mut WorkItem, record: &FrameRecord, fps: f64) {
        if !self.show_stats {
            return;
        }
        let frame = &mut item.frame;
        let line = self.text.line_height().ceil() as i64;
        let label = format!("frame {}   {:.1} fps", record.frame, fps);
        let w = self.text.width(&label).ceil() as i64;
        let dark = frame.color.yuv_from_rgb(Rgb(0, 0, 0));
        let white = frame.color.yuv_from_rgb(Rgb(255, 255, 255));
        let (x, y) = (line / 2, frame.height as i64 - line * 3 / 2);
        overlay::fill_rect(frame, x - 6, y - 4, w + 12, line + 8, dark, 140);
        self.text.draw(frame, x, y, &label, white);
    }
}
