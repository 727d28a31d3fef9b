//! Per-frame cost of undistorting a real Yuv420 frame with a prebuilt table, at 1280x720
//! (target: ≤ 2 ms on one core) and 1920x1080, for both table representations side by side:
//! the coarse grid the pipeline uses for smooth maps and the per-pixel table it falls back to.
//!
//! Variants of the per-pixel table's inner loop did not pay (docs/benchmarks.md, "Tried and
//! rejected"): the loop is bound by streaming the table (an 8-byte entry per pixel), not by
//! arithmetic. The grid removes that stream (a few KB of nodes, interpolated per pixel).

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lanetrack::camera::{udacity_reference, CameraModel};
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::frame::Yuv420;
use lanetrack::lane::still::yuv420_from_rgb;
use lanetrack::Yuv420Remap;

fn real_frame(w: u32, h: u32) -> Yuv420 {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/test_images/test1.jpg");
    let img = image::open(&p).expect("test image").to_rgb8();
    let img = if (img.width(), img.height()) == (w, h) {
        img
    } else {
        image::imageops::resize(&img, w, h, image::imageops::FilterType::Triangle)
    };
    let color = ColorInfo {
        matrix: Matrix::Bt601,
        full_range: true,
    };
    yuv420_from_rgb(&img, color)
}

/// The undistortion remap in either representation (the library picks the grid by itself).
fn remap(camera: &CameraModel, exact: bool) -> Yuv420Remap {
    let (w, h) = (camera.image_width as usize, camera.image_height as usize);
    let map = |x, y| camera.distort_pixel(x, y);
    if exact {
        Yuv420Remap::exact_from_fn(w, h, w, h, map)
    } else {
        Yuv420Remap::from_fn(w, h, w, h, map)
    }
}

fn bench_undistort(c: &mut Criterion) {
    for (w, h) in [(1280u32, 720u32), (1920, 1080)] {
        let camera = udacity_reference()
            .scaled_to(w, h)
            .expect("same aspect ratio")
            .0;
        let src = real_frame(w, h);
        let mut dst = Yuv420::new(w as usize, h as usize, src.color);
        let mut g = c.benchmark_group(format!("undistort_{w}x{h}"));
        g.throughput(Throughput::Elements(u64::from(w * h)));
        for (name, exact) in [("grid", false), ("per-pixel table", true)] {
            let table = remap(&camera, exact);
            if !exact && !table.luma.is_grid() {
                eprintln!("no AVX2 here: the library uses the per-pixel table for both");
            }
            g.bench_function(name, |b| {
                b.iter(|| table.apply(std::hint::black_box(&src), &mut dst))
            });
        }
        g.sample_size(10);
        g.bench_function("build (once per video)", |b| {
            b.iter(|| lanetrack::camera::undistort_remap(std::hint::black_box(&camera)))
        });
        g.finish();
    }
}

criterion_group!(benches, bench_undistort);
criterion_main!(benches);
