//! Per-stage costs of the video plumbing on real 1280x720 footage: decode, encode, overlay text.
//! Run: `cargo bench --bench video`. Figures and machine notes: docs/benchmarks.md.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lanetrack::color::Rgb;
use lanetrack::frame::Yuv420;
use lanetrack::overlay::{fill_rect, TextRenderer};
use lanetrack::video::{EncodeSettings, VideoReader, VideoWriter};

fn sample() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sample.mp4"))
}

/// The first `n` decoded frames of the sample clip.
fn frames(n: usize) -> Vec<Yuv420> {
    let mut r = VideoReader::open(sample()).expect("sample clip");
    let info = r.info().clone();
    let mut out = Vec::new();
    for _ in 0..n {
        let mut f = Yuv420::new(info.width, info.height, info.color);
        if r.next_frame(&mut f, &mut |_| {}).expect("decode").is_none() {
            break;
        }
        out.push(f);
    }
    out
}

fn bench_decode(c: &mut Criterion) {
    let mut g = c.benchmark_group("decode");
    g.sample_size(10);
    let per_iter = 50u64;
    g.throughput(Throughput::Elements(per_iter));
    g.bench_function("h264_720p_50_frames", |b| {
        let mut f = Yuv420::new(1280, 720, Default::default());
        b.iter(|| {
            let mut r = VideoReader::open(sample()).expect("sample");
            for _ in 0..per_iter {
                r.next_frame(&mut f, &mut |_| {}).expect("decode");
            }
        })
    });
    g.finish();
}

fn bench_encode(c: &mut Criterion) {
    let input = frames(50);
    let reader = VideoReader::open(sample()).expect("sample");
    let info = reader.info().clone();
    let dir = std::env::temp_dir().join(format!("lanetrack-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("bench.mp4");
    let mut g = c.benchmark_group("encode");
    g.sample_size(10);
    g.throughput(Throughput::Elements(input.len() as u64));
    let settings = EncodeSettings {
        copy_audio: false,
        ..Default::default()
    };
    g.bench_function("x264_veryfast_720p_50_frames", |b| {
        b.iter(|| {
            let mut w = VideoWriter::create(&out, &out, &info, Some(reader.input()), &settings)
                .expect("writer");
            for (i, f) in input.iter().enumerate() {
                w.write_frame(f, i as i64).expect("encode");
            }
            w.finish().expect("finish");
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

fn bench_overlay(c: &mut Criterion) {
    let mut frame = frames(1).remove(0);
    let text = TextRenderer::new(30.0);
    let white = frame.color.yuv_from_rgb(Rgb(255, 255, 255));
    let dark = frame.color.yuv_from_rgb(Rgb(0, 0, 0));
    let mut g = c.benchmark_group("overlay");
    g.throughput(Throughput::Elements(1));
    g.bench_function("two_text_lines_with_box_720p", |b| {
        b.iter(|| {
            fill_rect(&mut frame, 10, 10, 600, 80, dark, 140);
            text.draw(&mut frame, 20, 14, "Radius of curvature: 1234 m", white);
            text.draw(&mut frame, 20, 50, "Vehicle 0.12 m right of centre", white);
        })
    });
    g.finish();
}

criterion_group!(benches, bench_decode, bench_encode, bench_overlay);
criterion_main!(benches);
