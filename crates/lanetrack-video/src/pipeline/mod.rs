//! The staged, multi-threaded frame pipeline.
//!
//! ```text
//! decode ──► worker × N ──► track (in order) ──► render ──► encode
//!   │  (stateless, any order)   reorder by index                ▲
//!   └──────────────────────────── audio packets ───────────────┘
//! ```
//!
//! Every stage is a named thread inside `std::thread::scope`, joined by bounded
//! `crossbeam-channel` queues, so memory does not grow with the video's length. Frames carry
//! their index and timestamp; the `track` stage re-orders what the workers fan out and sees
//! frames strictly in order. Shutdown: the end of input drops the decoder's senders and every
//! stage drains and ends in turn. On an error or panic the stage records it and raises the shared
//! abort flag; blocking sends and receives poll that flag, so no stage waits forever on a peer that
//! died. The first real error wins over the "channel closed"/"aborted" that follow it.
//! Docs: `docs/ARCHITECTURE.md`.

mod budget;
mod error;
mod fault;
mod live;
mod options;
mod process;
mod reorder;
mod shared;
mod stats;
mod types;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use crossbeam_channel::{bounded, Receiver, Sender};

use crate::detector::FrameLane;
use crate::frame::Yuv420;
pub use error::PipelineError;
pub(crate) use fault::Fault;
#[cfg(feature = "test-hooks")]
pub use fault::FAULT_ENV;
pub(crate) use options::RunOptions;
pub use process::OutputView;
pub(crate) use process::Processing;
use process::WorkItem;
use stats::Stats;
pub use types::{NoProgress, Progress, RunResult};

use crate::report::{FrameRecord, FrameSink};
use crate::video::{AudioPacket, VideoReader, VideoWriter};
use budget::CpuBudget;
use reorder::Reorder;
use shared::{Shared, POLL};
use stats::Busy;

/// Bytes of frame buffers the in-flight and recycled work items may hold, roughly (720p frames
/// never reach it; it only limits very large frames).
const FRAME_MEMORY_BUDGET: usize = 768 << 20;

/// Pictures at least this large (a little under 4K's 12.4 MB; 1440p is 5.5 MB) get the
/// shallower queues of a run whose encoder is far slower than everything else.
const LARGE_FRAME_BYTES: usize = 8 << 20;

/// A frame between `track` and the end: its buffers plus the record the tracker made.
struct Tracked {
    item: Box<WorkItem>,
    record: FrameRecord,
    lane: FrameLane,
}

/// Run the whole pipeline: decode `reader`, process every frame, encode into `writer` (or drop
/// the frames when it is `None`), writing one report line per frame into `report`.
///
/// # Errors
/// The first real error of any stage; a panic in a stage is reported as an error, never
/// propagated. On error the writer is not finished: the caller must discard its output.
// Over 120 lines: the stages start on named threads inside one scope, wired by their channels,
// and are joined in shutdown order with their errors ranked; each part borrows from the scope.
pub(crate) fn run(
    mut reader: VideoReader,
    writer: Option<VideoWriter>,
    processing: &Processing,
    report: Option<&mut dyn FrameSink>,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunResult, PipelineError> {
    let threads = opts.threads.max(1);
    let shared = Shared {
        abort: AtomicBool::new(false),
        error: Mutex::new(None),
        stats: Stats::default(),
        budget: CpuBudget::new(opts.cpu_limit),
        opts,
        started: Instant::now(),
        warnings: Mutex::new(Vec::new()),
        tail_dropped: Mutex::new(None),
        latency: Mutex::new(None),
        dropped: std::sync::atomic::AtomicU64::new(0),
    };
    // One frame waiting per worker keeps them all busy; more only adds latency and memory.
    let (work_tx, work_rx) = bounded::<Box<WorkItem>>(threads);
    // Out-of-order results: as many as there are workers.
    let (done_tx, done_rx) = bounded::<Box<WorkItem>>(threads);
    // Caps frames between decode and track (so the reorder buffer is bounded even when one
    // worker stalls): each frame takes a token at decode and gives it back at track.
    // Huge frames (8000x8000 is 96 MB a picture) get fewer tokens, so memory
    // stays near FRAME_MEMORY_BUDGET instead of growing with the frame size; never fewer than
    // two, which keeps the decoder and one worker busy.
    let item_bytes = reader.info().width * reader.info().height * 3 / 2;
    let by_memory = (FRAME_MEMORY_BUDGET / item_bytes.max(1)).max(2);
    // Frames as large as 4K (12 MB a picture) while writing video: x264 spends a tenth of a
    // second or more on each, so the jitter the deeper queues absorb is small beside it, while
    // each queued picture costs as much memory as a 720p run's whole queue. They get N + 1
    // frames in flight and hand frames from one sequential stage to the next without a queue
    // (a rendezvous: the sender waits until the receiver takes it; measured:
    // docs/benchmarks.md, "Memory end to end"); smaller frames keep the depths that were
    // faster at 720p.
    let large = writer.is_some() && item_bytes >= LARGE_FRAME_BYTES;
    let in_flight = if large { threads + 1 } else { 2 * threads + 2 }.min(by_memory);
    let (token_tx, token_rx) = bounded::<()>(in_flight);
    // Two frames absorb jitter between the sequential stages; the encoder sets the pace (one,
    // and fewer frames in flight, saved a little memory but cost speed at 720p:
    // docs/benchmarks.md, "Tried and rejected").
    let sequential_depth = if large { 0 } else { 2 };
    let (tracked_tx, tracked_rx) = bounded::<Tracked>(sequential_depth);
    let (render_tx, render_rx) = bounded::<Tracked>(sequential_depth);
    // About 1.5 s of AAC: the encoder drains audio whenever it arrives, so this never fills
    // for long; it only decouples the decoder from the muxer.
    let (audio_tx, audio_rx) = bounded::<AudioPacket>(64);
    // Spent frame buffers flow back to the decoder so steady state allocates nothing.
    let (recycle_tx, recycle_rx) = bounded::<Box<WorkItem>>((4 * threads + 8).min(by_memory));
    // Pictures (the packed frames drawn on and encoded) go round apart from the work items:
    // taken where the picture is made (a worker, or the renderer in the original view), given
    // back by the encoder. So only frames between there and the encoder hold one, not every
    // item in flight; steady state allocates none. `try_send`: a surplus picture is dropped.
    let (picture_tx, picture_rx) = bounded::<Yuv420>((4 * threads + 8).min(by_memory));
    let color = reader.info().color;
    let spare = move || {
        picture_rx
            .try_recv()
            .unwrap_or_else(|_| Yuv420::new(0, 0, color))
    };
    let spare = &spare;
    let has_writer = writer.is_some();
    let frames_total = std::sync::atomic::AtomicU64::new(0);
    let interrupted = AtomicBool::new(false);

    std::thread::scope(|s| {
        let shared = &shared;
        let mut handles = Vec::new();

        // decode
        {
            let (work_tx, token_tx, recycle_rx, audio_tx) =
                (work_tx, token_tx, recycle_rx, audio_tx);
            let token_rx = token_rx.clone();
            let reader = &mut reader;
            let interrupted = &interrupted;
            handles.push(spawn(s, "decode".into(), move || {
                shared.stage("decode", || {
                    decode_stage(
                        shared,
                        reader,
                        &work_tx,
                        (&token_tx, &token_rx),
                        &recycle_rx,
                        has_writer.then_some(&audio_tx),
                        interrupted,
                    )
                })
            }));
        }
        // workers
        for w in 0..threads {
            let (work_rx, done_tx) = (work_rx.clone(), done_tx.clone());
            handles.push(spawn(s, format!("worker-{w}"), move || {
                shared.stage("worker", || {
                    worker_stage(shared, processing, &work_rx, &done_tx, has_writer, spare)
                })
            }));
        }
        drop((work_rx, done_tx));
        // track
        {
            let report = report;
            handles.push(spawn(s, "track".into(), move || {
                shared.stage("track", || {
                    track_stage(shared, processing, &done_rx, &token_rx, &tracked_tx, report)
                })
            }));
        }
        // render
        handles.push(spawn(s, "render".into(), move || {
            shared.stage("render", || {
                render_stage(
                    shared,
                    processing,
                    &tracked_rx,
                    &render_tx,
                    has_writer,
                    spare,
                )
            })
        }));
        // encode
        {
            let frames_total = &frames_total;
            handles.push(spawn(s, "encode".into(), move || {
                shared.stage("encode", || {
                    encode_stage(
                        shared,
                        writer,
                        &render_rx,
                        &audio_rx,
                        &recycle_tx,
                        &picture_tx,
                        progress,
                        frames_total,
                    )
                })
            }));
        }
        for h in handles {
            match h {
                Ok(h) => {
                    // Panics were caught inside the stage; a join error cannot carry a new one.
                    let _ = h.join();
                }
                Err(e) => shared.fail(PipelineError::Panic {
                    stage: "spawn",
                    message: e.to_string(),
                }),
            }
        }
    });

    let error = shared.error.lock().ok().and_then(|mut e| e.take());
    if let Some(e) = error {
        return Err(e);
    }
    let mut warnings = reader.warnings().to_vec();
    if let Ok(mut w) = shared.warnings.lock() {
        warnings.append(&mut w);
    }
    Ok(RunResult {
        frames: frames_total.load(Ordering::SeqCst),
        wall: shared.started.elapsed(),
        stages: shared.stats.snapshot(),
        interrupted: interrupted.load(Ordering::SeqCst),
        damage: reader.damage().to_vec(),
        warnings,
        latency: shared.latency.lock().ok().and_then(|l| *l),
        dropped: shared.dropped.load(Ordering::SeqCst),
        reconnects: reader.reconnects().to_vec(),
    })
}

/// Start a named thread in the scope (names show up in panics, `top -H` and profilers).
fn spawn<'scope, 'env, F: FnOnce() + Send + 'scope>(
    s: &'scope std::thread::Scope<'scope, 'env>,
    name: String,
    f: F,
) -> std::io::Result<std::thread::ScopedJoinHandle<'scope, ()>> {
    std::thread::Builder::new().name(name).spawn_scoped(s, f)
}

// Over 120 lines: reading, pacing and the hand-off (with its drops) share the loop's state
// (the item being decoded into, the frame index, the audio waiting), and each step is a call.
fn decode_stage(
    shared: &Shared,
    reader: &mut VideoReader,
    work_tx: &Sender<Box<WorkItem>>,
    tokens: (&Sender<()>, &Receiver<()>),
    recycle_rx: &Receiver<Box<WorkItem>>,
    audio_tx: Option<&Sender<AudioPacket>>,
    interrupted: &AtomicBool,
) -> Result<(), PipelineError> {
    let mut busy = Busy::new();
    let info = reader.info().clone();
    let mut index = 0u64;
    let mut audio_gone = false;
    let mut audio = Vec::new();
    let on_caller = reader.decodes_on_caller();
    let mut pace = shared.opts.realtime.then(live::Pace::default);
    let mut admission = live::Admission::new(shared.opts.drop_when_behind);
    // A dropped frame's buffers, decoded into again at once.
    let mut spare_item: Option<Box<WorkItem>> = None;
    let mut sent = 0u64;
    let result = loop {
        if shared.aborted() {
            break Err(PipelineError::Aborted);
        }
        if shared.stopping() && !interrupted.load(Ordering::SeqCst) {
            interrupted.store(true, Ordering::SeqCst);
            // Reading ends here (a read waiting for data too), but the frames the decoder
            // already holds are still taken: a stop keeps everything received.
            reader.stop_reading();
        }
        let mut item = spare_item
            .take()
            .or_else(|| recycle_rx.try_recv().ok())
            .unwrap_or_else(|| Box::new(WorkItem::new(&info)));
        // Audio met while demuxing waits here and is sent after decoding: a send may block,
        // and no stage waits on a channel while it holds a compute permit.
        let mut decode =
            || busy.time_extra(|| reader.next_decoded(&mut item.decoded, &mut |p| audio.push(p)));
        // With frame threads FFmpeg decodes on its own threads (bounded by their count) and this
        // call mostly waits for them, which must not tie up a permit (holding one made
        // `--threads 2` slower: docs/benchmarks.md); with one thread the call is the decoding.
        let decoded = if on_caller {
            shared.budget.run(decode)
        } else {
            decode()
        };
        for p in audio.drain(..) {
            if let (Some(tx), false) = (audio_tx, audio_gone) {
                audio_gone = !shared.send(tx, p);
            }
        }
        let time = match decoded {
            Ok(Some(t)) => {
                busy.frames += 1;
                t
            }
            Ok(None) => break Ok(()),
            Err(e) => break Err(e.into()),
        };
        fault::check(&shared.opts.fault, "decode", index)?;
        if let Some(p) = pace.as_mut() {
            p.wait(shared, time.pts_s);
        }
        let replayed = reader.replaying();
        item.index = index;
        item.seq = sent;
        item.time = time;
        item.arrived = (!replayed).then(Instant::now);
        match admission.hand_off(shared, tokens, work_tx, item, replayed) {
            live::Handoff::Sent => sent += 1,
            live::Handoff::Dropped(item) => spare_item = Some(item),
            live::Handoff::Gone => {
                break if shared.aborted() {
                    Err(PipelineError::Aborted)
                } else {
                    Ok(())
                };
            }
        }
        index += 1;
    };
    admission.finish(shared, index);
    busy.report(&shared.stats, "decode");
    result
}

fn worker_stage(
    shared: &Shared,
    processing: &Processing,
    work_rx: &Receiver<Box<WorkItem>>,
    done_tx: &Sender<Box<WorkItem>>,
    picture: bool,
    spare: &(dyn Fn() -> Yuv420 + Sync),
) -> Result<(), PipelineError> {
    let mut busy = Busy::new();
    let mut result = Ok(());
    let mut scratch = process::WorkerScratch::default();
    while let Some(mut item) = shared.recv(work_rx) {
        if let Err(e) = fault::check(&shared.opts.fault, "worker", item.index) {
            result = Err(e);
            break;
        }
        if processing.picture_in_worker(picture) {
            item.frame = spare();
        }
        shared
            .budget
            .run(|| busy.time(|| processing.prepare(&mut item, picture, &mut scratch)));
        if !shared.send(done_tx, item) {
            break;
        }
    }
    busy.report(&shared.stats, "worker");
    result
}

fn track_stage(
    shared: &Shared,
    processing: &Processing,
    done_rx: &Receiver<Box<WorkItem>>,
    token_rx: &Receiver<()>,
    tracked_tx: &Sender<Tracked>,
    mut report: Option<&mut dyn FrameSink>,
) -> Result<(), PipelineError> {
    let mut busy = Busy::new();
    let mut reorder = Reorder::new();
    let mut state = processing.new_sequential_state();
    let mut outcome = live::Outcome::new();
    let mut next = 0u64;
    // Whether the stages after this one went away first (then frames left waiting are theirs).
    let downstream_gone = 'frames: loop {
        let Some(item) = shared.recv(done_rx) else {
            break false;
        };
        reorder.push(item.seq, item);
        while let Some(mut item) = reorder.pop_ready() {
            // The frame has left the fan-out: give its in-flight token back.
            let _ = token_rx.try_recv();
            outcome
                .report_dropped(item.index, &mut item.dropped_before, report.as_deref_mut())
                .map_err(PipelineError::Report)?;
            fault::check(&shared.opts.fault, "track", item.index)?;
            let (record, lane) = shared
                .budget
                .run(|| busy.time(|| processing.sequential(&mut state, &mut item)));
            if let Some(r) = report.as_deref_mut() {
                r.frame(&record).map_err(PipelineError::Report)?;
            }
            outcome.written(item.arrived);
            next = item.index + 1;
            if !shared.send(tracked_tx, Tracked { item, record, lane }) {
                break 'frames true;
            }
        }
    };
    busy.report(&shared.stats, "track");
    if downstream_gone {
        outcome.finish(shared);
        return Ok(());
    }
    if reorder.pending() > 0 && !shared.aborted() {
        return Err(PipelineError::LostFrame(next));
    }
    // The decoder has ended (its queue closed): the frames it dropped after the last one.
    let tail = shared.tail_dropped.lock().ok().and_then(|mut t| t.take());
    if let Some((first, mut times)) = tail {
        let end = first + times.len() as u64;
        outcome
            .report_dropped(end, &mut times, report)
            .map_err(PipelineError::Report)?;
    }
    outcome.finish(shared);
    Ok(())
}

/// Test hook (the `test-hooks` feature): `LANETRACK_FIXED_FPS=25` draws that figure instead of
/// the measured throughput, so two runs' videos can be compared frame for frame (the measured
/// figure differs every run).
pub const FIXED_FPS_ENV: &str = "LANETRACK_FIXED_FPS";

fn fixed_fps_from_env() -> Option<f64> {
    if cfg!(feature = "test-hooks") {
        std::env::var(FIXED_FPS_ENV).ok()?.parse().ok()
    } else {
        None
    }
}

fn render_stage(
    shared: &Shared,
    processing: &Processing,
    tracked_rx: &Receiver<Tracked>,
    render_tx: &Sender<Tracked>,
    picture: bool,
    spare: &(dyn Fn() -> Yuv420 + Sync),
) -> Result<(), PipelineError> {
    let mut busy = Busy::new();
    let mut rendered = 0u64;
    let mut result = Ok(());
    let fixed_fps = fixed_fps_from_env();
    while let Some(mut t) = shared.recv(tracked_rx) {
        if let Err(e) = fault::check(&shared.opts.fault, "render", t.item.index) {
            result = Err(e);
            break;
        }
        rendered += 1;
        let fps = fixed_fps
            .unwrap_or_else(|| rendered as f64 / shared.started.elapsed().as_secs_f64().max(1e-3));
        if picture {
            shared.budget.run(|| {
                busy.time(|| {
                    processing.finish_picture(&mut t.item, spare());
                    processing.render(&mut t.item, &t.record, &t.lane, fps)
                })
            });
        }
        if !shared.send(render_tx, t) {
            break;
        }
    }
    busy.report(&shared.stats, "render");
    result
}

/// Over 7 parameters: the stage's channels, its pool and its shared state are what it is made
/// of; a struct for them would be built once, here, and read once.
#[allow(clippy::too_many_arguments)]
fn encode_stage(
    shared: &Shared,
    mut writer: Option<VideoWriter>,
    render_rx: &Receiver<Tracked>,
    audio_rx: &Receiver<AudioPacket>,
    recycle_tx: &Sender<Box<WorkItem>>,
    picture_tx: &Sender<Yuv420>,
    progress: &dyn Progress,
    frames_total: &std::sync::atomic::AtomicU64,
) -> Result<(), PipelineError> {
    let mut busy = Busy::new();
    let mut frames = 0u64;
    let mut encode = |t: Tracked, writer: &mut Option<VideoWriter>| -> Result<(), PipelineError> {
        fault::check(&shared.opts.fault, "encode", t.item.index)?;
        if let Some(w) = writer.as_mut() {
            // As for decoding: a permit only when x264 encodes on this thread.
            let on_caller = w.encodes_on_caller();
            let mut write = || busy.time(|| w.write_frame(&t.item.frame, t.item.time.pts));
            if on_caller {
                shared.budget.run(write)?;
            } else {
                write()?;
            }
        }
        frames += 1;
        frames_total.store(frames, Ordering::SeqCst);
        if !progress.frame_done(frames) {
            // The caller asked to stop: handled like a signal, the output stays valid.
            if let Some(stop) = shared.opts.stop {
                stop.store(true, Ordering::SeqCst);
            }
        }
        let mut item = t.item;
        let color = item.frame.color;
        let _ = picture_tx.try_send(std::mem::replace(&mut item.frame, Yuv420::new(0, 0, color)));
        let _ = recycle_tx.try_send(item);
        Ok(())
    };
    let mut audio_open = true;
    while audio_open {
        if shared.aborted() {
            return Err(PipelineError::Aborted);
        }
        // Drain audio whenever it is there, so the decoder never waits on the muxer.
        crossbeam_channel::select! {
            recv(audio_rx) -> p => match p {
                Ok(p) => {
                    if let Some(w) = writer.as_mut() {
                        w.write_audio(p)?;
                    }
                }
                Err(_) => audio_open = false,
            },
            recv(render_rx) -> t => match t {
                Ok(t) => encode(t, &mut writer)?,
                Err(_) => break,
            },
            default(POLL) => {}
        }
    }
    // The decoder has finished (audio closed) or video has ended: finish the video frames.
    while let Some(t) = shared.recv(render_rx) {
        encode(t, &mut writer)?;
    }
    if shared.aborted() {
        return Err(PipelineError::Aborted);
    }
    // Audio still queued after the last video frame belongs at the end of the file.
    while let Ok(p) = audio_rx.try_recv() {
        if let Some(w) = writer.as_mut() {
            w.write_audio(p)?;
        }
    }
    if let Some(w) = writer.take() {
        // Flushing x264's look-ahead is encoding work too; it belongs to no single frame.
        let on_caller = w.encodes_on_caller();
        let finish = || busy.time_extra(|| w.finish_with_warnings());
        let (_, warned) = if on_caller {
            shared.budget.run(finish)?
        } else {
            finish()?
        };
        if let Ok(mut warnings) = shared.warnings.lock() {
            warnings.extend(warned);
        }
    }
    busy.report(&shared.stats, "encode");
    Ok(())
}
