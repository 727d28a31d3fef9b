//! Per-frame cost of undistorting a 1280x720 Yuv420 frame with a prebuilt table
//! (target: ≤ 2 ms on one core).

use criterion::{criterion_group, criterion_main, Criterion};
use lanetrack::camera::{undistort_remap, CameraModel};
use lanetrack::color::ColorInfo;
use lanetrack::frame::Yuv420;

fn bench_undistort(c: &mut Criterion) {
    let camera = CameraModel {
        k1: -0.247,
        k2: -0.025,
        p1: -0.0007,
        p2: 0.0001,
        k3: 0.011,
        ..CameraModel::pinhole(1156.5, 1151.3, 671.3, 389.2, 1280, 720)
    };
    let table = undistort_remap(&camera);
    let mut src = Yuv420::new(1280, 720, ColorInfo::default());
    for (i, p) in src.y.iter_mut().enumerate() {
        *p = (i * 31 % 251) as u8;
    }
    let mut dst = Yuv420::new(1280, 720, ColorInfo::default());
    c.bench_function("undistort_1280x720_yuv420", |b| {
        b.iter(|| table.apply(std::hint::black_box(&src), &mut dst))
    });
    c.bench_function("build_undistort_table_1280x720", |b| {
        b.iter(|| undistort_remap(std::hint::black_box(&camera)))
    });
}

criterion_group!(benches, bench_undistort);
criterion_main!(benches);
