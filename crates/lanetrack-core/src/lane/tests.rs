use super::stripe::stripe_contrast;
use super::*;
use crate::color::Matrix;

const FULL: ColorInfo = ColorInfo {
    matrix: Matrix::Bt601,
    full_range: true,
};

fn finder() -> LaneFinder {
    LaneFinder::new(&LaneConfig::default(), 320, 180, None).unwrap()
}

#[test]
fn the_car_row_is_where_the_warp_puts_the_road_under_the_camera() {
    // A level camera 1.35 m up: the view's near edge (95 % of the height) is
    // fy·1.35 / (0.95·h − cy) metres ahead, so the car is that far below the bottom row.
    let cam = crate::synth::udacity_camera();
    let mount = crate::synth::Mount {
        height_m: 1.35,
        pitch_rad: 0.0,
        yaw_rad: 0.0,
    };
    let mut cfg = LaneConfig::default();
    cfg.warp.src = crate::synth::view::Projector::new(&cam, &mount)
        .warp_source(cfg.warp.lane_width_m, cfg.warp.view_length_m)
        .unwrap();
    let (w, h) = (cam.image_width as usize, cam.image_height as usize);
    let f = LaneFinder::new(&cfg, w, h, Some(&cam)).unwrap();
    let near_m = cam.fy * 1.35 / (0.95 * h as f64 - cam.cy);
    let got_m = (f.scale.y_camera - f.scale.y_car) * f.scale.ym;
    // 0.5 %: the warp maps the view length onto rows 0..=h-1 but `ym` divides it by h rows
    // (a 0.2 % difference at 480 rows, shared by every distance along the view).
    assert!(
        (got_m - near_m).abs() < 0.005 * near_m,
        "{got_m} m vs {near_m} m"
    );
    // Lines that diverge towards the horizon are no view of the road from above it: the
    // measurements stay at the bottom row.
    let mut odd = LaneConfig::default();
    odd.warp.src = [[0.3, 0.6], [0.7, 0.6], [0.55, 0.95], [0.45, 0.95]];
    let f = LaneFinder::new(&odd, w, h, None).unwrap();
    assert_eq!(f.scale.y_camera, f.scale.y_car);
}

fn uniform(y: u8) -> Yuv420 {
    let mut f = Yuv420::new(320, 180, FULL);
    f.y.fill(y);
    f
}

#[test]
fn blank_frames_are_not_detected() {
    let lf = finder();
    let mut b = BirdsEyeBuffers::default();
    for y in [0, 128, 255] {
        lf.prepare(&uniform(y), &mut b);
        let m = lf.measure(&b, None);
        assert!(!m.detected);
        assert!(m.reason.is_some());
        let prior = crate::track::PerSide::new([0.0, 0.0, 100.0], [0.0, 0.0, 300.0]);
        let m = lf.measure(&b, Some(prior));
        assert!(!m.detected);
    }
}

#[test]
fn tiny_frames_are_an_error() {
    assert!(LaneFinder::new(&LaneConfig::default(), 8, 8, None).is_err());
}

#[test]
fn rejection_messages_carry_values() {
    let r = Rejection::LaneWidth {
        width_m: 1.234,
        min: 2.6,
        max: 4.8,
    };
    assert_eq!(r.to_string(), "lane width 1.23 m (expected 2.6 ..= 4.8)");
}

/// A 400x480 mask with `on` set where `paint(x, y)` says.
fn mask(paint: impl Fn(usize, usize) -> bool) -> Masks {
    let (w, h) = (400, 480);
    let mut combined = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            if paint(x, y) {
                combined[y * w + x] = 255;
            }
        }
    }
    Masks {
        width: w,
        height: h,
        combined,
        ..Masks::default()
    }
}

#[test]
fn a_painted_stripe_is_dense_on_the_line_and_empty_beside_it() {
    let xm = 0.01; // 1 cm a pixel: the 15 cm line is 15 px wide
    let fit = [0.0, 0.0, 100.0];
    let solid = mask(|x, _| (93..108).contains(&x));
    assert!(stripe_contrast(&solid, &fit, xm) > 20.0);
    // A dashed line: 3 m on, 9 m off (here 160 rows of 480 lit): still a stripe.
    let dashed = mask(|x, y| (93..108).contains(&x) && y % 480 < 160);
    assert!(stripe_contrast(&dashed, &fit, xm) > 10.0);
}

#[test]
fn noise_or_a_wide_blob_is_not_a_stripe() {
    let xm = 0.01;
    let fit = [0.0, 0.0, 200.0];
    // Every fifth pixel lit, scattered: as dense beside the "line" as on it.
    let mut rng = crate::synth::noise::SplitMix64::new(7);
    let lit: Vec<bool> = (0..400 * 480).map(|_| rng.next_f64() < 0.2).collect();
    let noise = mask(|x, y| lit[y * 400 + x]);
    let c = stripe_contrast(&noise, &fit, xm);
    assert!(c < 2.0, "noise scored {c}");
    // A blurred blob two metres wide fills the bands beside the line as much as the line.
    let blob = mask(|x, _| (100..300).contains(&x));
    let c = stripe_contrast(&blob, &fit, xm);
    assert!(c < 2.0, "a wide blob scored {c}");
}
