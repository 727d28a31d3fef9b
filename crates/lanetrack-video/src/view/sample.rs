//! Frames spread over a video for the automatic view: a second reader seeks to evenly spaced
//! points of the file (keyframes, so a seek costs about one decoded frame), takes a frame there
//! and one a few frames later, and keeps each one's luma at about the line finder's working
//! resolution. Inputs that cannot seek give their first seconds instead.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use crossbeam_channel::{bounded, Receiver, Sender};

use crate::camera::CameraModel;
use crate::frame::Yuv420;
use crate::remap::Yuv420Remap;
use crate::video::{Buffered, DecodedFrame, VideoError, VideoReader};

use lanetrack_core::view::auto::LumaSample;
use lanetrack_core::view::luma::reduce;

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
    /// On a long stretch, at least one point this many seconds apart (more than `points`, up
    /// to [`MAX_POINTS`]), so a camera that moved is seen within that long ([`super::moves`]);
    /// 0: `points` whatever the length.
    pub every_s: f64,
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
            every_s: POINT_EVERY_S,
        }
    }
}

/// A run's points on a long file: one every 5 s (a 2-minute clip keeps its 24). A point costs a
/// seek and a keyframe decoded (and its share of the line search): one frame more decoded per
/// 125-150 of the run's at 25-30 fps, spread over the cores before the first frame.
pub const POINT_EVERY_S: f64 = 5.0;
/// At most this many points (8 minutes at one per 5 s), so the samples held stay small (each is
/// at most 640x360 luma, 230 kB: 22 MB in all) whatever the length of the file; on a longer
/// one a move is seen within a 96th of it.
pub const MAX_POINTS: usize = 96;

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
/// undistorted first, so the lines are straight where the warp is defined. Once `stop` is set
/// no more frames are decoded, and the samples so far are returned.
///
/// # Errors
/// The file cannot be opened or decoded.
// Over 120 lines: the readers' shares and handoff channels, their scoped threads and the
// read-through fallback share the one opened reader and the samples gathered so far.
pub fn sample_video(
    path: &Path,
    plan: &SamplePlan,
    camera: Option<&CameraModel>,
    stop: Option<&AtomicBool>,
) -> Result<Sampled, VideoError> {
    // One decoding thread per reader: a frame thread pool would decode ahead past the few
    // frames taken at each point, and a seek throws that work away.
    let reader = VideoReader::open_stream(path, 1, plan.stream)?;
    let info = reader.info().clone();
    let undistort: Option<Yuv420Remap> = camera.map(crate::camera::undistort_remap);
    let duration = info.duration_s.filter(|d| d.is_finite() && *d > 0.0);
    let fps = f64::from(info.frame_rate).max(1.0);
    let mut samples = Vec::new();
    let mut decoded = 0usize;
    let mut spread = false;
    let stretch_s = duration.map_or(0.0, |d| d * (plan.to - plan.from));
    let plan = &SamplePlan {
        points: if plan.every_s > 0.0 {
            let dense = (stretch_s / plan.every_s).ceil() as usize;
            plan.points.max(dense.min(MAX_POINTS))
        } else {
            plan.points
        },
        ..*plan
    };
    // A file whose index lists one keyframe (a short clip encoded with x264's defaults) gives
    // at most one landing's frames, too few (below): it is read through at once, rather than
    // after the landing's frames were decoded for nothing (about a sixth of a 4 s 4K clip).
    let one_keyframe = reader.indexed_keyframes().is_some_and(|k| k <= 1);
    if let Some(d) = duration.filter(|_| !one_keyframe) {
        // Keyframes are rarely closer than a second apart: a short clip has fewer of them than
        // points, so each gives more frames.
        let likely_landings = plan.points.min(d.ceil() as usize).max(1);
        let per_point = plan
            .per_point
            .max(WANTED.div_ceil(likely_landings))
            .min(MAX_PER_LANDING);
        let stretch = Stretch {
            plan,
            per_point,
            duration: d,
            fps,
            undistort: undistort.as_ref(),
            stop,
        };
        // Decoding the keyframes is most of the estimate's cost, and it holds up the first
        // frame, when the run's other cores are idle: the points are split between `READERS`
        // readers, each seeking through its own share. The first reader is the one already open.
        // As many whatever the machine: where a share starts changes which keyframes are landed
        // on, and so the view (calibrate-warp on project_video: 64 or 66 of 80 frames agreeing
        // on one core or two), which must not depend on the cores a run was given.
        let readers = (plan.points / MIN_POINTS_PER_READER).clamp(1, READERS);
        let share = plan.points.div_ceil(readers);
        // Reader k tells reader k - 1 where its first landing is: every frame from that
        // keyframe on is reader k's, so reader k - 1 stops there instead of decoding a
        // landing's frames only to have them dropped as duplicates (on a short clip, whose
        // points are closer together than its keyframes, that was a whole landing, up to 16
        // frames decoded, and it left the first reader more to do than the others).
        // Reader k's end of its own channel (to tell), and of the next reader's (to ask).
        let mut tell: Vec<Option<Sender<f64>>> = vec![None];
        let mut ask: Vec<Option<Receiver<f64>>> = Vec::new();
        for _ in 1..readers {
            let (tx, rx) = bounded(1);
            tell.push(Some(tx));
            ask.push(Some(rx));
        }
        ask.push(None);
        let mut ends = tell.into_iter().zip(ask);
        let (_, first_next) = ends.next().expect("one reader at least");
        let parts: Vec<Result<Part, VideoError>> = std::thread::scope(|scope| {
            let stretch = &stretch;
            let others: Vec<_> = (1..readers)
                .zip(ends)
                .map(|(k, (handoff, next))| {
                    let points = k * share..((k + 1) * share).min(plan.points);
                    // Named, as the pipeline's threads are, so a profiler or a stack dump
                    // says which one it is.
                    std::thread::Builder::new()
                        .name(format!("view-sample-{k}"))
                        .spawn_scoped(scope, move || {
                            let reader = VideoReader::open_stream(path, 1, plan.stream)?;
                            stretch.sample(reader, points, handoff, next)
                        })
                })
                .collect();
            let first_points = 0..share.min(plan.points);
            let mut parts = vec![stretch.sample(reader, first_points, None, first_next)];
            parts.extend(others.into_iter().map(|h| match h {
                Ok(h) => h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
                Err(e) => Err(VideoError::Thread {
                    path: path.to_path_buf(),
                    source: e,
                }),
            }));
            parts
        });
        spread = true;
        for part in parts {
            let part = part?;
            decoded += part.decoded;
            spread &= part.spread;
            // Two readers can land on the same keyframe of a clip with few of them.
            let last = samples
                .last()
                .map_or(f64::NEG_INFINITY, |s: &LumaSample| s.pts_s);
            samples.extend(part.samples.into_iter().filter(|s| s.pts_s > last));
        }
    }
    // Too few keyframes to land on (one at the start of a whole clip): read it through instead.
    if spread && samples.len() < WANTED / 2 {
        spread = false;
    }
    if !spread && !stopped(stop) {
        let mut reader = VideoReader::open_stream(path, 2, plan.stream)?;
        samples.clear();
        let (taken, n) = read_through(&mut reader, plan, undistort.as_ref(), duration, None, stop)?;
        samples = taken;
        decoded += n;
    }
    Ok(Sampled {
        samples,
        spread,
        decoded,
    })
}

/// The frames of a read from the start (an input that cannot seek, or has too few keyframes to
/// land on), one every `plan.gap` frames (at least a fifth of a second), up to the samples
/// the plan wants, within its stretch of `duration` when that is known and within `max_s`
/// seconds of the first frame when that is given; a reader keeping a lookahead stops when that
/// is full, and none once `stop` is set. The samples, and the frames decoded to get them.
fn read_through(
    reader: &mut VideoReader,
    plan: &SamplePlan,
    undistort: Option<&Yuv420Remap>,
    duration: Option<f64>,
    max_s: Option<f64>,
    stop: Option<&AtomicBool>,
) -> Result<(Vec<LumaSample>, usize), VideoError> {
    let info = reader.info().clone();
    let fps = f64::from(info.frame_rate).max(1.0);
    let mut frame = DecodedFrame::new();
    let mut corrected = Yuv420::new(0, 0, info.color);
    let mut samples = Vec::new();
    let mut decoded = 0usize;
    let every = plan.gap.max((fps / 5.0).round() as usize).max(1);
    let want = WANTED.max(plan.points * plan.per_point);
    // The chosen stretch still counts (`calibrate-warp --start` on a short clip): frames
    // before it are passed over (a seek would land on the one keyframe at 0).
    // (The whole file, the usual case, is not cut by a duration that may be a little off.)
    let (from_s, to_s) = match duration {
        Some(d) => (
            if plan.from > 0.0 {
                d * plan.from - 0.5 / fps
            } else {
                f64::NEG_INFINITY
            },
            if plan.to < 1.0 {
                d * plan.to + 0.5 / fps
            } else {
                f64::INFINITY
            },
        ),
        None => (f64::NEG_INFINITY, f64::INFINITY),
    };
    // Frame slots from the first frame of the stretch, by the frames' times.
    let slot_of = move |origin: f64, t: f64| ((t - origin) * fps).round();
    // Most of the frames in between are never taken, and those nothing else is predicted
    // from need not be decoded at all: on the bench's x264 clips (B-frames) that is half of
    // them (docs/benchmarks.md); a stream without B-frames still decodes every frame. The
    // frames on the samples' grid are decoded whatever they are. Its origin here is the
    // first packet of the stretch, which in decoding order is the frame a stream starts
    // with, so the frames taken are the ones a full decode gives; where it is not (a
    // stretch starting mid-stream on a B-frame) the samples are the decoded frames next to
    // the grid's.
    let mut first_packet = None::<f64>;
    reader.decode_only(Some(Box::new(move |t: Option<f64>| {
        // A packet without a time may be anything: decode it.
        let Some(t) = t else { return true };
        if t < from_s {
            return false;
        }
        let slot = slot_of(*first_packet.get_or_insert(t), t);
        slot < 0.0 || (slot as usize).is_multiple_of(every)
    })));
    // A frame is taken at or after each `every`-th slot (counted by time, so the skipped
    // frames, and any missing from the stream, count too), from the first frame shown.
    let (mut origin, mut due) = (None::<f64>, 0usize);
    while samples.len() < want && !reader.lookahead_full() && !stopped(stop) {
        let Some(time) = reader.next_decoded(&mut frame, &mut |_| {})? else {
            break;
        };
        decoded += 1;
        if time.pts_s < from_s {
            continue;
        }
        if time.pts_s > to_s {
            break;
        }
        let first = *origin.get_or_insert(time.pts_s);
        if max_s.is_some_and(|m| time.pts_s - first > m) {
            break;
        }
        let slot = slot_of(first, time.pts_s).max(0.0) as usize;
        if slot >= due {
            samples.extend(keep(undistort, &mut frame, &mut corrected, time.pts_s));
            due = (slot / every + 1) * every;
        }
    }
    Ok((samples, decoded))
}

/// Bytes of packets a stream's lookahead may keep ([`sample_stream`]): a 4K stream at 50
/// Mbit/s sends 31 MB in the five seconds sampled, a 720p dashcam at 8 Mbit/s 5 MB.
pub const LOOKAHEAD_BYTES: usize = 64 << 20;
/// Stream time a lookahead may cover, seconds: the samples a read-through wants take 4.8 s at
/// 10 fps and more (one every fifth of a second); a slower stream is sampled from fewer frames
/// rather than held back longer.
pub const LOOKAHEAD_S: f64 = 6.0;

/// Sample the first seconds of a stream that can be read only once (standard input, a FIFO, a
/// live URL) through the run's own `reader`, as [`sample_video`] samples a file it cannot
/// seek in, then set the reader to give the same frames again from the first
/// ([`VideoReader::replay_lookahead`]): the compressed packets read meanwhile are kept in
/// memory, at most [`LOOKAHEAD_BYTES`] and [`LOOKAHEAD_S`] of stream time. With `camera` the
/// frames are undistorted first. `None` for what was kept when the reader could not keep a
/// lookahead (it had already given frames): nothing was sampled then.
///
/// # Errors
/// The stream cannot be decoded.
pub fn sample_stream(
    reader: &mut VideoReader,
    plan: &SamplePlan,
    camera: Option<&CameraModel>,
    stop: Option<&AtomicBool>,
) -> Result<(Sampled, Option<Buffered>), VideoError> {
    let mut sampled = Sampled {
        samples: Vec::new(),
        spread: false,
        decoded: 0,
    };
    if !reader.start_lookahead(LOOKAHEAD_BYTES) {
        return Ok((sampled, None));
    }
    let undistort: Option<Yuv420Remap> = camera.map(crate::camera::undistort_remap);
    let taken = read_through(
        reader,
        plan,
        undistort.as_ref(),
        None,
        Some(LOOKAHEAD_S),
        stop,
    );
    // Replayed whatever the sampling met, so the run reads what it would have without it.
    let buffered = reader.replay_lookahead();
    (sampled.samples, sampled.decoded) = taken?;
    Ok((sampled, buffered))
}

/// Whether `stop` is set.
fn stopped(stop: Option<&AtomicBool>) -> bool {
    stop.is_some_and(|s| s.load(Ordering::Relaxed))
}

/// Readers that sample a file at once (fewer on a plan of few points): two, this machine's
/// cores. A machine with more decodes the samples no faster than this one, the price of a view
/// that is the same on every machine (the estimate is 1-3 % of a run on a dashcam's file).
const READERS: usize = 2;
/// A reader gets at least this many points (opening one costs about a seek).
const MIN_POINTS_PER_READER: usize = 6;

/// The frame decoded into `f` reduced for the estimator, undistorted first when there is a
/// map; FFmpeg's picture is read where it lies (only the frames kept are read at all: copying
/// every decoded 4K frame was 3 % of a read-through's time) and released.
/// `None` only if the reader gave no 4:2:0 picture (it converts every other format, so never).
fn keep(
    undistort: Option<&Yuv420Remap>,
    f: &mut DecodedFrame,
    corrected: &mut Yuv420,
    pts_s: f64,
) -> Option<LumaSample> {
    let planes = f.planes()?;
    let sample = match undistort {
        Some(map) => {
            map.apply(planes, corrected);
            reduce(&*corrected, pts_s)
        }
        None => reduce(planes, pts_s),
    };
    f.release();
    Some(sample)
}

/// What every reader of one file shares: the plan and the file's timing.
struct Stretch<'a> {
    plan: &'a SamplePlan,
    per_point: usize,
    duration: f64,
    fps: f64,
    undistort: Option<&'a Yuv420Remap>,
    stop: Option<&'a AtomicBool>,
}

/// One reader's frames.
struct Part {
    samples: Vec<LumaSample>,
    /// `false`: the reader could not seek.
    spread: bool,
    decoded: usize,
}

impl Stretch<'_> {
    /// The frames at `points` (of `plan.points`), read by `reader` in order.
    /// `handoff` is told the time of this reader's first landing (the previous reader stops
    /// there); `next_landing` gives the next reader's (this one stops there). A reader that
    /// lands nowhere drops its `handoff` unsent, which lifts the previous reader's limit.
    fn sample(
        &self,
        mut reader: VideoReader,
        points: std::ops::Range<usize>,
        mut handoff: Option<Sender<f64>>,
        next_landing: Option<Receiver<f64>>,
    ) -> Result<Part, VideoError> {
        let (plan, d, fps) = (self.plan, self.duration, self.fps);
        let info = reader.info().clone();
        let mut frame = DecodedFrame::new();
        let mut corrected = Yuv420::new(0, 0, info.color);
        let mut part = Part {
            samples: Vec::new(),
            spread: true,
            decoded: 0,
        };
        // Time of the last frame decoded.
        let mut pos = f64::NEG_INFINITY;
        // Where the next reader's frames begin, asked for at this reader's first landing (the
        // next reader lands at once, so this rarely waits).
        let mut limit = None::<f64>;
        'points: for i in points {
            let t = d * (plan.from + (plan.to - plan.from) * (i as f64 + 0.5) / plan.points as f64);
            if stopped(self.stop) {
                break;
            }
            // The keyframe taken last already stands for this point.
            if t <= pos {
                continue;
            }
            // Far ahead: seek (to the keyframe at or before `t`). Near: read on to the next
            // keyframe, dropping the packets before it undecoded, rather than seek to one that
            // may be where we were.
            if t - pos > SEEK_AHEAD_S && !reader.seek_to(t) {
                part.spread = false;
                break;
            }
            reader.skip_to_keyframe_after(pos + 0.5 / fps);
            // From the keyframe on, only the frames taken (every `gap`-th, up to `per_point`)
            // and those they are predicted from are decoded: on a stream with B-frames about
            // half of the frames in between need none; without (most dashcams), all do.
            let (gap, per_point) = (plan.gap.max(1), self.per_point);
            let mut origin = None::<f64>;
            reader.decode_only(Some(Box::new(move |t: Option<f64>| {
                // A packet without a time may be anything: decode it. The first packet is the
                // keyframe's (those before it were dropped).
                let Some(t) = t else { return true };
                let slot = ((t - *origin.get_or_insert(t)) * fps).round();
                slot <= 0.0
                    || (slot as usize).is_multiple_of(gap) && (slot as usize) < gap * per_point
            })));
            let landing = loop {
                let Some(time) = reader.next_decoded(&mut frame, &mut |_| {})? else {
                    break 'points;
                };
                part.decoded += 1;
                // A seek can land on the keyframe taken last; read on to the next one.
                if time.pts_s > pos + 0.5 / fps {
                    break time;
                }
            };
            if let Some(tx) = handoff.take() {
                // The receiver is gone only if the previous reader has finished.
                let _ = tx.send(landing.pts_s);
            }
            let limit = *limit.get_or_insert_with(|| {
                let next = next_landing.as_ref().and_then(|rx| rx.recv().ok());
                next.unwrap_or(f64::INFINITY)
            });
            if landing.pts_s >= limit - 0.5 / fps {
                break;
            }
            part.samples.extend(keep(
                self.undistort,
                &mut frame,
                &mut corrected,
                landing.pts_s,
            ));
            pos = landing.pts_s;
            // The frames `gap`, 2·`gap`, ... after the keyframe, by their times (the frames in
            // between that were decoded are reference frames, not taken).
            let mut due = gap;
            let mut taken = 1;
            while taken < self.per_point {
                let Some(time) = reader.next_decoded(&mut frame, &mut |_| {})? else {
                    break 'points;
                };
                part.decoded += 1;
                pos = time.pts_s;
                let slot = ((time.pts_s - landing.pts_s) * fps).round().max(0.0) as usize;
                if slot >= due {
                    part.samples.extend(keep(
                        self.undistort,
                        &mut frame,
                        &mut corrected,
                        time.pts_s,
                    ));
                    taken += 1;
                    due = (slot / gap + 1) * gap;
                }
            }
        }
        Ok(part)
    }
}
