//! `lanetrack run` with one input: its progress bar, its result lines and its exit code.

use std::io::IsTerminal;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use indicatif::ProgressBar;

use super::job::{frame_bar_style, run_one, Bar};
use super::plan::{Job, Settings};
use super::signals::{install_signal_handlers, interrupted_exit_code};
use lanetrack::report::Summary;

pub(crate) fn run(settings: &Settings, job: &Job) -> anyhow::Result<ExitCode> {
    let stop = Arc::new(AtomicBool::new(false));
    install_signal_handlers(&stop)?;

    let show_bar = !settings.quiet && std::io::stderr().is_terminal();
    let bar = if show_bar {
        ProgressBar::new(0)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(frame_bar_style(
        "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} frames {per_sec} ETA {eta}",
    ));
    let progress = Bar(bar);
    let result = run_one(settings, job, &stop, &progress);
    progress.0.finish_and_clear();
    let done = match result {
        // Stopped while the input was being opened (a live stream that had sent nothing yet):
        // there was nothing to keep.
        Err(e) if stop.load(std::sync::atomic::Ordering::SeqCst) => {
            eprintln!(
                "lanetrack: interrupted before the first frame; no output written ({})",
                crate::cli::error_chain(&e)
            );
            return Ok(interrupted_exit_code());
        }
        r => r?,
    };

    for w in &done.warnings {
        eprintln!("lanetrack: warning: {w}");
    }
    if !settings.quiet {
        print_summary(&done.summary);
    }
    let timed_out = done
        .damage
        .iter()
        .find(|d| d.kind == lanetrack::video::DamageKind::TimedOut);
    for (d, text) in done.damage.iter().zip(&done.summary.input_damage) {
        // A timeout is the error below.
        if d.kind != lanetrack::video::DamageKind::TimedOut {
            eprintln!("lanetrack: warning: {}: {text}", job.input.display());
        }
    }
    if done.interrupted() {
        match done.summary.frames {
            0 => eprintln!("lanetrack: interrupted before the first frame; no output written"),
            n => eprintln!("lanetrack: interrupted after {n} frames; the output holds them"),
        }
        return Ok(interrupted_exit_code());
    }
    // A cut-off, unreadable or silent input is an error even though what came was kept.
    if let Some(d) = timed_out {
        eprintln!(
            "lanetrack: error: {}: {}; the {} frames received were processed and kept",
            job.input.display(),
            d.message,
            done.summary.frames
        );
        return Ok(ExitCode::from(1));
    }
    if done.input_cut_short() {
        eprintln!(
            "lanetrack: error: {}: input is damaged or truncated; the {} frames read were processed",
            job.input.display(),
            done.summary.frames
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn print_summary(s: &Summary) {
    let out = s
        .output
        .as_deref()
        .map(|o| format!(" -> {o}"))
        .unwrap_or_default();
    eprintln!(
        "lanetrack: {} frames of {} in {:.2} s ({:.1} fps){out}",
        s.frames, s.video_stream, s.wall_s, s.fps
    );
    let stages: Vec<String> = s
        .stages
        .iter()
        .map(|(k, v)| format!("{k} {:.2}", v.ms_per_frame))
        .collect();
    eprintln!("lanetrack: ms/frame per stage: {}", stages.join(", "));
    if let Some(w) = &s.warp {
        eprintln!("lanetrack: {}", w.one_line());
    }
    if let Some(l) = &s.lane {
        eprintln!("lanetrack: {}", l.one_line());
    }
    if let Some(l) = &s.latency {
        eprintln!("lanetrack: {}", l.one_line());
    }
    if let Some(l) = &s.live {
        eprintln!("lanetrack: {}", l.one_line());
    }
}
