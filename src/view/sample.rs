//! Frames spread over a video for the automatic view: a second reader seeks to evenly spaced
//! points of the file (keyframes, so a seek costs about one decoded frame), takes a frame there
//! and one a few frames later, and keeps each one's luma at about the line finder's working
//! resolution. Inputs that cannot seek give their first seconds instead.

use std::path::Path;

use crate::camera::CameraModel;
use crate::frame::Yuv420;
use crate::remap::Yuv420Remap;
use crate::video::{VideoError, VideoReader};

use super::auto::LumaSample;

/// How many points of the file are visited, and the frames taken at each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SamplePlan {
    pub points: usize,
    /// Frames taken per point, `gap` frames apart (0.1-0.2 s: the dashes have moved on).
    pub per_point: usize,
    pub gap: usize,
    /// Start and end of the stretch sampled, as shares of the duration.
    pub from: f64,
    pub to: f64,
    /// The video stream to sample (its index in the file); `None`: the one with the most pixels,
    /// as the run picks by default. A run given `--stream N` samples that stream.
    pub stream: Option<usize>,
}

impl Default for SamplePlan {
    /// 24 points, one frame each (a keyframe: one decode per point) on a long file; a short
    /// clip's few keyframes give more frames each, 3 frames apart (see `WANTED`).
    fn default() -> Self {
        SamplePlan {
            points: 24,
            per_point: 1,
            gap: 3,
            from: 0.0,
            to: 1.0,
            stream: None,
        }
    }
}

/// Frames wanted in all: a short clip has fewer keyframes to land on than points, so each
/// landing gives more frames instead.
const WANTED: usize = 24;
/// At most this many frames per landing.
const MAX_PER_LANDING: usize = 6;
/// A point further ahead than this is reached by seeking; a nearer one by reading on.
const SEEK_AHEAD_S: f64 = 3.0;

/// Frames sampled from a file, and whether they could be spread over it.
#[derive(Clone, Debug)]
pub struct Sampled {
    pub samples: Vec<LumaSample>,
    /// `false`: the input could not seek (or has no known duration); the samples are its first
    /// seconds.
    pub spread: bool,
    /// Frames decoded to get them.
    pub decoded: usize,
}

/// Sample `path` per `plan`; with `camera` (already scaled to the video) the frames are
/// undistorted first, so the lines are straight where the warp is defined.
///
/// # Errors
/// The file cannot be opened or decoded.
pub fn sample_video(
    path: &Path,
    plan: &SamplePlan,
    camera: Option<&CameraModel>,
) -> Result<Sampled, VideoError> {
    // One decoding thread: a frame thread pool would decode ahead past the few frames taken
    // at each point, and a seek throws that work away.
    let mut reader = VideoReader::open_stream(path, 1, plan.stream)?;
    let info = reader.info().clone();
    let undistort: Option<Yuv420Remap> = camera.map(crate::camera::undistort_remap);
    let mut frame = Yuv420::new(info.width, info.height, info.color);
    let mut corrected = Yuv420::new(0, 0, info.color);
    let mut samples = Vec::new();
    let mut decoded = 0usize;
    let mut keep = |f: &Yuv420, pts_s: f64, out: &mut Vec<LumaSample>| {
        let src = match &undistort {
            Some(map) => {
                map.apply(f, &mut corrected);
                &corrected
            }
            None => f,
        };
        out.push(reduce(src, pts_s));
    };
    let duration = info.duration_s.filter(|d| d.is_finite() && *d > 0.0);
    let fps = f64::from(info.frame_rate).max(1.0);
    let mut spread = false;
    if let Some(d) = duration {
        // Keyframes are rarely closer than a second apart: a short clip has fewer of them than
        // points, so each gives more frames.
        let likely_landings = plan.points.min(d.ceil() as usize).max(1);
        let per_point = plan
            .per_point
            .max(WANTED.div_ceil(likely_landings))
            .min(MAX_PER_LANDING);
        spread = true;
        // Time of the last frame decoded.
        let mut pos = f64::NEG_INFINITY;
        'points: for i in 0..plan.points {
            let t = d * (plan.from + (plan.to - plan.from) * (i as f64 + 0.5) / plan.points as f64);
            // The keyframe taken last already stands for this point.
            if t <= pos {
                continue;
            }
            // Far ahead: seek (to the keyframe at or before `t`). Near: read on, decoding
            // keyframes only, which is cheaper than a seek that may land where we were.
            if t - pos > SEEK_AHEAD_S && !reader.seek_to(t) {
                spread = false;
                break;
            }
            reader.keyframes_only(true);
            let landing = loop {
                let Some(time) = reader.next_frame(&mut frame, &mut |_| {})? else {
                    break 'points;
                };
                decoded += 1;
                // A seek can land on the keyframe taken last; read on to the next one.
                if time.pts_s > pos + 0.5 / fps {
                    break time;
                }
            };
            keep(&frame, landing.pts_s, &mut samples);
            pos = landing.pts_s;
            reader.keyframes_only(false);
            let mut since = 0usize;
            let mut taken = 1;
            while taken < per_point {
                let Some(time) = reader.next_frame(&mut frame, &mut |_| {})? else {
                    break 'points;
                };
                decoded += 1;
                pos = time.pts_s;
                since += 1;
                if since >= plan.gap {
                    keep(&frame, time.pts_s, &mut samples);
                    taken += 1;
                    since = 0;
                }
            }
        }
        reader.keyframes_only(false);
    }
    // Too few keyframes to land on (one at the start of a whole clip): read it through instead.
    if spread && samples.len() < WANTED / 2 {
        spread = false;
    }
    if !spread {
        // From the start, one frame every `gap` (at least a fifth of a second).
        let mut reader = VideoReader::open_with_threads(path, 2)?;
        samples.clear();
        let every = plan.gap.max((fps / 5.0).round() as usize).max(1);
        let want = WANTED.max(plan.points * plan.per_point);
        let mut n = 0usize;
        while samples.len() < want {
            let Some(time) = reader.next_frame(&mut frame, &mut |_| {})? else {
                break;
            };
            decoded += 1;
            if n.is_multiple_of(every) {
                keep(&frame, time.pts_s, &mut samples);
            }
            n += 1;
        }
    }
    Ok(Sampled {
        samples,
        spread,
        decoded,
    })
}

/// The luma of `f` at about 640 px wide: halved (2x2 means) for frames 1280 wide and more, as
/// it is.
pub fn reduce(f: &Yuv420, pts_s: f64) -> LumaSample {
    let (w, h) = (f.width, f.height);
    if w < 1280 {
        return LumaSample {
            y: f.y.clone(),
            width: w,
            height: h,
            scale: 1.0,
            pts_s,
        };
    }
    let (rw, rh) = (w / 2, h / 2);
    let mut y = vec![0u8; rw * rh];
    for r in 0..rh {
        let (a, b) = (&f.y[2 * r * w..][..w], &f.y[(2 * r + 1) * w..][..w]);
        for (c, out) in y[r * rw..(r + 1) * rw].iter_mut().enumerate() {
            let s = u32::from(a[2 * c])
                + u32::from(a[2 * c + 1])
                + u32::from(b[2 * c])
                + u32::from(b[2 * c + 1]);
            *out = ((s + 2) / 4) as u8;
        }
    }
    LumaSample {
        y,
        width: rw,
        height: rh,
        scale: 2.0,
        pts_s,
    }
}
