//! Development tool: run the lane finder over a directory of extracted video frames (e.g.
//! `ffmpeg -i project_video.mp4 -vf fps=5 dir/f%04d.png`), chaining each detected fit into the
//! next frame as the prior, and print per-frame measurements and a summary.
//!
//! `cargo run --release --example lane_frames -- DIR [--udacity] [--no-prior] [--fps 5] [--out DIR]`

use std::path::PathBuf;

use lanetrack::camera::CameraModel;
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::lane::search::SearchTrace;
use lanetrack::lane::still::{rgb_from_yuv420, yuv420_from_rgb};
use lanetrack::lane::{BirdsEyeBuffers, LaneConfig, LaneFinder};
use lanetrack::overlay::draw_debug_pip;

/// The Udacity camera's published OpenCV calibration (the synthetic generator's default too).
static UDACITY: std::sync::LazyLock<CameraModel> =
    std::sync::LazyLock::new(lanetrack::synth::udacity_camera);

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(
        args.next()
            .ok_or_else(|| anyhow::anyhow!("usage: DIR [--udacity] [--fps N] [--out DIR]"))?,
    );
    let (mut udacity, mut fps, mut out, mut no_prior) = (false, 5.0, None, false);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--udacity" => udacity = true,
            "--no-prior" => no_prior = true,
            "--fps" => fps = args.next().unwrap_or_default().parse()?,
            "--out" => out = args.next().map(PathBuf::from),
            other => anyhow::bail!("unknown argument {other}"),
        }
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "png" || e == "jpg"))
        .collect();
    files.sort();
    let color = ColorInfo {
        matrix: Matrix::Bt601,
        full_range: true,
    };
    let mut finder: Option<LaneFinder> = None;
    let mut buffers = BirdsEyeBuffers::default();
    let mut prior = None;
    let (mut n, mut detected) = (0, 0);
    let mut trace = SearchTrace::default();
    for (i, f) in files.iter().enumerate() {
        let mut frame = yuv420_from_rgb(&image::open(f)?.to_rgb8(), color);
        let lf = match &finder {
            Some(lf) => lf,
            None => finder.insert(LaneFinder::new(
                &LaneConfig::default(),
                frame.width,
                frame.height,
                udacity.then_some(&*UDACITY),
            )?),
        };
        lf.prepare(&frame, &mut buffers);
        let m = lf.measure_traced(&buffers, prior, Some(&mut trace));
        n += 1;
        if m.detected {
            detected += 1;
            prior = if no_prior { None } else { m.fits() };
        } else {
            prior = None;
        }
        println!(
            "{i:4} t={:6.2}s det={} prior={} R={:8.0} off={:+.3} w={:.2} px={}/{} {}",
            i as f64 / fps,
            m.detected as u8,
            m.from_prior as u8,
            m.radius_m,
            m.offset_m,
            m.lane_width_m,
            m.pixels.left,
            m.pixels.right,
            m.reason.map(|r| r.to_string()).unwrap_or_default()
        );
        if let Some(o) = &out {
            std::fs::create_dir_all(o)?;
            lanetrack::overlay::draw_measurement(&mut frame, lf, &m);
            let style = lanetrack::overlay::OverlayStyle::of_finder(lf, color);
            let fits = m.fit.left[0]
                .is_finite()
                .then_some((&m.fit.left, &m.fit.right));
            let thumb_h = frame.height / 3;
            draw_debug_pip(
                &mut frame,
                &buffers.view,
                &buffers.masks,
                &trace,
                fits,
                &style,
                thumb_h,
            );
            let stem = f.file_stem().unwrap_or_default().to_string_lossy();
            rgb_from_yuv420(&frame).save(o.join(format!("{stem}.png")))?;
            rgb_from_yuv420(&buffers.view).save(o.join(format!("{stem}-birdseye.png")))?;
            let m = &buffers.masks;
            lanetrack::lane::still::gray_image(&m.combined, m.width, m.height)
                .save(o.join(format!("{stem}-combined.png")))?;
        }
    }
    println!(
        "detected {detected}/{n} ({:.1}%)",
        100.0 * detected as f64 / n.max(1) as f64
    );
    Ok(())
}
