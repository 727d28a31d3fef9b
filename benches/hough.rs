//! The straight-lane detector against `imageproc`, on the working plane of a real 1280x720 frame
//! (the region of interest of `straight_lines1.jpg`, averaged 2x2: 640x~170 px): Canny (ours,
//! integer, caller-owned buffers vs `imageproc::edges::canny`, f32, allocating) and line
//! finding (our progressive probabilistic Hough, which returns segments, vs
//! `imageproc::hough::detect_lines`, the standard transform, which returns infinite lines).
//! Setup prints how far the two Canny edge maps agree. Run with `cargo bench --bench hough`.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};

use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::hough::{HoughBuffers, HoughConfig, HoughDetector};
use lanetrack::lane::still::yuv420_from_rgb;
use lanetrack_core::internals::{canny, CannyScratch, EDGE};
use lanetrack_core::internals::{segments, PhtParams, PhtScratch};

fn bench(c: &mut Criterion) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/test_images/straight_lines1.jpg");
    let img = image::open(&p).expect("test image").to_rgb8();
    let color = ColorInfo {
        matrix: Matrix::Bt601,
        full_range: true,
    };
    let frame = yuv420_from_rgb(&img, color);
    let cfg = HoughConfig::default();
    let det = HoughDetector::new(&cfg, frame.width, frame.height).expect("detector");
    let mut buf = HoughBuffers::default();
    let m = det.detect(&frame.y, &mut buf);
    assert!(m.detected, "bench frame must be detected");
    let (w, h) = (det.work_w, det.work_h);
    let gray = buf.gray.clone();
    let gray_img = image::GrayImage::from_raw(w as u32, h as u32, gray.clone()).expect("plane");
    let (lo, hi) = (cfg.canny_low as u16, cfg.canny_high as u16);

    // Quality: how many of each map's edge pixels have an edge of the other within 1 px.
    let mut ours = Vec::new();
    canny(&gray, w, h, lo, hi, &mut CannyScratch::default(), &mut ours);
    let theirs = imageproc::edges::canny(&gray_img, 50.0, 120.0).into_raw();
    let near = |a: &[u8], b: &[u8]| {
        let (mut n, mut hit) = (0usize, 0usize);
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                if a[y * w + x] == 0 {
                    continue;
                }
                n += 1;
                let found = (y - 1..=y + 1).any(|yy| (x - 1..=x + 1).any(|xx| b[yy * w + xx] != 0));
                hit += found as usize;
            }
        }
        (n, hit as f64 / n.max(1) as f64)
    };
    let (n_ours, a) = near(&ours, &theirs);
    let (n_theirs, b) = near(&theirs, &ours);
    eprintln!(
        "canny on the {w}x{h} working plane: ours {n_ours} edge px ({:.0} % near imageproc's), \
         imageproc (50, 120, L2) {n_theirs} px ({:.0} % near ours)",
        a * 100.0,
        b * 100.0
    );

    let params = PhtParams::new(cfg.min_lean_deg, cfg.max_lean_deg, cfg.hough_votes, 9.0, 11);
    let mut g = c.benchmark_group("hough_working_plane");
    let mut scratch = CannyScratch::default();
    let mut edges = Vec::new();
    g.bench_function("canny (ours)", |bch| {
        bch.iter(|| canny(&gray, w, h, lo, hi, &mut scratch, &mut edges))
    });
    g.bench_function("canny (imageproc)", |bch| {
        bch.iter(|| imageproc::edges::canny(&gray_img, 50.0, 120.0))
    });
    let mut pht = PhtScratch::default();
    let mut segs = Vec::new();
    g.bench_function("probabilistic hough (ours)", |bch| {
        bch.iter(|| segments(&ours, None, w, h, &params, &mut pht, &mut segs))
    });
    let mut angles = Vec::new();
    canny(&gray, w, h, lo, hi, &mut scratch, &mut edges);
    lanetrack_core::internals::normal_angles(&edges, w, &scratch, &mut angles);
    g.bench_function(
        "probabilistic hough, gradient-restricted votes (ours, as used)",
        |bch| {
            bch.iter(|| {
                lanetrack_core::internals::normal_angles(&edges, w, &scratch, &mut angles);
                segments(&edges, Some(&angles), w, h, &params, &mut pht, &mut segs)
            })
        },
    );
    let edge_img = image::GrayImage::from_raw(
        w as u32,
        h as u32,
        ours.iter()
            .map(|&e| if e == EDGE { 255 } else { 0 })
            .collect(),
    )
    .expect("edges");
    let opts = imageproc::hough::LineDetectionOptions {
        vote_threshold: 40,
        suppression_radius: 8,
    };
    g.bench_function("standard hough (imageproc)", |bch| {
        bch.iter(|| imageproc::hough::detect_lines(&edge_img, opts))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
