//! All lane stages on a real 1280x720 frame: warp + masks, search + fit + checks + geometry,
//! the report's points (the lines followed past the view), drawing, and the whole chain; the straight-lane detector (`--detector hough`) per frame on the
//! same frame, for the ratio; the stages at 1920x1080; and the RGB round trip the YUV-domain
//! design avoids; and the light-adaptation steps (`[masks] gamma`, `dehaze`, `clahe`,
//! `percentile_thresholds`) each forced on and all forced off, against `auto`. Run with
//! `cargo bench --bench lane`.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use lanetrack::camera::CameraModel;
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::hough::{HoughBuffers, HoughConfig, HoughDetector, LinesTracker};
use lanetrack::lane::light::Adaptive;
use lanetrack::lane::still::yuv420_from_rgb;
use lanetrack::lane::{BirdsEyeBuffers, LaneConfig, LaneFinder};
use lanetrack::overlay::draw_line;

/// The Udacity camera's published OpenCV calibration (the synthetic generator's default too).
static UDACITY: std::sync::LazyLock<CameraModel> =
    std::sync::LazyLock::new(lanetrack::synth::udacity_camera);

fn bench(c: &mut Criterion) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/test_images/test1.jpg");
    let img = image::open(&p).expect("test image").to_rgb8();
    let color = ColorInfo {
        matrix: Matrix::Bt601,
        full_range: true,
    };
    let frame = yuv420_from_rgb(&img, color);
    let finder =
        LaneFinder::new(&LaneConfig::default(), 1280, 720, Some(&*UDACITY)).expect("finder");
    let mut buffers = BirdsEyeBuffers::default();
    finder.prepare(&frame, &mut buffers);
    let meas = finder.measure(&buffers, None);
    assert!(
        meas.detected,
        "bench frame must be detected: {:?}",
        meas.reason
    );
    let mut out = frame.clone();

    let mut g = c.benchmark_group("lane_1280x720");
    // Pixels of the input frame per second (criterion prints it beside the time).
    g.throughput(Throughput::Elements(1280 * 720));
    g.bench_function("warp", |b| {
        b.iter(|| finder.warp.remap.apply(&frame, &mut buffers.view))
    });
    g.bench_function("prepare (warp+masks)", |b| {
        b.iter(|| finder.prepare(&frame, &mut buffers))
    });
    g.bench_function("measure (windows)", |b| {
        b.iter(|| finder.measure(&buffers, None))
    });
    g.bench_function("measure (prior)", |b| {
        b.iter(|| finder.measure(&buffers, meas.fits()))
    });
    // The report's points of both lines, followed in the picture past the view's far edge.
    let rows = lanetrack::report::h_samples(720);
    g.bench_function("report points (both lines, followed past the view)", |b| {
        b.iter(|| {
            [meas.fit.left, meas.fit.right].map(|fit| finder.line_points(&buffers, &fit, &rows))
        })
    });
    g.bench_function("draw", |b| {
        b.iter(|| lanetrack::overlay::draw_measurement(&mut out, &finder, &meas))
    });
    // Where the masks run: on the bird's-eye view (as the pipeline does) or on the whole
    // undistorted frame (the other option the lane-finding issue names), same kernels and
    // thresholds. Only the cost is compared here; `examples/mask_domain.rs` compares the
    // quality, with windows re-derived per band of rows for the perspective frame.
    {
        use lanetrack::lane::masks::{compute_masks, MaskParams, MaskScratch, Masks};
        let cfg = LaneConfig::default();
        let params = MaskParams::new(&cfg.masks, cfg.warp.xm_per_px());
        let (mut m, mut s) = (Masks::default(), MaskScratch::default());
        g.bench_function("masks on the bird's-eye view (400x480)", |b| {
            b.iter(|| compute_masks(&buffers.view, &params, &mut m, &mut s))
        });
        g.bench_function("masks on the whole frame (1280x720)", |b| {
            b.iter(|| compute_masks(&frame, &params, &mut m, &mut s))
        });
    }
    g.bench_function("all (prepare+windows+draw)", |b| {
        b.iter(|| {
            finder.prepare(&frame, &mut buffers);
            let m = finder.measure(&buffers, None);
            lanetrack::overlay::draw_measurement(&mut out, &finder, &m);
            m
        })
    });
    // Both detectors' whole per-frame work on a straight road, where both find the lane (the
    // straight-lane detector is not meant for test1's curve): the ratio the hough issue asks for.
    let sp = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/test_images/straight_lines1.jpg");
    let straight = yuv420_from_rgb(&image::open(&sp).expect("straight").to_rgb8(), color);
    finder.prepare(&straight, &mut buffers);
    assert!(
        finder.measure(&buffers, None).detected,
        "birdseye on straight_lines1"
    );
    g.bench_function("straight: birdseye all (prepare+windows+draw)", |b| {
        b.iter(|| {
            finder.prepare(&straight, &mut buffers);
            let m = finder.measure(&buffers, None);
            lanetrack::overlay::draw_measurement(&mut out, &finder, &m);
            m
        })
    });
    let frame = straight;
    let hough = HoughDetector::new(&HoughConfig::default(), 1280, 720).expect("hough");
    let mut hb = HoughBuffers::default();
    assert!(
        hough.detect(&frame.y, &mut hb).detected,
        "hough on straight_lines1"
    );
    let mut tracker = LinesTracker::new(hough.roi_rows().1, 720, 13.8, 0.5);
    let mut t = 0.0;
    let red = frame.color.yuv_from_rgb(lanetrack::color::Rgb(255, 0, 0));
    g.bench_function("straight: hough all (detect+track+draw)", |b| {
        b.iter(|| {
            let m = hough.detect(&frame.y, &mut hb);
            t += 0.04;
            let o = tracker.step(t, [m.lines.left, m.lines.right], m.detected);
            for l in [o.left, o.right].into_iter().flatten() {
                draw_line(&mut out, &l, 460.0, 670.0, 4.0, red, 200);
            }
            o
        })
    });
    g.finish();
    light_steps(c, &frame);
    full_hd(c, &img, color);
    colour_conversion(c, &img, color);
}

/// The whole lane work of one frame (prepare + windows) with each light-adaptation step forced
/// on, all forced off, and `auto` (which on this sunny frame runs none: its cost is the sampled
/// histogram that decides).
fn light_steps(c: &mut Criterion, frame: &lanetrack::frame::Yuv420) {
    let mut g = c.benchmark_group("lane_light_1280x720");
    g.throughput(Throughput::Elements(1280 * 720));
    let off = |mut cfg: LaneConfig| {
        let m = &mut cfg.masks;
        (m.gamma, m.dehaze, m.clahe, m.percentile_thresholds) =
            (Adaptive::Off, Adaptive::Off, Adaptive::Off, Adaptive::Off);
        cfg
    };
    // Each case names a setting of the light steps and how to apply it.
    type Setting = (&'static str, fn(&mut LaneConfig));
    let cases: [Setting; 6] = [
        ("auto", |c| *c = LaneConfig::default()),
        ("all off", |_| {}),
        ("gamma on", |c| c.masks.gamma = Adaptive::On),
        ("dehaze on", |c| c.masks.dehaze = Adaptive::On),
        ("clahe on", |c| c.masks.clahe = Adaptive::On),
        ("percentile thresholds on", |c| {
            c.masks.percentile_thresholds = Adaptive::On
        }),
    ];
    // A forced step is a no-op where its curve is the identity (gamma on a lit frame), so each
    // case also runs on the same frame at dusk (30 % of the light, colours kept), where the
    // `auto` steps fire.
    let mut dusk = frame.clone();
    dusk.y
        .iter_mut()
        .for_each(|v| *v = (f32::from(*v) * 0.3) as u8);
    for c in dusk.u.iter_mut().chain(dusk.v.iter_mut()) {
        *c = (128.0 + (f32::from(*c) - 128.0) * 0.3) as u8;
    }
    for (light, picture) in [("lit", frame), ("dusk", &dusk)] {
        for (name, set) in cases {
            let mut cfg = off(LaneConfig::default());
            set(&mut cfg);
            let finder = LaneFinder::new(&cfg, 1280, 720, Some(&*UDACITY)).expect("finder");
            let mut buffers = BirdsEyeBuffers::default();
            g.bench_function(format!("prepare+windows, {light}, {name}"), |b| {
                b.iter(|| {
                    finder.prepare(picture, &mut buffers);
                    finder.measure(&buffers, None)
                })
            });
        }
    }
    g.finish();
}

/// The same lane stages on a 1920x1080 frame (test1 scaled up; no lens model, since the bundled
/// calibration is for 1280x720): the bird's-eye view keeps its size, so only the warp's reads
/// grow with the input.
fn full_hd(c: &mut Criterion, img: &image::RgbImage, color: ColorInfo) {
    let big = image::imageops::resize(img, 1920, 1080, image::imageops::FilterType::Triangle);
    let frame = yuv420_from_rgb(&big, color);
    let finder = LaneFinder::new(&LaneConfig::default(), 1920, 1080, None).expect("finder");
    let mut buffers = BirdsEyeBuffers::default();
    let mut out = frame.clone();
    let mut g = c.benchmark_group("lane_1920x1080");
    g.throughput(Throughput::Elements(1920 * 1080));
    g.bench_function("warp", |b| {
        b.iter(|| finder.warp.remap.apply(&frame, &mut buffers.view))
    });
    g.bench_function("all (prepare+windows+draw)", |b| {
        b.iter(|| {
            finder.prepare(&frame, &mut buffers);
            let m = finder.measure(&buffers, None);
            lanetrack::overlay::draw_measurement(&mut out, &finder, &m);
            m
        })
    });
    g.finish();
}

/// What working in YUV saves: the RGB round trip an RGB/HLS pipeline pays on every frame
/// (lanetrack converts only stills and drawing colours; the masks read U and V through a table).
fn colour_conversion(c: &mut Criterion, img: &image::RgbImage, color: ColorInfo) {
    let frame = yuv420_from_rgb(img, color);
    let mut g = c.benchmark_group("colour_1280x720");
    g.throughput(Throughput::Elements(1280 * 720));
    g.bench_function("rgb_from_yuv420", |b| {
        b.iter(|| lanetrack::lane::still::rgb_from_yuv420(&frame))
    });
    g.bench_function("yuv420_from_rgb", |b| {
        b.iter(|| yuv420_from_rgb(img, color))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
