//! Use lanetrack from Rust: run the pipeline on a clip and print, for every frame, its time, the
//! vehicle's offset from the lane centre and the radius of curvature, as the tracker sees them.
//!
//! `cargo run --release --example offsets -- [CLIP] [CAMERA.toml]`
//! (default: the bundled sample clip with its camera). No video is encoded: only the numbers.
//! `tests/it/library.rs` runs this file's [`print_offsets`] on the sample clip.

use std::io::Write;
use std::path::{Path, PathBuf};

use lanetrack::report::FrameRecord;
use lanetrack::{Pipeline, RunSummary};

#[allow(dead_code)] // The test that includes this file calls print_offsets only.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let assets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets");
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let clip = args.next().unwrap_or_else(|| assets.join("sample.mp4"));
    let camera = args
        .next()
        .unwrap_or_else(|| assets.join("udacity_camera.toml"));
    let done = print_offsets(&clip, &camera, &mut std::io::stdout())?;
    let s = &done.summary;
    eprintln!(
        "{}: {} frames in {:.2} s ({:.1} fps)",
        clip.display(),
        s.frames,
        s.wall_s,
        s.fps
    );
    Ok(())
}

/// One tab-separated line per frame into `out`: time in seconds, offset and radius in metres
/// (`-` while the tracker has no lane).
pub fn print_offsets(
    clip: &Path,
    camera: &Path,
    out: &mut (dyn Write + Send),
) -> Result<RunSummary, Box<dyn std::error::Error>> {
    writeln!(out, "time_s\toffset_m\tradius_m")?;
    let show = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    // The callback runs on the pipeline's tracking thread, once per frame, in order; the first
    // write error is kept and reported after the run.
    let mut failed = None;
    let done = Pipeline::new(clip)
        .camera_file(camera)
        .on_frame(|rec: &FrameRecord| {
            let line = writeln!(
                out,
                "{:.3}\t{}\t{}",
                rec.pts_s,
                show(rec.offset_m),
                show(rec.radius_m)
            );
            if let Err(e) = line {
                failed.get_or_insert(e);
            }
        })
        .run()?;
    if let Some(e) = failed {
        return Err(e.into());
    }
    Ok(done)
}
