//! The automatic view on synthetic samples through mounts and lenses of known geometry.

use super::*;
use crate::camera::CameraModel;
use crate::frame::Yuv420;
use crate::stats::median;
use crate::synth::{Generator, Mount, Scenario, SynthConfig};

/// Luma samples of a synthetic `scenario` seen through `camera` at `mount`, every `step`th
/// frame.
fn synth_samples(
    scenario: Scenario,
    camera: CameraModel,
    mount: Mount,
    n: u32,
    step: u32,
) -> (Vec<LumaSample>, usize, usize) {
    let (w, h) = (camera.image_width as usize, camera.image_height as usize);
    let mut cfg = SynthConfig::new(scenario);
    cfg.camera = camera;
    cfg.mount = mount;
    cfg.frames = step * n;
    let g = Generator::new(cfg).unwrap();
    let mut f = Yuv420::new(w, h, g.config().color);
    let samples = (0..n)
        .map(|i| {
            g.render(step * i, &mut f);
            super::super::luma::reduce(&f, g.pts_s(step * i))
        })
        .collect();
    (samples, w, h)
}

/// The view of `samples` with the default warp and line finder.
fn estimate(
    samples: &[LumaSample],
    w: usize,
    h: usize,
    opts: &AutoWarpOptions,
) -> Result<AutoWarp, ViewError> {
    ViewEstimator::new(w, h, &WarpConfig::default(), &HoughConfig::default(), opts).samples(samples)
}

/// Ground distance seen at frame row `y` by a pinhole camera `f`/`cy` at `mount`.
fn ground_distance(mount: &Mount, f: f64, cy: f64, y: f64) -> f64 {
    mount.height_m / (mount.pitch_rad + ((y - cy) / f).atan()).tan()
}

/// The road a view `e` covers in truth, metres: its near and far rows taken to the ground by a
/// pinhole camera `f`/`cy` at `mount`.
fn true_length(e: &AutoWarp, mount: &Mount, f: f64, cy: f64) -> f64 {
    ground_distance(mount, f, cy, e.far_row) - ground_distance(mount, f, cy, e.near_row)
}

/// The truth's vanishing point of a pinhole camera `f`/`cx`/`cy` at `mount`: the car's
/// direction of travel.
fn car_axis(mount: &Mount, f: f64, cx: f64, cy: f64) -> (f64, f64) {
    (
        cx - f * mount.yaw_rad.tan() / mount.pitch_rad.cos(),
        cy - f * mount.pitch_rad.tan(),
    )
}

#[test]
fn a_camera_nobody_tuned_for_gives_its_horizon_bonnet_and_length() {
    // 960x540, f = 800 px, 1.6 m up, tilted 0.05 rad up: not the Udacity mount.
    let (f, cx, cy) = (800.0, 480.0, 270.0);
    let cam = CameraModel::pinhole(f, f, cx, cy, 960, 540);
    let mount = Mount {
        height_m: 1.6,
        pitch_rad: -0.05,
        yaw_rad: 0.0,
    };
    let (samples, w, h) = synth_samples(Scenario::Straight, cam, mount, 24, 10);
    let opts = AutoWarpOptions {
        focal_px: Some(f),
        ..AutoWarpOptions::default()
    };
    let e = estimate(&samples, w, h, &opts).unwrap();
    let horizon = cy - f * mount.pitch_rad.tan();
    let (vx, vy) = e.vanishing_point;
    assert!((vy - horizon).abs() < 6.0, "horizon {vy} vs {horizon}");
    assert!((vx - cx).abs() < 15.0, "vp x {vx}");
    // The synthetic bonnet's top is 94-97 % of the height.
    assert!(
        (0.93 * h as f64..=0.98 * h as f64).contains(&e.bonnet_row),
        "bonnet {}",
        e.bonnet_row
    );
    assert!(e.near_row < e.bonnet_row);
    assert!(e.frames_used >= 12, "{e:?}");
    let truth = true_length(&e, &mount, f, cy);
    let got = e.warp.view_length_m;
    assert!(
        (got - truth).abs() < 0.1 * truth,
        "view length {got:.1} m ({:?}) vs {truth:.1} m",
        e.length_source
    );
}

#[test]
fn a_turned_camera_on_a_bend_is_aligned_with_the_lane_not_the_bend() {
    // 1280x720, f = 1200 px, 1.5 m up, tilted 0.04 rad up and turned 0.02 rad right, on the
    // `gentle` scenario's 1 km left bend (the car weaving in its lane): every sample's lines
    // bend left. One sample every 0.2 s of 5 s, as a run reads a short clip.
    let (f, cx, cy) = (1200.0, 640.0, 360.0);
    let cam = CameraModel::pinhole(f, f, cx, cy, 1280, 720);
    let mount = Mount {
        height_m: 1.5,
        pitch_rad: -0.04,
        yaw_rad: 0.02,
    };
    let (samples, w, h) = synth_samples(Scenario::Gentle, cam, mount, 25, 6);
    let e = estimate(&samples, w, h, &AutoWarpOptions::default()).unwrap();
    // The road's direction with the car pointing along it: the yaw left of the centre.
    let truth = car_axis(&mount, f, cx, cy);
    let (vx, vy) = e.vanishing_point;
    // 3 px of 1200 is 0.0025 rad: a view that far off shears the bird's-eye lines enough to
    // move the tracked radius of this bend by about 15 % (docs/accuracy.md).
    assert!(
        (vx - truth.0).abs() <= 3.0,
        "vp x {vx:.1} vs {:.1}",
        truth.0
    );
    assert!(
        (vy - truth.1).abs() <= 2.0,
        "vp y {vy:.1} vs {:.1}",
        truth.1
    );
    assert!(e.frames_used >= 15, "{e:?}");
    // The samples' own vanishing points, even with each line's near and far pieces
    // extrapolated to the car, still lie round the bend.
    let (base, hough) = (WarpConfig::default(), HoughConfig::default());
    let est = ViewEstimator::new(w, h, &base, &hough, &AutoWarpOptions::default());
    let (own, first) = est.vanishing_points(&samples).unwrap();
    let bent = median(own.iter().flatten().map(|p| p.0));
    assert!(
        bent < truth.0 - 6.0,
        "samples' median {bent:.1} vs {:.1}",
        truth.0
    );
    // The move check's line search handed on to the estimate changes nothing.
    let after = est.samples_after(&samples, first.as_ref());
    assert_eq!(after.unwrap(), e);
}

#[test]
fn frames_without_a_road_say_so() {
    let samples: Vec<LumaSample> = (0..10)
        .map(|i| LumaSample {
            y: vec![60 + i as u8; 640 * 360],
            width: 640,
            height: 360,
            scale: 2.0,
            pts_s: i as f64,
        })
        .collect();
    let e = estimate(&samples, 1280, 720, &AutoWarpOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            ViewError::NoRoad {
                sampled: 10,
                found: 0,
                needed: 3
            }
        ),
        "{e}"
    );
    assert!(e.to_string().starts_with("no road found: 0 of 10"), "{e}");
}

#[test]
fn a_wide_lens_low_on_the_car_has_its_length_from_the_dashes() {
    // 1280x720, f = 800 px (77°), 1.1 m up, level: the view from the bonnet to 5.7 near-edge
    // distances ahead is 15 m, shorter than a dash period and a quarter, so its own rows show
    // no period; the focal length assumed (60°) would make it 21 m.
    let (f, cx, cy) = (800.0, 640.0, 360.0);
    let cam = CameraModel::pinhole(f, f, cx, cy, 1280, 720);
    let mount = Mount {
        height_m: 1.1,
        pitch_rad: 0.0,
        yaw_rad: 0.0,
    };
    let (samples, w, h) = synth_samples(Scenario::Gentle, cam, mount, 24, 6);
    let e = estimate(&samples, w, h, &AutoWarpOptions::default()).unwrap();
    let truth = true_length(&e, &mount, f, cy);
    let got = e.warp.view_length_m;
    assert_eq!(e.length_source, LengthSource::Dashes, "{got:.1} m");
    assert!(
        (got - truth).abs() < 0.1 * truth,
        "view length {got:.1} m vs {truth:.1} m"
    );
}

#[test]
fn a_long_lens_tilted_up_finds_the_road_in_the_bottom_of_the_picture() {
    // 960x540, f = 1600 px (33°), 1.8 m up, tilted 0.08 rad up and turned 0.03 rad right: the
    // horizon at row 398, the bonnet at 507, the lane 220 px wide at the near edge (27 m ahead)
    // and its nearest dash 10 rows long. The usual first search (half resolution, paint as
    // wide as where the road fills the picture's bottom) finds no right line in any sample
    // (before the search for a road small in the picture: `NoRoad`).
    let (f, cx, cy) = (1600.0, 480.0, 270.0);
    let cam = CameraModel::pinhole(f, f, cx, cy, 960, 540);
    let mount = Mount {
        height_m: 1.8,
        pitch_rad: -0.08,
        yaw_rad: 0.03,
    };
    let (samples, w, h) = synth_samples(Scenario::Gentle, cam, mount, 24, 6);
    let e = estimate(&samples, w, h, &AutoWarpOptions::default()).unwrap();
    let truth = car_axis(&mount, f, cx, cy);
    let (vx, vy) = e.vanishing_point;
    // Measured 4.2 px right (2.6 mrad): from 2.8 s on, the rows traced 27-225 m ahead reach the
    // end of the bend, which the model of one curvature does not fit, and those samples' lanes
    // are left out (or, two of them, kept a little wrong); they are the left half of the weave.
    assert!(
        (vx - truth.0).abs() <= 6.0 && (vy - truth.1).abs() <= 1.5,
        "vp ({vx:.1}, {vy:.1}) vs ({:.1}, {:.1})",
        truth.0,
        truth.1
    );
    let width_px = |l: &Line, r: &Line, y: f64| r.x_at(y) - l.x_at(y);
    let lane = width_px(&e.left, &e.right, e.near_row);
    let z = ground_distance(&mount, f, cy, e.near_row);
    let truth_lane = f * 3.7 / z;
    assert!(
        (lane - truth_lane).abs() < 0.05 * truth_lane,
        "lane {lane:.0} px at row {:.0} vs {truth_lane:.0}",
        e.near_row
    );
}

#[test]
fn a_high_camera_on_a_bend_is_aligned_with_the_whole_weave() {
    // 1280x720, f = 1600 px, 1.8 m up, tilted 0.08 rad up, turned 0.03 rad right, on the
    // `gentle` bend, one sample every 0.2 s of 5 s. The car points up to 28 px (of 1600) right
    // of the lane for its first 1.6 s and up to 18 px left for the rest: the mean of every sample's
    // lane at the car is the lane, a mean of those the line finder happened to find both lines
    // in (its dashes are small this far ahead), or of those near the median, is not.
    let (f, cx, cy) = (1600.0, 640.0, 360.0);
    let cam = CameraModel::pinhole(f, f, cx, cy, 1280, 720);
    let mount = Mount {
        height_m: 1.8,
        pitch_rad: -0.08,
        yaw_rad: 0.03,
    };
    let (samples, w, h) = synth_samples(Scenario::Gentle, cam, mount, 25, 6);
    let e = estimate(&samples, w, h, &AutoWarpOptions::default()).unwrap();
    let truth = car_axis(&mount, f, cx, cy);
    let (vx, _) = e.vanishing_point;
    // 3 px of 1600 is 0.0019 rad (about 15 % of this bend's radius on this view). Before every
    // sample was traced and the cut by column was dropped: 585.0, 6.8 px left.
    assert!(
        (vx - truth.0).abs() <= 3.0,
        "vp x {vx:.1} vs {:.1}",
        truth.0
    );
    assert!(e.frames_used >= 20, "{e:?}");
}

#[test]
fn a_long_lens_tilted_up_has_its_length_from_the_dashes_and_a_far_edge_it_resolves() {
    // 960x540, f = 1600 px (33°), 1.8 m up, tilted 0.08 rad up, turned 0.03 rad right, on the
    // `gentle` bend: the road is in the picture's bottom third, from 25 m ahead. Before, the
    // view reached 170 m ahead (the lane 35 px wide and its paint 1.4 px at the far edge, a
    // picture row 10 m of road), the dashes were read down the view's two columns, which the
    // weave and the bend leave within 10 m of the near edge, and the 40-row period was below
    // the shortest lag looked at: no period, the length from the 60° assumed, 74 m of 145.
    let (f, cx, cy) = (1600.0, 480.0, 270.0);
    let cam = CameraModel::pinhole(f, f, cx, cy, 960, 540);
    let mount = Mount {
        height_m: 1.8,
        pitch_rad: -0.08,
        yaw_rad: 0.03,
    };
    let (samples, w, h) = synth_samples(Scenario::Gentle, cam, mount, 24, 6);
    let e = estimate(&samples, w, h, &AutoWarpOptions::default()).unwrap();
    let truth = true_length(&e, &mount, f, cy);
    let got = e.warp.view_length_m;
    assert_eq!(e.length_source, LengthSource::Dashes, "{got:.1} m");
    assert!(
        (got - truth).abs() < 0.03 * truth,
        "view length {got:.1} m vs {truth:.1} m"
    );
    // The far edge where the paint is still two pixels wide (a lane of 50 px), not further.
    let lane_far = e.right.x_at(e.far_row) - e.left.x_at(e.far_row);
    assert!(
        (48.0..=56.0).contains(&lane_far),
        "lane {lane_far:.1} px at the far edge"
    );
}

#[test]
fn the_view_does_not_depend_on_the_height_the_lane_finder_works_at() {
    // A user who halves the bird's-eye height for speed (`[warp] height = 240`) gets the same
    // road: the dashes are read in profiles of their own height.
    let cam = CameraModel::pinhole(1000.0, 1000.0, 640.0, 360.0, 1280, 720);
    let mount = Mount {
        height_m: 1.4,
        pitch_rad: -0.03,
        yaw_rad: 0.01,
    };
    let (samples, w, h) = synth_samples(Scenario::Gentle, cam, mount, 24, 6);
    let view = |height| {
        let base = WarpConfig {
            height,
            ..WarpConfig::default()
        };
        let opts = AutoWarpOptions::default();
        ViewEstimator::new(w, h, &base, &HoughConfig::default(), &opts)
            .samples(&samples)
            .unwrap()
    };
    let (full, half) = (view(480), view(240));
    assert_eq!(full.length_source, LengthSource::Dashes);
    assert_eq!(half.length_source, LengthSource::Dashes);
    assert_eq!(half.warp.height, 240);
    assert_eq!(half.warp.src, full.warp.src);
    assert_eq!(half.warp.view_length_m, full.warp.view_length_m);
}

#[test]
fn a_wide_lens_low_on_the_car_has_a_view_two_dash_periods_long() {
    // 1600x900, f = 650 px (102°), 1.3 m up, level, turned 0.01 rad right: the road seen from
    // 2.2 m ahead, so a share of the way to the horizon ends the view 14 m ahead, 12 m long.
    // Its picture still shows the paint 4 px wide 23 m ahead, a row there 0.6 m of road.
    let (f, cx, cy) = (650.0, 800.0, 450.0);
    let cam = CameraModel::pinhole(f, f, cx, cy, 1600, 900);
    let mount = Mount {
        height_m: 1.3,
        pitch_rad: 0.0,
        yaw_rad: 0.01,
    };
    let (samples, w, h) = synth_samples(Scenario::Gentle, cam, mount, 24, 6);
    let e = estimate(&samples, w, h, &AutoWarpOptions::default()).unwrap();
    let truth = true_length(&e, &mount, f, cy);
    let got = e.warp.view_length_m;
    assert_eq!(e.length_source, LengthSource::Dashes, "{got:.1} m");
    // 1.75 periods of 12 m: 21 m, as the view's rows measure it.
    assert!(truth >= 20.0, "view {truth:.1} m long ({got:.1} estimated)");
    assert!(
        (got - truth).abs() < 0.05 * truth,
        "view length {got:.1} m vs {truth:.1} m"
    );
    let lane_far = e.right.x_at(e.far_row) - e.left.x_at(e.far_row);
    assert!(
        PAINT_SHARE_OF_LANE * lane_far >= MIN_FAR_PAINT_PX,
        "lane {lane_far:.1} px at the far edge"
    );
}

#[test]
fn only_a_short_view_is_lengthened_and_only_as_far_as_the_picture_resolves() {
    // (horizon, near edge, far edge) rows, the view's length, lane pixels per row, the period.
    let period = 12.0;
    // The Udacity camera: the share's 24.4 m view stays.
    let (vy, near) = (421.5, 684.5);
    let far = vy + FAR_EDGE_FRACTION * (near - vy);
    assert_eq!(lengthened((vy, near, far), 24.4, 2.3, period), (far, 24.4));
    // A 100° lens 1.1 m up at 1920x1080: 10.3 m becomes 21 m, the far edge still below where
    // the paint is two pixels wide.
    let (vy, near) = (540.0, 1026.5);
    let far = vy + FAR_EDGE_FRACTION * (near - vy);
    let (row, length) = lengthened((vy, near, far), 10.3, 3.7 / 1.1, period);
    assert!(row < far, "far edge {row:.1} (was {far:.1})");
    assert!(
        (length - MIN_VIEW_PERIODS * period).abs() < 1e-9,
        "{length}"
    );
    // The same lens at 640x360 (f 267 px): the paint is two pixels wide 14.9 rows below the
    // horizon (20 m ahead), and the view reaches no further: 17.9 m.
    let (vy, near, lane_per_row) = (180.0, 342.0, 3.7 / 1.1);
    let far = far_row(vy, near, lane_per_row);
    let length = 267.0 * 1.1 * (1.0 / (far - vy) - 1.0 / (near - vy));
    let (row, longer) = lengthened((vy, near, far), length, lane_per_row, period);
    let paint_row = vy + MIN_FAR_PAINT_PX / PAINT_SHARE_OF_LANE / lane_per_row;
    assert!(
        (row - paint_row).abs() < 1e-9,
        "far edge {row:.2} vs {paint_row:.2}"
    );
    assert!((longer - 17.9).abs() < 0.1, "{length:.1} -> {longer:.1} m");
    // Rows that cover more than 1.5 m of road 14.1 rows below the horizon (300 m per unit of
    // `1 / row`) stop the view there, however wide the paint.
    let (row, longer) = lengthened((0.0, 100.0, 15.0), 17.0, 10.0, period);
    assert!((row - 200f64.sqrt()).abs() < 1e-9, "far edge {row:.2}");
    assert!(longer > 17.0 && longer < 18.5, "{longer:.1} m");
}

#[test]
fn the_view_is_the_same_on_one_thread_or_four_and_a_stop_flag_ends_it() {
    let (f, cx, cy) = (800.0, 480.0, 270.0);
    let cam = CameraModel::pinhole(f, f, cx, cy, 960, 540);
    let mount = Mount {
        height_m: 1.4,
        pitch_rad: 0.0,
        yaw_rad: 0.02,
    };
    let (samples, w, h) = synth_samples(Scenario::Straight, cam, mount, 12, 10);
    let (base, hough) = (WarpConfig::default(), HoughConfig::default());
    let est = ViewEstimator::new(w, h, &base, &hough, &AutoWarpOptions::default());
    let one = est.clone().threads(1).samples(&samples).unwrap();
    let four = est.clone().threads(4).samples(&samples).unwrap();
    assert_eq!(one, four);
    let stop = std::sync::atomic::AtomicBool::new(true);
    let e = est.stop_flag(&stop).samples(&samples).unwrap_err();
    assert!(matches!(e, ViewError::Stopped), "{e}");
}
