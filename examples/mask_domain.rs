//! Quality of the paint masks computed on the bird's-eye view (what the pipeline does) against
//! the same kernels run on the whole undistorted frame and then warped to the bird's-eye grid.
//!
//! ```sh
//! cargo run --release --example mask_domain                      # the 8 Udacity stills
//! lanetrack synth --tusimple /tmp/md/gentle --scenario gentle --frames 40
//! cargo run --release --example mask_domain -- /tmp/md/gentle    # + TuSimple-format stills
//! ```
//!
//! Fairness: the kernels' side windows are line widths in pixels, so on the perspective frame
//! they are re-derived for each band of 16 rows from that band's scale (frame pixels per
//! bird's-eye pixel across the road at the band's middle row, i.e. `MaskParams::new` with the
//! band's metres per pixel). The full-frame mask is then sampled at the nearest pixel through the
//! same homography the bird's-eye view uses, and both masks go through the same search, fit and
//! checks (`LaneFinder::measure`, no prior). The bird's-eye path resamples the decoded frame once
//! (lens and homography composed); the full-frame path undistorts the frame first (bilinear).

use std::path::{Path, PathBuf};

use lanetrack::camera::CameraModel;
use lanetrack::eval::paint::{check_rows, UDACITY_STILLS};
use lanetrack::eval::stills::read_labels;
use lanetrack::eval::tusimple::{score_lanes, LaneCounts, LaneSet, TusimpleParams};
use lanetrack::frame::Yuv420;
use lanetrack::lane::masks::{compute_masks, MaskParams, MaskScratch, Masks};
use lanetrack::lane::still::{rgb_from_yuv420, yuv420_from_rgb, STILL_COLOR};
use lanetrack::lane::warp::undistort_remap;
use lanetrack::lane::{BirdsEyeBuffers, LaneConfig, LaneFinder, LaneMeasurement, Target};

/// Rows per band of the full frame sharing one set of kernel widths (even: 4:2:0 chroma).
const BAND: usize = 16;
/// Rows copied above and below a band so the kernels' vertical neighbours are real pixels.
const PAD: usize = 2;

/// Masks of the undistorted frame `und`, band by band with kernel widths scaled to the band's
/// line width, warped to `finder`'s bird's-eye grid into `out` (nearest sample).
fn full_frame_masks(finder: &LaneFinder, und: &Yuv420, out: &mut Masks) {
    let (fw, fh) = (und.width, und.height);
    let warp = &finder.warp;
    let (bw, bh) = (warp.width, warp.height);
    let xm = finder.config.warp.xm_per_px();
    let mut full = [
        vec![0u8; fw * fh],
        vec![0u8; fw * fh],
        vec![0u8; fw * fh],
        vec![0u8; fw * fh],
    ];
    // Only the rows the bird's-eye view samples need masks.
    let rows: Vec<f64> = (0..bh)
        .flat_map(|y| [0.0, (bw - 1) as f64].map(move |x| (x, y as f64)))
        .filter_map(|(x, y)| warp.undistorted_from_birdseye.apply(x, y).map(|p| p.1))
        .collect();
    let v_top = (rows.iter().cloned().fold(f64::INFINITY, f64::min).floor() as usize)
        .saturating_sub(1)
        & !1;
    let mut band_masks = Masks::default();
    let mut scratch = MaskScratch::default();
    let centre_u = fw as f64 / 2.0;
    let mut v0 = v_top;
    while v0 < fh {
        let v1 = (v0 + BAND).min(fh);
        // Frame pixels per bird's-eye pixel across the road at the band's middle row.
        let vm = (v0 + v1) as f64 / 2.0;
        let scale = warp
            .birdseye_from_undistorted(centre_u, vm)
            .and_then(|(x, y)| {
                let a = warp.undistorted_from_birdseye.apply(x - 0.5, y)?;
                let b = warp.undistorted_from_birdseye.apply(x + 0.5, y)?;
                Some((b.0 - a.0).abs())
            })
            .filter(|s| s.is_finite() && *s > 1e-3)
            .unwrap_or(1.0);
        let params = MaskParams::new(&finder.config.masks, xm / scale);
        let (p0, p1) = (v0.saturating_sub(PAD), (v1 + PAD).min(fh));
        let band = crop_rows(und, p0, p1);
        compute_masks(&band, &params, &mut band_masks, &mut scratch);
        let srcs = [
            &band_masks.white,
            &band_masks.yellow,
            &band_masks.gradient,
            &band_masks.combined,
        ];
        for (dst, src) in full.iter_mut().zip(srcs) {
            for v in v0..v1 {
                let r = v - p0;
                dst[v * fw..(v + 1) * fw].copy_from_slice(&src[r * fw..(r + 1) * fw]);
            }
        }
        v0 = v1;
    }
    out.width = bw;
    out.height = bh;
    let dsts = [
        &mut out.white,
        &mut out.yellow,
        &mut out.gradient,
        &mut out.combined,
    ];
    for (dst, src) in dsts.into_iter().zip(&full) {
        dst.clear();
        dst.resize(bw * bh, 0);
        for y in 0..bh {
            for x in 0..bw {
                let Some((u, v)) = warp.undistorted_from_birdseye.apply(x as f64, y as f64) else {
                    continue;
                };
                let (u, v) = (u.round(), v.round());
                if u >= 0.0 && v >= 0.0 && (u as usize) < fw && (v as usize) < fh {
                    dst[y * bw + x] = src[v as usize * fw + u as usize];
                }
            }
        }
    }
}

/// Rows `r0..r1` (even bounds) of `f` as a frame of their own.
fn crop_rows(f: &Yuv420, r0: usize, r1: usize) -> Yuv420 {
    let (r0, r1) = (r0 & !1, (r1 + 1) & !1);
    let r1 = r1.min(f.height);
    let mut out = Yuv420::new(f.width, r1 - r0, f.color);
    let w = f.width;
    out.y.copy_from_slice(&f.y[r0 * w..r1 * w]);
    let cw = f.chroma_width();
    let (c0, c1) = (r0 / 2, (r1 - r0).div_ceil(2) + r0 / 2);
    out.u.copy_from_slice(&f.u[c0 * cw..c1 * cw]);
    out.v.copy_from_slice(&f.v[c0 * cw..c1 * cw]);
    out
}

/// Both measurements of one frame: bird's-eye masks, then whole-frame masks.
fn measure_both(
    finder: &LaneFinder,
    undistort: &lanetrack::Yuv420Remap,
    frame: &Yuv420,
) -> (LaneMeasurement, LaneMeasurement, Yuv420) {
    let mut b = BirdsEyeBuffers::default();
    finder.prepare(frame, &mut b);
    let bird = finder.measure(&b, None);
    let mut und = frame.clone();
    undistort.apply(frame, &mut und);
    full_frame_masks(finder, &und, &mut b.masks);
    let full = finder.measure(&b, None);
    (bird, full, und)
}

/// Largest distance (px) between each drawn line and the paint near it over rows 500..=685, as
/// the lane_images test measures it; `None` when not detected.
fn still_errors(
    finder: &LaneFinder,
    m: &LaneMeasurement,
    rgb: &image::RgbImage,
) -> Option<[f64; 2]> {
    let fit = m.fits()?;
    let (l, r) = (fit.left, fit.right);
    let mut worst = [0.0f64; 2];
    for c in check_rows(finder, [&l, &r], rgb, (500..=685).step_by(5)) {
        worst[c.line] = worst[c.line].max(c.error());
    }
    Some(worst)
}

fn fmt_err(e: Option<[f64; 2]>) -> String {
    e.map_or("not detected".into(), |e| {
        format!("{:.1} / {:.1}", e[0], e[1])
    })
}

fn udacity_stills(root: &Path) {
    let cam = lanetrack::synth::udacity_camera();
    let finder = LaneFinder::new(&LaneConfig::default(), 1280, 720, Some(&cam)).expect("finder");
    let undistort = undistort_remap(Some(&cam), 1280, 720).expect("undistort");
    println!(
        "Udacity stills: largest distance drawn line to paint, rows 500..=685 (px, left / right)\n"
    );
    println!("| image | bird's-eye masks | whole-frame masks |");
    println!("|---|---|---|");
    let mut worst = [0.0f64; 2];
    for name in UDACITY_STILLS {
        let p = root.join(format!("assets/test_images/{name}.jpg"));
        let img = image::open(&p).expect("still").to_rgb8();
        let frame = yuv420_from_rgb(&img, STILL_COLOR);
        let (bird, full, und) = measure_both(&finder, &undistort, &frame);
        let rgb = rgb_from_yuv420(&und);
        let (eb, ef) = (
            still_errors(&finder, &bird, &rgb),
            still_errors(&finder, &full, &rgb),
        );
        for (w, e) in worst.iter_mut().zip([eb, ef]) {
            *w = w.max(e.map_or(f64::INFINITY, |e| e[0].max(e[1])));
        }
        println!("| {name} | {} | {} |", fmt_err(eb), fmt_err(ef));
    }
    println!("| worst | {:.1} | {:.1} |\n", worst[0], worst[1]);
}

/// TuSimple-format stills from `lanetrack synth --tusimple DIR`: detection rate and TuSimple
/// accuracy / FP / FN of the two ego lines, for both mask domains.
fn tusimple_dir(dir: &Path) {
    let labels = read_labels(&dir.join("label_data.json")).expect("labels");
    let config = lanetrack::config::Config::load(&dir.join("config.toml"))
        .expect("config")
        .lane;
    let cam = CameraModel::load(&dir.join("camera.toml")).expect("camera");
    let params = TusimpleParams::default();
    let mut setup: Option<(LaneFinder, lanetrack::Yuv420Remap)> = None;
    let mut totals = [LaneCounts::default(); 2];
    let mut detected = [0usize; 2];
    for label in &labels {
        let img = image::open(dir.join(&label.raw_file))
            .expect("still")
            .to_rgb8();
        let frame = yuv420_from_rgb(&img, STILL_COLOR);
        let (finder, undistort) = setup.get_or_insert_with(|| {
            (
                LaneFinder::new(&config, frame.width, frame.height, Some(&cam)).expect("finder"),
                undistort_remap(Some(&cam), frame.width, frame.height).expect("undistort"),
            )
        });
        let (bird, full, _) = measure_both(finder, undistort, &frame);
        let truth = label.ego_lines(img.width());
        for (i, m) in [bird, full].iter().enumerate() {
            let lanes = m.fits().map_or(Vec::new(), |fit| {
                [fit.left, fit.right]
                    .map(|f| {
                        finder
                            .warp
                            .curve_at_rows(Target::Decoded, &f, &label.h_samples)
                    })
                    .to_vec()
            });
            detected[i] += m.detected as usize;
            let pred = LaneSet {
                h_samples: label.h_samples.clone(),
                lanes,
            };
            totals[i].add(&score_lanes(&pred, &truth, &params));
        }
    }
    let n = labels.len() as f64;
    for (i, name) in ["bird's-eye", "whole frame"].iter().enumerate() {
        let (acc, fp, fn_) = totals[i].rates();
        println!(
            "| {} | {name} | {:.3} | {acc:.3} | {fp:.3} | {fn_:.3} |",
            dir.file_name()
                .map_or(String::new(), |s| s.to_string_lossy().into_owned()),
            detected[i] as f64 / n
        );
    }
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    udacity_stills(&root);
    let dirs: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if !dirs.is_empty() {
        println!("Synthetic TuSimple-format stills (no prior: each still measured alone)\n");
        println!("| stills | masks | detection | TuSimple acc | FP | FN |");
        println!("|---|---|---|---|---|---|");
        for d in &dirs {
            tusimple_dir(d);
        }
    }
}
