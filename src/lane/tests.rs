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
        let m = lf.measure(&b, Some(([0.0, 0.0, 100.0], [0.0, 0.0, 300.0])));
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
