//! Whole-generator tests: the picture agrees with the truth, determinism, scenario sanity.

use super::road::{Paint, DASH_LEN, GAP_LEN};
use super::*;
use crate::camera::CameraModel;
use crate::report::h_samples;

/// The Udacity camera at `1/factor` of its resolution: same field of view and distortion (the
/// coefficients act on normalised coordinates), so geometry scales and tests stay fast.
pub(super) fn small_camera(factor: f64) -> CameraModel {
    let c = udacity_camera();
    CameraModel {
        fx: c.fx / factor,
        fy: c.fy / factor,
        cx: c.cx / factor,
        cy: c.cy / factor,
        image_width: (c.image_width as f64 / factor) as u32,
        image_height: (c.image_height as f64 / factor) as u32,
        ..c
    }
}

pub(super) fn generator(scenario: Scenario, frames: u32, seed: u64, factor: f64) -> Generator {
    let mut cfg = SynthConfig::new(scenario);
    cfg.frames = frames;
    cfg.seed = seed;
    cfg.camera = small_camera(factor);
    Generator::new(cfg).expect("valid config")
}

pub(super) fn sample(f: &Yuv420, x: usize, y: usize) -> (u8, u8, u8) {
    let c = (y / 2) * f.chroma_width() + x / 2;
    (f.y[y * f.width + x], f.u[c], f.v[c])
}

pub(super) fn is_yellow((y, u, _): (u8, u8, u8)) -> bool {
    y > 130 && u < 100
}

pub(super) fn is_white((y, u, v): (u8, u8, u8)) -> bool {
    y > 180 && u.abs_diff(128) < 12 && v.abs_diff(128) < 12
}

pub(super) fn is_asphalt((y, u, v): (u8, u8, u8)) -> bool {
    (50..150).contains(&y) && u.abs_diff(128) < 12 && v.abs_diff(128) < 12
}

/// Whether station `s` lies on paint of `paint`, at least `margin` metres from a dash end.
pub(super) fn on_dash(g: &Generator, lane_d: f64, s: f64, margin: f64) -> bool {
    let m = g
        .world()
        .layout
        .markings
        .iter()
        .find(|m| (m.d - lane_d).abs() < 1e-9)
        .expect("ego line is a marking");
    if !m.present(s - margin) || !m.present(s + margin) {
        return false;
    }
    match m.paint {
        Paint::DashedWhite => {
            let x = (s - m.dash_phase).rem_euclid(DASH_LEN + GAP_LEN);
            x > margin && x < DASH_LEN - margin
        }
        _ => true,
    }
}

/// Re-project the truth through the camera model and look at the rendered picture there: the
/// pixel is paint of the right colour, and beyond the line's edge it is asphalt.
pub(super) fn check_truth_on_paint(scenario: Scenario, frames: &[u32]) -> (usize, usize) {
    let g = generator(scenario, 300, 9, 2.0);
    let mut img = Yuv420::new(1, 1, g.config().color);
    let (mut yellow, mut white) = (0, 0);
    for &f in frames {
        g.render(f, &mut img);
        let truth = g.truth(f);
        let layout = &g.world().layout;
        let lane = truth.lane_index as usize;
        for (side, xs) in truth.lanes.iter().enumerate() {
            let m = &layout.markings[lane + side];
            for (&x, &row) in xs.iter().zip(&truth.h_samples) {
                if x < 0.0 {
                    continue;
                }
                let (px, py) = (x.round() as usize, row as usize);
                // The renderer's own ray through that pixel lands on the line's centre.
                let (s, d) = g.road_at_pixel(f, px, py).expect("truth point sees ground");
                assert!(
                    (d - m.d).abs() < m.width / 2.0,
                    "{scenario} frame {f} row {row}: pixel {px} is {d:.3} m across, line at {}",
                    m.d
                );
                // Line width in pixels at this row, by the forward model.
                let (ul, _) = g.pixel_of_road(f, s, m.d - m.width / 2.0).unwrap();
                let (ur, _) = g.pixel_of_road(f, s, m.d + m.width / 2.0).unwrap();
                let half_px = (ur - ul).abs() / 2.0;
                // Too thin to hold a solid 2x2 chroma block, or near a dash end: not testable.
                if half_px < 3.0 || !on_dash(&g, m.d, s, 0.3) {
                    continue;
                }
                let c = sample(&img, px, py);
                match m.paint {
                    Paint::SolidYellow => {
                        assert!(
                            is_yellow(c),
                            "{scenario} f{f} ({px},{py}) not yellow: {c:?}"
                        );
                        yellow += 1;
                    }
                    _ => {
                        assert!(is_white(c), "{scenario} f{f} ({px},{py}) not white: {c:?}");
                        white += 1;
                    }
                }
                for dir in [-1.0, 1.0] {
                    // Towards a double line's other stripe lies the narrow gap and then paint:
                    // `double_yellow_is_two_stripes_where_the_layout_says` checks that side.
                    if m.twin.is_some_and(|t| t * dir > 0.0) {
                        continue;
                    }
                    let sx = (x + dir * (half_px + 4.0)).round();
                    // Off the image or behind the bonnet: nothing to compare.
                    if sx < 0.0
                        || sx >= img.width as f64
                        || g.road_at_pixel(f, sx as usize, py).is_none()
                    {
                        continue;
                    }
                    let c = sample(&img, sx as usize, py);
                    assert!(
                        is_asphalt(c),
                        "{scenario} f{f} ({sx},{py}) beside the line: {c:?}"
                    );
                }
            }
        }
    }
    (yellow, white)
}

#[test]
fn truth_points_are_painted_straight_and_curved() {
    let (y, w) = check_truth_on_paint(Scenario::Straight, &[0, 7, 13, 21]);
    assert!(
        y >= 12 && w >= 3,
        "too few checked points: {y} yellow, {w} white"
    );
    // Frame 250 of `sharp` is deep in the 150 m bend, frame 100 in the clothoid.
    let (y, w) = check_truth_on_paint(Scenario::Sharp, &[100, 250, 260, 270]);
    assert!(
        y >= 12 && w >= 3,
        "too few checked points: {y} yellow, {w} white"
    );
    let (y, w) = check_truth_on_paint(Scenario::Gentle, &[3, 40]);
    assert!(
        y >= 6 && w >= 1,
        "too few checked points: {y} yellow, {w} white"
    );
}

#[test]
fn truth_points_are_painted_after_a_lane_change() {
    // Frame 250 (t = 8.3 s) is in lane 1: dashed white on the left, solid white on the right.
    let g = generator(Scenario::LaneChange, 300, 9, 2.0);
    assert_eq!(g.truth(250).lane_index, 1);
    let (y, w) = check_truth_on_paint(Scenario::LaneChange, &[250, 255, 262, 270]);
    assert!(y == 0 && w >= 10, "{y} yellow, {w} white");
}

#[test]
fn same_seed_same_bytes_other_seed_other_texture() {
    let render = |seed, threads, grain| {
        let mut cfg = SynthConfig::new(Scenario::Shadows);
        cfg.frames = 10;
        cfg.seed = seed;
        cfg.threads = threads;
        cfg.sensor_noise = grain;
        cfg.camera = small_camera(4.0);
        let g = Generator::new(cfg).unwrap();
        let mut img = Yuv420::new(1, 1, g.config().color);
        g.render(5, &mut img);
        img
    };
    let a = render(1, 2, 0.0);
    assert_eq!(a, render(1, 2, 0.0));
    // The split of rows over threads must not show in the output.
    assert_eq!(a, render(1, 3, 0.0));
    // Sensor grain is seeded too.
    let grainy = render(1, 2, 2.0);
    assert_eq!(grainy, render(1, 1, 2.0));
    assert_ne!(grainy, a);
    // No grain: the seed must change the texture itself, not only the sensor noise.
    let b = render(2, 2, 0.0);
    let differing = a.y.iter().zip(&b.y).filter(|(p, q)| p != q).count();
    assert!(
        differing > a.y.len() / 10,
        "only {differing} luma samples differ"
    );
}

#[test]
fn sharp_bend_has_radius_150_m_to_the_right() {
    let g = generator(Scenario::Sharp, 300, 1, 8.0);
    // Past the clothoid (80 m at 14 m/s is frame 172) the ego lane's radius is 150 m.
    for f in 180..300 {
        let r = g.truth(f).radius_m.expect("curved");
        assert!((r - 150.0).abs() < 0.5, "frame {f}: radius {r}");
    }
    // Inside the clothoid the curvature grows linearly with distance.
    let k = |f| g.truth(f).curvature_per_m;
    let (k1, k2, k3) = (k(90), k(110), k(130));
    assert!(
        k1 > 0.0 && ((k2 - k1) - (k3 - k2)).abs() < 1e-5,
        "{k1} {k2} {k3}"
    );
}

#[test]
fn gentle_bend_is_1_km_left_then_right() {
    let g = generator(Scenario::Gentle, 400, 1, 8.0);
    for f in 0..150 {
        let r = g.truth(f).radius_m.expect("curved");
        assert!((r + 1000.0).abs() < 5.0, "frame {f}: radius {r}");
    }
    // Past 250 m (frame 300 at 25 m/s) the bend is to the right.
    let r = g.truth(320).radius_m.unwrap();
    assert!((r - 1000.0).abs() < 5.0, "radius {r}");
}

#[test]
fn straight_road_has_no_radius_and_stays_in_lane() {
    let g = generator(Scenario::Straight, 300, 4, 8.0);
    for f in (0..300).step_by(7) {
        let t = g.truth(f);
        assert_eq!(t.radius_m, None);
        assert_eq!(t.curvature_per_m, 0.0);
        assert!(t.offset_m.abs() < 0.5 && t.lane_index == 0);
        assert!(t.markings_visible);
    }
}

#[test]
fn lane_change_offset_crosses_the_line() {
    let g = generator(Scenario::LaneChange, 300, 1, 8.0);
    let offsets: Vec<f64> = (0..300).map(|f| g.truth(f).offset_m).collect();
    let jump = offsets
        .windows(2)
        .position(|w| w[0] > 1.5 && w[1] < -1.5)
        .expect("offset jumps from +1.85 to -1.85 side");
    assert!(offsets[..=jump].iter().all(|&o| o > -0.6));
    assert_eq!(g.truth(jump as u32).lane_index, 0);
    assert_eq!(g.truth(jump as u32 + 1).lane_index, 1);
    assert!(offsets[jump + 1..].iter().all(|&o| o < 0.6));
}

#[test]
fn dropout_has_frames_without_markings_and_renders_none() {
    let g = generator(Scenario::Dropout, 300, 1, 4.0);
    let visible: Vec<bool> = (0..300).map(|f| g.truth(f).markings_visible).collect();
    let blind = visible.iter().filter(|v| !**v).count();
    assert!(visible[0] && blind >= 30, "{blind} frames without markings");
    let count_paint = |f: u32| {
        let mut img = Yuv420::new(1, 1, g.config().color);
        g.render(f, &mut img);
        // Road rows only: the sky's haze is as bright and grey as white paint.
        (h_samples(img.height as u32)[0] as usize..img.height)
            .flat_map(|y| (0..img.width).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let c = sample(&img, x, y);
                is_yellow(c) || is_white(c)
            })
            .count()
    };
    let first_blind = visible.iter().position(|v| !v).unwrap() as u32;
    assert_eq!(count_paint(first_blind + 5), 0);
    assert!(count_paint(0) > 20);
}

#[test]
fn config_errors_name_the_value_and_range() {
    let mut cfg = SynthConfig::new(Scenario::Straight);
    cfg.fps = 0.5;
    let e = Generator::new(cfg).err().unwrap().to_string();
    assert!(e.contains("0.5") && e.contains("1..=240"), "{e}");
    let mut cfg = SynthConfig::new(Scenario::Straight);
    cfg.frames = 0;
    assert_eq!(cfg.validate(), Err(SynthError::Frames(0)));
}

#[test]
fn run_feeds_every_frame_in_order_and_stops_on_sink_error() {
    let g = generator(Scenario::Worn, 4, 1, 8.0);
    let mut seen = Vec::new();
    g.run(|img, t| {
        assert_eq!((img.width, img.height), (160, 90));
        seen.push(t.frame);
        Ok::<_, ()>(())
    })
    .unwrap();
    assert_eq!(seen, vec![0, 1, 2, 3]);
    let mut n = 0;
    let r = g.run(|_, _| {
        n += 1;
        if n == 2 {
            Err("encoder gone")
        } else {
            Ok(())
        }
    });
    assert_eq!((r, n), (Err("encoder gone"), 2));
}

/// Fraction of road-area pixels (rows from the first sample row down, ground only) whose luma
/// is below `y_max`.
fn dark_road_fraction(g: &Generator, f: u32, y_max: u8) -> f64 {
    let mut img = Yuv420::new(1, 1, g.config().color);
    g.render(f, &mut img);
    let (mut dark, mut all) = (0usize, 0usize);
    for y in h_samples(img.height as u32)[0] as usize..img.height {
        for x in 0..img.width {
            if let Some((_, d)) = g.road_at_pixel(f, x, y) {
                if d.abs() < 1.5 {
                    all += 1;
                    dark += (img.y[y * img.width + x] < y_max) as usize;
                }
            }
        }
    }
    dark as f64 / all as f64
}

#[test]
fn shadows_darken_bands_of_the_road() {
    // Plain asphalt sits around Y = 108 (±25 with texture); shadow takes it below 70.
    let plain = generator(Scenario::Straight, 60, 1, 4.0);
    let shaded = generator(Scenario::Shadows, 60, 1, 4.0);
    let frames = [0, 20, 40];
    let p: f64 = frames
        .iter()
        .map(|&f| dark_road_fraction(&plain, f, 70))
        .sum();
    let s: f64 = frames
        .iter()
        .map(|&f| dark_road_fraction(&shaded, f, 70))
        .sum();
    assert!(p < 0.01 * 3.0, "plain road dark fraction {p}");
    assert!(s > 0.1 * 3.0, "shadowed road dark fraction {s}");
}

#[test]
fn worn_paint_is_fainter_than_fresh_paint() {
    let mean_line_luma = |scenario| {
        let g = generator(scenario, 30, 5, 2.0);
        let mut img = Yuv420::new(1, 1, g.config().color);
        let (mut sum, mut n) = (0.0, 0);
        for f in [0, 10, 20] {
            g.render(f, &mut img);
            let t = g.truth(f);
            // The solid yellow line: no dashes to dodge.
            for (&x, &row) in t.lanes[0].iter().zip(&t.h_samples) {
                if x >= 0.0 && row as usize > img.height * 3 / 4 {
                    sum += img.y[row as usize * img.width + x.round() as usize] as f64;
                    n += 1;
                }
            }
        }
        assert!(n > 10);
        sum / n as f64
    };
    let fresh = mean_line_luma(Scenario::Straight);
    let worn = mean_line_luma(Scenario::Worn);
    assert!(worn < fresh - 20.0, "worn {worn} vs fresh {fresh}");
}

#[test]
fn generator_and_records_can_cross_threads() {
    // The encoder stage will render on one thread and write truth on another.
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Generator>();
    send_sync::<TruthRecord>();
    send_sync::<Yuv420>();
}
