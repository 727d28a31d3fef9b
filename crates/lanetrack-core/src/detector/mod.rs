//! The lane detectors behind one seam: [`Detector`] is what the pipeline's stages call, with one
//! file per kind and one constructor that picks it.
//!
//! | file | detector |
//! | --- | --- |
//! | `birdseye` | the default: bird's-eye view, masks, sliding windows, parabola fits, lane EKF, departure warning |
//! | `hough` | `--detector hough`: Canny + probabilistic Hough on the luma, two straight lines, a turn hint |
//! | `error` | `DetectorError`, why a detector could not be set up |
//!
//! A detector works in three steps, as the pipeline runs them:
//! - `prepare` (any worker, any order): stateless work on one decoded frame into the work item's
//!   [`Scratch`];
//! - `sequential` (strictly in frame order): the frame-to-frame state ([`State`]), the frame's
//!   report record, and what the renderer needs ([`FrameLane`]);
//! - `render`: the lane and its numbers drawn onto the picture (through [`crate::overlay`]).
//!
//! Scratch, state and per-frame results are made by the detector that reads them; a pairing of
//! one detector with another's (which the pipeline never makes) is a frame without a lane.
//! A new detector (an automatic-warp start, a second hypothesis) is one more variant here.

mod birdseye;
mod error;
mod hough;

pub use error::DetectorError;

use crate::camera::CameraModel;
use crate::config::Config;
use crate::frame::{Planes, Yuv420};
use crate::hough::DetectorKind;
use crate::lane::{BirdsEyeBuffers, BirdsEyeWarp, MaskScratch, Target};
use crate::overlay::Hud;
use crate::report::FrameRecord;

/// One video's lane detector, built once and shared read-only by the stages.
// One per run, only ever borrowed: boxing a variant would only add an indirection.
#[allow(clippy::large_enum_variant)]
pub enum Detector {
    Birdseye(birdseye::Birdseye),
    Hough(hough::Hough),
}

/// A work item's buffers, reused from frame to frame, and the worker's result in them.
// One per work item, which travels boxed and is recycled: never moved by value per frame.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Default)]
pub enum Scratch {
    /// Not yet used by a detector (a new item).
    #[default]
    Empty,
    Birdseye(BirdsEyeBuffers),
    Hough(hough::Scratch),
}

/// One worker's working memory, reused for every frame it prepares: what only `prepare` reads
/// (the masks' colour tables and row buffers), so it need not travel with each frame in flight.
#[derive(Debug, Default)]
pub struct WorkerScratch {
    masks: MaskScratch,
    /// The bird's-eye view and all its masks; a frame carries on only the combined mask the
    /// search reads (and the view for `--debug-view`).
    birdseye: BirdsEyeBuffers,
    /// The undistorted luma the straight-lane detector reads in the original view (its lines
    /// are straight only there), made by the caller; empty otherwise.
    pub luma: Vec<u8>,
}

/// What the in-order stage carries from frame to frame.
// One per run, owned by the in-order stage.
#[allow(clippy::large_enum_variant)]
pub enum State {
    Birdseye(birdseye::State),
    Hough(crate::hough::LinesTracker),
}

/// What the in-order stage hands to the renderer besides the record.
#[derive(Clone, Debug, Default)]
pub enum FrameLane {
    /// No lane processing for this frame.
    #[default]
    None,
    Birdseye(birdseye::Frame),
    Hough(hough::Frame),
}

impl Detector {
    /// The detector `kind` for `width x height` frames, measuring through `camera` (frames are
    /// undistorted with it) and set up from `config`. `Ok(None)`: frames too small for lane
    /// processing (under 16x16), which then pass through unchanged.
    ///
    /// # Errors
    /// Settings that cannot work for this video (a bad warp, a camera of another aspect ratio,
    /// a tracker or `[hough]` value out of range).
    pub fn new(
        kind: DetectorKind,
        width: usize,
        height: usize,
        camera: Option<&CameraModel>,
        config: &Config,
    ) -> Result<Option<Self>, DetectorError> {
        Ok(match kind {
            DetectorKind::Birdseye => {
                birdseye::Birdseye::new(width, height, camera, config)?.map(Detector::Birdseye)
            }
            DetectorKind::Hough => {
                hough::Hough::new(width, height, camera, config)?.map(Detector::Hough)
            }
        })
    }

    /// The bird's-eye calibration the detector measures in (its camera is the lens model at
    /// the frame's size).
    pub fn warp(&self) -> &BirdsEyeWarp {
        match self {
            Detector::Birdseye(d) => &d.finder.warp,
            Detector::Hough(d) => &d.warp,
        }
    }

    /// Whether `prepare` reads the picture that is drawn on (so it must be made even when no
    /// video is written): the straight-lane detector finds its lines there.
    pub fn needs_picture(&self) -> bool {
        matches!(self, Detector::Hough(_))
    }

    /// Stateless per-frame work on the decoded frame, or on a luma plane (packed rows of the
    /// frame's width, undistorted when a camera is given, made first when
    /// [`Self::needs_picture`]): `luma`, else the one in `worker`; into `scratch`, with the
    /// bird's-eye view itself only when `keep_view` (the debug thumbnails draw it).
    pub fn prepare(
        &self,
        decoded: Planes<'_>,
        luma: Option<&[u8]>,
        scratch: &mut Scratch,
        worker: &mut WorkerScratch,
        keep_view: bool,
    ) {
        match self {
            Detector::Birdseye(d) => {
                if !matches!(scratch, Scratch::Birdseye(_)) {
                    *scratch = Scratch::Birdseye(BirdsEyeBuffers::default());
                }
                if let Scratch::Birdseye(b) = scratch {
                    d.prepare(decoded, &mut worker.birdseye, &mut worker.masks);
                    b.keep_from(&worker.birdseye, keep_view);
                }
            }
            Detector::Hough(d) => {
                if !matches!(scratch, Scratch::Hough(_)) {
                    *scratch = Scratch::Hough(hough::Scratch::default());
                }
                if let Scratch::Hough(s) = scratch {
                    d.prepare(luma.unwrap_or(&worker.luma), s);
                }
            }
        }
    }

    /// The in-order state of a new run.
    pub fn new_state(&self) -> State {
        match self {
            Detector::Birdseye(d) => State::Birdseye(d.new_state()),
            Detector::Hough(d) => State::Hough(d.new_state()),
        }
    }

    /// In-order work on one frame (strictly by index): the tracking, the frame's report record
    /// (`record`, numbered and timed by the caller) and what the renderer needs.
    pub fn sequential(
        &self,
        state: &mut State,
        scratch: &Scratch,
        record: &mut FrameRecord,
        debug_view: bool,
    ) -> FrameLane {
        match (self, state, scratch) {
            (Detector::Birdseye(d), State::Birdseye(s), Scratch::Birdseye(b)) => {
                FrameLane::Birdseye(d.sequential(s, b, record, debug_view))
            }
            (Detector::Hough(d), State::Hough(s), Scratch::Hough(h)) => {
                FrameLane::Hough(d.sequential(s, h, record))
            }
            _ => FrameLane::None,
        }
    }

    /// Draw the frame's lane and numbers onto `frame`, which holds the picture `onto` names.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &self,
        frame: &mut Yuv420,
        onto: Target,
        scratch: &Scratch,
        record: &FrameRecord,
        lane: &FrameLane,
        hud: &Hud,
        debug_view: bool,
    ) {
        match (self, lane, scratch) {
            (Detector::Birdseye(d), FrameLane::Birdseye(f), Scratch::Birdseye(b)) => {
                d.render(frame, onto, b, record, f, hud, debug_view)
            }
            (Detector::Hough(d), FrameLane::Hough(f), _) => d.render(frame, onto, f, hud),
            _ => {}
        }
    }
}
