//! The straight-lane detector (`--detector hough`) in the pipeline:
//! - `prepare` (any worker): Canny + Hough + the two lines on the luma of the undistorted frame
//!   when a camera is given (the picture drawn on in the undistorted view; a luma of its own in
//!   the original view), else of the frame as decoded, stateless.
//! - `sequential` (in order): the two-line Kalman tracker, the turn hint and the report record.
//! - `render`: the two lines and the hint as text; on the decoded picture of a camera with a
//!   lens model the lines are carried through it (they bend as the road's paint does there).
//!
//! Lines are straight in the picture the detector saw; the report's TuSimple points are in the
//! decoded picture, so with a camera each line is carried through the lens model (where it bends
//! slightly) and sampled per row.

use crate::camera::CameraModel;
use crate::color::Rgb;
use crate::config::Config;
use crate::frame::Yuv420;
use crate::hough::{
    HoughBuffers, HoughDetector, HoughMeasurement, Line, LinesOutput, LinesTracker, Turn, Verdict,
};
use crate::lane::geometry::ViewScale;
use crate::lane::{birdseye_view, BirdsEyeWarp, LaneError, Target};
use crate::overlay::{self, Hud, NO_LANE};
use crate::report::{h_samples, FrameRecord};
use crate::track::{PerSide, TrackStatus};

use super::error::DetectorError;

/// The straight-lane machinery of one video.
pub struct Hough {
    detector: HoughDetector,
    /// The lens model at the frame's size, when frames are undistorted before detection.
    camera: Option<CameraModel>,
    /// The bird's-eye calibration (a ground-plane homography): lines → metres for the offset.
    pub(super) warp: BirdsEyeWarp,
    scale: ViewScale,
    h_samples: Vec<u32>,
    /// `[draw]`: the two lines' colours and opacity (1/256ths).
    /// Each line's colour.
    line_rgb: PerSide<Rgb>,
    line_alpha: u32,
}

/// A work item's buffers, and the measurement the worker made in them.
#[derive(Debug, Default)]
pub struct Scratch {
    buffers: HoughBuffers,
    meas: HoughMeasurement,
}

/// What the in-order stage hands to the renderer.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    lines: Option<LinesOutput>,
    turn: Option<Turn>,
    offset_m: Option<f64>,
}

impl Hough {
    /// `Ok(None)`: frames too small for the bird's-eye calibration that gives the metres.
    pub fn new(
        width: usize,
        height: usize,
        camera: Option<&CameraModel>,
        config: &Config,
    ) -> Result<Option<Self>, DetectorError> {
        let (warp, scale) = match birdseye_view(&config.lane, width, height, camera) {
            Ok(v) => v,
            Err(LaneError::FrameSize { .. }) => return Ok(None),
            Err(e) => return Err(e.into()),
        };
        let d = &config.lane.draw;
        let rgb = |v: [u8; 3]| Rgb(v[0], v[1], v[2]);
        Ok(Some(Hough {
            detector: HoughDetector::new(&config.hough, width, height)?,
            camera: warp.camera,
            warp,
            scale,
            h_samples: h_samples(height as u32),
            line_rgb: PerSide::new(rgb(d.left_rgb), rgb(d.right_rgb)),
            line_alpha: (d.line_alpha * 256.0).round() as u32,
        }))
    }

    /// Stateless: the lines of `luma` (packed rows of the frame's width, undistorted when a
    /// camera is given: lines are straight there).
    pub(super) fn prepare(&self, luma: &[u8], scratch: &mut Scratch) {
        scratch.meas = self.detector.detect(luma, &mut scratch.buffers);
    }

    pub(super) fn new_state(&self) -> LinesTracker {
        let c = &self.detector.config;
        LinesTracker::new(
            self.detector.roi_rows().1,
            self.detector.height,
            c.gate_chi2,
            c.coast_timeout_s,
        )
    }

    /// In-order work: track, fill the record.
    pub(super) fn sequential(
        &self,
        tracker: &mut LinesTracker,
        scratch: &Scratch,
        record: &mut FrameRecord,
    ) -> Frame {
        let meas = &scratch.meas;
        let out = tracker.step(
            record.pts_s,
            [meas.lines.left, meas.lines.right],
            meas.detected,
        );
        record.detected = meas.detected;
        record.rejection = meas.rejection.map(|r| r.to_string());
        let kept = |side| {
            meas.lines
                .segments
                .iter()
                .filter(|(_, v)| *v == Verdict::Kept(side))
                .map(|(s, _)| s.length().round() as usize)
                .sum()
        };
        record.left_pixels = kept(crate::track::Side::Left);
        record.right_pixels = kept(crate::track::Side::Right);
        if let (true, Some(l), Some(r)) = (meas.detected, meas.lines.left, meas.lines.right) {
            record.measured_offset_m = self.offset_and_width(&l, &r).map(|o| o.0);
        }
        record.status = Some(out.status);
        record.confidence = out.confidence;
        record.measurement_accepted = out.accepted;
        record.innovation = out.innovation;
        let mut frame = Frame {
            lines: Some(out),
            ..Frame::default()
        };
        if out.status == TrackStatus::Lost {
            return frame;
        }
        record.left_fit = out.left.map(|l| l.as_fit());
        record.right_fit = out.right.map(|l| l.as_fit());
        let (Some(l), Some(r)) = (out.left, out.right) else {
            return frame;
        };
        if let Some((offset, width)) = self.offset_and_width(&l, &r) {
            record.offset_m = Some(offset);
            record.lane_width_m = Some(width);
            frame.offset_m = Some(offset);
        }
        if let Some(vp) = self.detector.vanishing_point(&l, &r) {
            let turn = self.detector.turn(vp);
            let (x, y) = self.to_decoded(vp.0, vp.1);
            record.vanishing_point = Some([round2(x), round2(y)]);
            record.turn = Some(turn);
            frame.turn = Some(turn);
            let top = self.top_row(vp.1);
            record.h_samples = self.h_samples.clone();
            record.lanes = [l, r]
                .iter()
                .map(|line| self.line_at_rows(line, top))
                .collect();
        }
        frame
    }

    /// The tracked lines and the hint, onto `frame`, which holds the picture `onto` names.
    pub(super) fn render(&self, frame: &mut Yuv420, onto: Target, f: &Frame, hud: &Hud) {
        let text = self.draw_lines(frame, onto, f);
        hud.draw_text_lines(frame, &text);
    }

    /// Draw the tracked lines; the text to show.
    fn draw_lines(&self, frame: &mut Yuv420, onto: Target, f: &Frame) -> Vec<String> {
        let Some(out) = f.lines.filter(|o| o.status != TrackStatus::Lost) else {
            return vec![NO_LANE.to_string()];
        };
        let (Some(l), Some(r)) = (out.left, out.right) else {
            return vec![NO_LANE.to_string()];
        };
        let vp_y = l.intersection(&r).map_or(0.0, |p| p.1);
        let (top, bottom) = (self.top_row(vp_y), self.detector.roi_rows().1);
        let half = (frame.height as f64 * 0.006).max(1.5);
        for (line, c) in [(l, self.line_rgb.left), (r, self.line_rgb.right)] {
            let c = frame.color.yuv_from_rgb(c);
            match (&self.camera, onto) {
                // The lines were found where they are straight; the decoded picture still has
                // the lens in it, so each is drawn through the lens model.
                (Some(cam), Target::Decoded) => overlay::draw_line_mapped(
                    frame,
                    &line,
                    top,
                    bottom,
                    half,
                    c,
                    self.line_alpha,
                    |x, y| cam.distort_pixel(x, y),
                ),
                _ => overlay::draw_line(frame, &line, top, bottom, half, c, self.line_alpha),
            }
        }
        let mut text = vec![f.turn.map_or("Turn: unknown", Turn::label).to_string()];
        text.extend(f.offset_m.map(overlay::offset_line));
        text
    }

    /// Where lines start being drawn and reported: the region's top, and not within 2 % of the
    /// frame height of the vanishing point, where the two lines merge.
    fn top_row(&self, vp_y: f64) -> f64 {
        let (roi_top, _) = self.detector.roi_rows();
        roi_top.max(vp_y + 0.02 * self.detector.height as f64)
    }

    /// Offset (positive: vehicle right of the lane centre) and lane width, metres, where the
    /// bird's-eye calibration measures them (its near edge), by mapping the lines' points on
    /// that row through the calibrated ground-plane homography. This is the same definition
    /// as the bird's-eye detector's, so the two can be compared.
    fn offset_and_width(&self, l: &Line, r: &Line) -> Option<(f64, f64)> {
        let y = self
            .warp
            .undistorted_from_birdseye
            .apply(self.scale.vehicle_x, self.scale.y_car)?;
        let row = y.1;
        let xl = self.warp.birdseye_from_undistorted(l.x_at(row), row)?.0;
        let xr = self.warp.birdseye_from_undistorted(r.x_at(row), row)?.0;
        let (offset, width) = (
            (self.scale.vehicle_x - (xl + xr) / 2.0) * self.scale.xm,
            (xr - xl) * self.scale.xm,
        );
        (offset.is_finite() && width > 0.0).then_some((offset, width))
    }

    /// A point of the detector's picture in the decoded picture.
    fn to_decoded(&self, x: f64, y: f64) -> (f64, f64) {
        match &self.camera {
            Some(c) => c.distort_pixel(x, y),
            None => (x, y),
        }
    }

    /// The line's decoded-picture column at each report row (TuSimple: -2 where it does not
    /// reach the row), from `top` to the bottom of the frame.
    fn line_at_rows(&self, line: &Line, top: f64) -> Vec<f64> {
        const STEPS: usize = 96;
        let (w, h) = (self.detector.width as f64, self.detector.height as f64);
        // Undistortion magnifies the middle, so the decoded picture's bottom rows lie below the
        // undistorted frame's: carry the line 10 % of the height beyond it.
        let bottom = 1.1 * h;
        let pts: Vec<(f64, f64)> = (0..=STEPS)
            .map(|i| {
                let y = top + (bottom - top) * i as f64 / STEPS as f64;
                self.to_decoded(line.x_at(y), y)
            })
            .collect();
        self.h_samples
            .iter()
            .map(|&row| {
                let r = row as f64;
                pts.windows(2)
                    .find_map(|s| {
                        let ((x0, y0), (x1, y1)) = (s[0], s[1]);
                        let (lo, hi) = (y0.min(y1), y0.max(y1));
                        if r < lo || r > hi || (y1 - y0).abs() < 1e-9 {
                            return None;
                        }
                        let x = x0 + (r - y0) / (y1 - y0) * (x1 - x0);
                        (0.0..=w - 1.0).contains(&x).then_some(round2(x))
                    })
                    .unwrap_or(-2.0)
            })
            .collect()
    }
}

pub(super) fn round2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}
