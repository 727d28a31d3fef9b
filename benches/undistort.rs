//! Per-frame cost of undistorting a 1280x720 Yuv420 frame with a prebuilt table
//! (target: ≤ 2 ms on one core).
//!
//! Measured on the shared 2-core CI-class VM while other benches ran (load 3–8): 2.5–2.6 ms
//! for `RemapTable::apply` as it stands. Variants tried, each alternated with the original
//! in the same run, none faster: 6-byte entries in two arrays (1/128 weights) plus one pass
//! for U and V together; one multiply per lerp (`a·256 + (b−a)·f`); two lerps per multiply
//! (SWAR); unchecked `unsafe` reads; a gather-then-weight split in blocks of 32/64 (2x
//! slower). For scale: a bare byte gather through a `u32` table of the same length costs
//! ~1 ms, and a nearest-neighbour pass over this table ~2.1 ms, so the loop is bound by its
//! loads, not the arithmetic; what is left is fewer bytes per entry or a second core.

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
