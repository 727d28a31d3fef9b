//! Development tool: CPU time (not wall time) per frame of all lane stages on a test still, so
//! the figure holds on a loaded machine. Linux only (reads `/proc/thread-self/stat`).
//!
//! `cargo run --release --example lane_cpu_time [-- IMAGE]`

use lanetrack::camera::CameraModel;
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::lane::still::yuv420_from_rgb;
use lanetrack::lane::{BirdsEyeBuffers, LaneConfig, LaneFinder};

/// The Udacity camera's published OpenCV calibration (the synthetic generator's default too).
static UDACITY: std::sync::LazyLock<CameraModel> =
    std::sync::LazyLock::new(lanetrack::synth::udacity_camera);

/// This thread's user + system CPU time in seconds.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/stat").unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = s.rsplit_once(')').map(|r| r.1).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11).and_then(|v| v.parse().ok()).unwrap_or(0.0)
        + f.get(12).and_then(|v| v.parse().ok()).unwrap_or(0.0);
    ticks / 100.0
}

fn main() -> anyhow::Result<()> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "assets/test_images/test1.jpg".into());
    let color = ColorInfo {
        matrix: Matrix::Bt601,
        full_range: true,
    };
    let frame = yuv420_from_rgb(&image::open(&path)?.to_rgb8(), color);
    let finder = LaneFinder::new(
        &LaneConfig::default(),
        frame.width,
        frame.height,
        Some(&*UDACITY),
    )?;
    let mut buffers = BirdsEyeBuffers::default();
    let mut out = frame.clone();
    const N: usize = 1000;
    finder.prepare(&frame, &mut buffers);
    let meas = finder.measure(&buffers, None);
    let mut b2 = buffers.clone();
    let mut prepare = || finder.prepare(&frame, &mut b2);
    let mut measure = || {
        std::hint::black_box(finder.measure(&buffers, None));
    };
    let mut measure_prior = || {
        std::hint::black_box(finder.measure(&buffers, meas.fits()));
    };
    let mut out2 = frame.clone();
    let mut draw = || lanetrack::overlay::draw_measurement(&mut out2, &finder, &meas);
    let mut b3 = buffers.clone();
    let mut all = || {
        finder.prepare(&frame, &mut b3);
        let m = finder.measure(&b3, None);
        lanetrack::overlay::draw_measurement(&mut out, &finder, &m);
    };
    let stages: [(&str, &mut dyn FnMut()); 5] = [
        ("prepare (warp + masks)", &mut prepare),
        ("measure (sliding windows)", &mut measure),
        ("measure (prior band)", &mut measure_prior),
        ("draw", &mut draw),
        ("all (prepare + windows + draw)", &mut all),
    ];
    for (name, f) in stages {
        f();
        let (c0, t0) = (cpu_seconds(), std::time::Instant::now());
        for _ in 0..N {
            f();
        }
        let (cpu, wall) = (cpu_seconds() - c0, t0.elapsed().as_secs_f64());
        println!(
            "{name}: {:.3} ms CPU, {:.3} ms wall per frame ({N} frames)",
            1e3 * cpu / N as f64,
            1e3 * wall / N as f64
        );
    }
    Ok(())
}
