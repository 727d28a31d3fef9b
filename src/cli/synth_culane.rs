//! `lanetrack synth --culane DIR`: the frames as JPEG stills in CULane's layout, each with its
//! ego lines as a `.lines.txt` beside it, and the list naming them (`DIR/list/test.txt`), to
//! score with `lanetrack eval --culane DIR/list/test.txt --images DIR`.

use std::io::Write;

use anyhow::Context;
use lanetrack::eval::culane_files::{lines_path, polyline_from_rows, write_lines};
use lanetrack::output::PendingFile;
use lanetrack::synth::Generator;

use super::synth::SynthArgs;

/// The list file `--culane DIR` writes, relative to DIR.
pub const CULANE_LIST: &str = "list/test.txt";
/// JPEG quality of the stills: CULane's pictures are JPEG; high enough that the compression
/// costs the detector nothing measurable.
const JPEG_QUALITY: u8 = 95;

/// Write the stills, their labels and the list (last, atomically: it only exists once every
/// picture it names does).
pub fn run(args: &SynthArgs) -> anyhow::Result<std::process::ExitCode> {
    let Some(dir) = args.culane.as_deref() else {
        anyhow::bail!("synth --culane needs its directory");
    };
    let cfg = args.config()?;
    let scenario = cfg.scenario.to_string();
    let folder = format!("driver_synth/{scenario}");
    let generator = Generator::new(cfg.clone())?;
    let list_path = dir.join(CULANE_LIST);
    if let Some(parent) = list_path.parent() {
        std::fs::create_dir_all(parent).with_context(|| format!("create {}", parent.display()))?;
    }
    let (pending, mut out) = PendingFile::create_writer(&list_path)?;
    generator.run(|frame, truth| -> anyhow::Result<()> {
        let rel = format!("{folder}/{:05}.jpg", truth.frame);
        let path = dir.join(&rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("create {}", parent.display()))?;
        }
        let pending_jpg = PendingFile::new(&path)?;
        let file = std::fs::File::create(pending_jpg.temp_path())
            .with_context(|| format!("write {}", path.display()))?;
        let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(
            std::io::BufWriter::new(file),
            JPEG_QUALITY,
        );
        enc.encode_image(&lanetrack::lane::still::rgb_from_yuv420(frame))
            .with_context(|| format!("write {}", path.display()))?;
        drop(enc);
        pending_jpg.commit()?;
        let lanes: Vec<_> = truth
            .lanes
            .iter()
            .map(|xs| polyline_from_rows(&truth.h_samples, xs))
            .filter(|l| l.len() >= 2)
            .collect();
        write_lines(&lines_path(&path), &lanes)?;
        writeln!(out, "/{rel}").with_context(|| format!("write {}", list_path.display()))
    })?;
    out.flush()
        .with_context(|| format!("write {}", list_path.display()))?;
    drop(out);
    super::synth::write_config_and_camera(args, &cfg)?;
    pending.commit()?;
    eprintln!(
        "lanetrack: {} stills of {scenario} -> {} (list: {})",
        cfg.frames,
        dir.join(&folder).display(),
        list_path.display()
    );
    Ok(std::process::ExitCode::SUCCESS)
}
