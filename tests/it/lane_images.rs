//! The lane stages on Udacity's eight test stills, with Udacity's camera model: the drawn lane
//! must lie on the painted lines, located independently of the library's masks; and the same
//! stills darkened and shaded by the ffmpeg CLI (dusk, night, hard shadows), checked against the
//! paint of the original still.

use std::path::Path;

use lanetrack::camera::CameraModel;
use lanetrack::color::{ColorInfo, Matrix};
use lanetrack::eval::paint::{check_rows, UDACITY_STILLS};
use lanetrack::frame::Yuv420;
use lanetrack::lane::still::{rgb_from_yuv420, yuv420_from_rgb};
use lanetrack::lane::warp::undistort_remap;
use lanetrack::lane::{fit_x, BirdsEyeBuffers, LaneConfig, LaneFinder, LaneMeasurement};
use lanetrack::Yuv420Remap;

/// The Udacity camera's published OpenCV calibration (the synthetic generator's default too).
static UDACITY: std::sync::LazyLock<CameraModel> =
    std::sync::LazyLock::new(lanetrack::synth::udacity_camera);

const FULL: ColorInfo = ColorInfo {
    matrix: Matrix::Bt601,
    full_range: true,
};

/// How far (px, undistorted frame) the drawn line may be from the painted one.
const TOLERANCE_PX: f64 = 25.0;
/// The same bound in bad light, 5 px looser: lost contrast may cost a few pixels (test1 sits at
/// 25.0 px on its clean still already), never a line on the wrong paint.
const BAD_LIGHT_TOLERANCE_PX: f64 = 30.0;

fn load(name: &str) -> Yuv420 {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/test_images/{name}.jpg"));
    let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    yuv420_from_rgb(&img.to_rgb8(), FULL)
}

fn measure(finder: &LaneFinder, frame: &Yuv420) -> LaneMeasurement {
    let mut b = BirdsEyeBuffers::default();
    finder.prepare(frame, &mut b);
    finder.measure(&b, None)
}

#[test]
fn drawn_lane_lies_on_the_painted_lines() {
    let finder = LaneFinder::new(&LaneConfig::default(), 1280, 720, Some(&*UDACITY)).unwrap();
    let undistort = undistort_remap(Some(&*UDACITY), 1280, 720).unwrap();
    let mut failures = Vec::new();
    for name in UDACITY_STILLS {
        let frame = load(name);
        let m = measure(&finder, &frame);
        let bottom = (finder.warp.height - 1) as f64;
        println!(
            "{name}: detected {} radius {:.0} m offset {:+.3} m width {:.2} m px {}/{} {:?} x(top,bottom) L {:.1},{:.1} R {:.1},{:.1}",
            m.detected, m.radius_m, m.offset_m, m.lane_width_m, m.pixels.left, m.pixels.right, m.reason,
            fit_x(&m.fit.left, 0.0), fit_x(&m.fit.left, bottom), fit_x(&m.fit.right, 0.0), fit_x(&m.fit.right, bottom)
        );
        if !m.detected {
            failures.push(format!("{name}: not detected: {:?}", m.reason));
            continue;
        }
        let (checked, worst, errors) = paint_errors(&finder, &undistort, &frame, &m, TOLERANCE_PX);
        failures.extend(errors.into_iter().map(|e| format!("{name} {e}")));
        println!("{name}: rows checked {checked:?}, largest error left/right {worst:.1?} px");
        if checked[0] < 10 || checked[1] < 4 {
            failures.push(format!(
                "{name}: painted lines found on too few rows {checked:?}"
            ));
        }
        if name.starts_with("straight") {
            if m.radius_m <= 2000.0 {
                failures.push(format!("{name}: radius {:.0} m (want > 2 km)", m.radius_m));
            }
            if m.offset_m.abs() >= 0.3 {
                failures.push(format!(
                    "{name}: offset {:.3} m (want |.| < 0.3)",
                    m.offset_m
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The drawn lines of `m` against the paint of `reference` (undistorted; located by colour alone
/// with `lanetrack::eval::paint`, independently of the library's adaptive masks) on rows
/// 500..=685: rows checked per line, the largest error per line, and each row off by more
/// than `tolerance_px`.
fn paint_errors(
    finder: &LaneFinder,
    undistort: &Yuv420Remap,
    reference: &Yuv420,
    m: &LaneMeasurement,
    tolerance_px: f64,
) -> ([usize; 2], [f64; 2], Vec<String>) {
    let mut und = reference.clone();
    undistort.apply(reference, &mut und);
    let rgb = rgb_from_yuv420(&und);
    let mut checked = [0; 2];
    let mut worst = [0.0f64; 2];
    let mut errors = Vec::new();
    for c in check_rows(
        finder,
        [&m.fit.left, &m.fit.right],
        &rgb,
        (500..=685).step_by(5),
    ) {
        checked[c.line] += 1;
        worst[c.line] = worst[c.line].max(c.error());
        if c.error() > tolerance_px {
            errors.push(format!(
                "row {} {} line: drawn at {:.0}, paint at {:.0}",
                c.row,
                ["left", "right"][c.line],
                c.drawn,
                c.paint
            ));
        }
    }
    (checked, worst, errors)
}

/// `name` from assets/test_images through the ffmpeg CLI filter `filter`, as a JPEG again.
fn filtered(name: &str, filter: &str, dir: &Path) -> Yuv420 {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/test_images/{name}.jpg"));
    let out = dir.join(format!("{name}.jpg"));
    crate::common::ffmpeg(&[
        "-i",
        src.to_str().unwrap(),
        "-vf",
        filter,
        "-q:v",
        "2",
        out.to_str().unwrap(),
    ]);
    let img = image::open(&out).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    yuv420_from_rgb(&img.to_rgb8(), FULL)
}

/// Every channel multiplied by `gain` where `dark` (an ffmpeg expression in X, Y, W, H) holds.
fn shade(dark: &str, gain: f64) -> String {
    let c = |ch: &str| format!("{ch}='{ch}(X,Y)*if({dark},{gain},1)'");
    format!("geq={}:{}:{}", c("r"), c("g"), c("b"))
}

/// Bad light made from real frames: the eight stills darkened to dusk (30 % of the light) and
/// to night (a gamma of 1.8 at half the light: the asphalt near black, the paint still grey),
/// and with a hard shadow over the left half or across the road near the car. On every one the
/// lane is found, on the original still's paint within [`BAD_LIGHT_TOLERANCE_PX`] on every
/// checked row. (Before the light adaptation kept the colours' saturation and lifted only the
/// shade, test5 at dusk was drawn 49 px off.)
#[test]
fn dark_and_shaded_stills_keep_their_lane() {
    let finder = LaneFinder::new(&LaneConfig::default(), 1280, 720, Some(&*UDACITY)).unwrap();
    let undistort = undistort_remap(Some(&*UDACITY), 1280, 720).unwrap();
    let night = "lutrgb=r='pow(val/255,1.8)*127':g='pow(val/255,1.8)*127':b='pow(val/255,1.8)*127'";
    let cases = [
        ("dusk", "lutrgb=r=val*0.3:g=val*0.3:b=val*0.3".to_string()),
        ("night", night.to_string()),
        ("left half in shadow", shade("lt(X,W/2)", 0.35)),
        ("shadow across the road", shade("between(Y,560,640)", 0.35)),
    ];
    let dir = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for (case, filter) in &cases {
        for name in UDACITY_STILLS {
            let frame = filtered(name, filter, dir.path());
            let m = measure(&finder, &frame);
            if !m.detected {
                failures.push(format!("{case}, {name}: not detected: {:?}", m.reason));
                continue;
            }
            let (checked, worst, errors) =
                paint_errors(&finder, &undistort, &load(name), &m, BAD_LIGHT_TOLERANCE_PX);
            println!("{case}, {name}: rows {checked:?}, largest error {worst:.1?} px");
            failures.extend(errors.into_iter().map(|e| format!("{case}, {name}: {e}")));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn straight_lines1_warps_to_parallel_lines() {
    let finder = LaneFinder::new(&LaneConfig::default(), 1280, 720, Some(&*UDACITY)).unwrap();
    let m = measure(&finder, &load("straight_lines1"));
    assert!(m.detected, "{:?}", m.reason);
    let h = (finder.warp.height - 1) as f64;
    let top = (fit_x(&m.fit.right, 0.0) - fit_x(&m.fit.left, 0.0)) * finder.scale.xm;
    let bottom = (fit_x(&m.fit.right, h) - fit_x(&m.fit.left, h)) * finder.scale.xm;
    assert!(
        (top - bottom).abs() < 0.15,
        "width top {top:.2} m, bottom {bottom:.2} m"
    );
    for f in [m.fit.left, m.fit.right] {
        let drift = (fit_x(&f, 0.0) - fit_x(&f, h)).abs() * finder.scale.xm;
        assert!(drift < 0.15, "line leans by {drift:.2} m over the view");
    }
}

#[test]
fn bad_frames_are_not_detected() {
    let finder = LaneFinder::new(&LaneConfig::default(), 1280, 720, Some(&*UDACITY)).unwrap();
    let mut frames = Vec::new();
    for y in [0u8, 255] {
        let mut f = Yuv420::new(1280, 720, FULL);
        f.y.fill(y);
        frames.push(("uniform", f));
    }
    // Road texture without paint: mid grey with deterministic noise.
    let mut noise = Yuv420::new(1280, 720, FULL);
    let mut s = 12345u32;
    for p in noise.y.iter_mut() {
        s = s.wrapping_mul(1_103_515_245).wrapping_add(12345);
        *p = 90 + ((s >> 16) % 24) as u8;
    }
    frames.push(("noise", noise));
    // One line only: the right half of a real picture painted over with asphalt.
    let mut one = load("straight_lines1");
    let cw = one.chroma_width();
    for y in 0..720 {
        one.y[y * 1280 + 640..(y + 1) * 1280].fill(95);
    }
    for y in 0..360 {
        one.u[y * cw + 320..(y + 1) * cw].fill(128);
        one.v[y * cw + 320..(y + 1) * cw].fill(128);
    }
    frames.push(("one line", one));
    for (name, f) in &frames {
        let m = measure(&finder, f);
        assert!(!m.detected, "{name}: {m:?}");
        let mut b = BirdsEyeBuffers::default();
        finder.prepare(f, &mut b);
        let prior = Some(lanetrack::track::PerSide::new(
            [0.0, 0.0, 100.0],
            [0.0, 0.0, 300.0],
        ));
        assert!(!finder.measure(&b, prior).detected, "{name} with prior");
        // Drawing a rejected measurement is a no-op, not a panic.
        let mut out = f.clone();
        lanetrack::overlay::draw_measurement(&mut out, &finder, &m);
        assert_eq!(&out, f);
    }
}
