//! Tests of the scenarios that change the look or the layout (noise, blur, night,
//! double-yellow, curvy): the picture shows what the truth says. Kept apart from `tests.rs`,
//! whose helpers they share, so neither file grows past the size limit.

use super::road::{Marking, Paint};
use super::scenario::Look;
use super::tests::{check_truth_on_paint, generator, is_asphalt, is_yellow, on_dash, sample};
use super::*;

/// The scenarios this file covers.
const NEW_SCENARIOS: [Scenario; 5] = [
    Scenario::Noise,
    Scenario::Blur,
    Scenario::Night,
    Scenario::DoubleYellow,
    Scenario::Curvy,
];

#[test]
fn new_scenarios_parse_render_and_are_deterministic() {
    for sc in NEW_SCENARIOS {
        assert_eq!(sc.name().parse::<Scenario>().unwrap(), sc);
        let g = generator(sc, 30, 3, 4.0);
        let mut a = Yuv420::new(1, 1, g.config().color);
        let mut b = Yuv420::new(1, 1, g.config().color);
        g.render(7, &mut a);
        g.render(7, &mut b);
        assert_eq!((a.width, a.height), (320, 180), "{sc}");
        assert_eq!(a, b, "{sc}: same frame, same bytes");
        // Something is in the picture: not one flat value.
        let (lo, hi) = (a.y.iter().min().unwrap(), a.y.iter().max().unwrap());
        assert!(hi - lo > 40, "{sc}: luma only spans {lo}..{hi}");
        g.render(8, &mut b);
        assert_ne!(a, b, "{sc}: consecutive frames are identical");
        let t = g.truth(7);
        assert_eq!(t.lanes.len(), 2);
        assert!(t.lanes.iter().all(|l| l.len() == t.h_samples.len()));
    }
}

/// Mean and standard deviation of a plane.
fn stats(p: &[u8]) -> (f64, f64) {
    let n = p.len() as f64;
    let mean = p.iter().map(|&x| x as f64).sum::<f64>() / n;
    let var = p.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[test]
fn noise_is_grey_temporal_noise_and_its_truth_has_no_lane() {
    let g = generator(Scenario::Noise, 60, 2, 4.0);
    let Look::Noise { sigma } = g.world().look else {
        panic!("noise has a noise look");
    };
    let sigma = sigma as f64;
    // ffmpeg's alls=50..70, σ = strength / √3.
    assert!((28.0..41.0).contains(&sigma), "sigma {sigma}");
    let mut a = Yuv420::new(1, 1, g.config().color);
    let mut b = Yuv420::new(1, 1, g.config().color);
    g.render(0, &mut a);
    g.render(1, &mut b);
    for plane in [&a.y, &a.u, &a.v] {
        let (mean, sd) = stats(plane);
        let centre = if std::ptr::eq(plane, &a.y) {
            126.0
        } else {
            128.0
        };
        assert!((mean - centre).abs() < 2.0, "mean {mean}");
        assert!((sd - sigma).abs() < 0.05 * sigma, "sd {sd} vs {sigma}");
    }
    // Fresh noise every frame: the difference has √2 times the spread.
    let diff: Vec<f64> =
        a.y.iter()
            .zip(&b.y)
            .map(|(&p, &q)| p as f64 - q as f64)
            .collect();
    let sd = (diff.iter().map(|d| d * d).sum::<f64>() / diff.len() as f64).sqrt();
    assert!(
        (sd / sigma - 2f64.sqrt()).abs() < 0.1,
        "frame difference sd {sd}"
    );
    for f in [0, 30, 59] {
        let t = g.truth(f);
        assert!(!t.markings_visible, "frame {f}");
        assert!(t.lanes.iter().flatten().all(|&x| x == NO_POINT));
        assert_eq!((t.offset_m, t.radius_m, t.heading_rad), (0.0, None, 0.0));
    }
}

/// Mean luma step from 1 m beside a line to the line's centre over the rows below the first
/// sample row where the line is at least 2 px wide: the visible contrast of the marking.
fn line_contrast(g: &Generator, img: &Yuv420, f: u32, m: &Marking, dir: f64) -> (f64, usize) {
    let veh_s = g.world().vehicle(g.pts_s(f)).s;
    let (mut sum, mut n) = (0.0, 0);
    for step in 0..80 {
        let s = veh_s + 6.0 + step as f64 * 0.5;
        let (Some((u, v)), Some((ub, vb)), Some((ue, _))) = (
            g.pixel_of_road(f, s, m.d),
            g.pixel_of_road(f, s, m.d + dir),
            g.pixel_of_road(f, s, m.d + m.width / 2.0),
        ) else {
            continue;
        };
        let inside =
            |u: f64, v: f64| u >= 0.0 && v >= 0.0 && u < img.width as f64 && v < img.height as f64;
        if (ue - u).abs() < 1.0 || !inside(u, v) || !inside(ub, vb) {
            continue;
        }
        let (pu, pv) = (u.round() as usize, v.round() as usize);
        let (bu, bv) = (ub.round() as usize, vb.round() as usize);
        if g.road_at_pixel(f, pu, pv).is_none() || g.road_at_pixel(f, bu, bv).is_none() {
            continue;
        }
        sum += img.y[pv * img.width + pu] as f64 - img.y[bv * img.width + bu] as f64;
        n += 1;
    }
    (sum / n.max(1) as f64, n)
}

#[test]
fn blur_hides_every_marking_and_its_truth_has_no_lane() {
    let mut g = generator(Scenario::Blur, 30, 5, 2.0);
    // The noise is what makes any residue invisible; without it the blur alone must already
    // have flattened the lines to a few code values (from ~100 on the sharp road).
    let Look::Blur {
        sigma_px,
        contrast,
        ref mut noise_sigma,
    } = g.world.look
    else {
        panic!("blur has a blur look");
    };
    assert!((30.0..40.0).contains(&sigma_px) && (0.45..0.55).contains(&contrast));
    let noise = *noise_sigma as f64;
    *noise_sigma = 0.0;
    let mut img = Yuv420::new(1, 1, g.config().color);
    let f = 12;
    g.render(f, &mut img);
    let layout = g.world().layout.clone();
    // The yellow line (asphalt to its right) and the right edge line (asphalt to its left).
    let (yc, yn) = line_contrast(&g, &img, f, &layout.markings[0], 1.0);
    let (wc, wn) = line_contrast(&g, &img, f, &layout.markings[2], -1.0);
    assert!(yn > 20 && wn > 20, "{yn} {wn} samples");
    assert!(
        yc.abs() < 0.25 * noise && wc.abs() < 0.25 * noise,
        "blurred contrast {yc:.1}, {wc:.1} vs noise σ {noise:.1}"
    );
    // The same road without the look: the lines stand out.
    g.world.look = Look::Day;
    g.render(f, &mut img);
    let (yc, _) = line_contrast(&g, &img, f, &layout.markings[0], 1.0);
    let (wc, _) = line_contrast(&g, &img, f, &layout.markings[2], -1.0);
    assert!(yc > 30.0 && wc > 40.0, "sharp contrast {yc:.1}, {wc:.1}");
    let g = generator(Scenario::Blur, 30, 5, 2.0);
    for f in [0, 15, 29] {
        let t = g.truth(f);
        assert!(!t.markings_visible && t.lanes.iter().flatten().all(|&x| x == NO_POINT));
    }
}

#[test]
fn night_labels_a_line_exactly_where_the_light_shows_it() {
    // Full size: lines stay 5 px wide out to 30 m, so a rounded pixel is on paint.
    let g = generator(Scenario::Night, 150, 3, 1.0);
    let mut img = Yuv420::new(1, 1, g.config().color);
    let layout = g.world().layout.clone();
    let (mut lit_checked, mut dark_checked, mut nearest_dark) = (0, 0, f64::INFINITY);
    for f in [0, 40, 80, 120] {
        g.render(f, &mut img);
        let veh = g.world().vehicle(g.pts_s(f));
        for (m, dir) in [(&layout.markings[0], 1.0), (&layout.markings[1], -1.0)] {
            for step in 0..150 {
                let s = veh.s + 6.0 + step as f64 * 0.5;
                let Some((u, v)) = g.pixel_of_road(f, s, m.d) else {
                    continue;
                };
                let Some((ue, _)) = g.pixel_of_road(f, s, m.d + m.width / 2.0) else {
                    continue;
                };
                let Some((ub, vb)) = g.pixel_of_road(f, s, m.d + dir * 0.6) else {
                    continue;
                };
                // Only where the line is a solid 5 px wide and both pixels see the road.
                if (ue - u).abs() < 2.5
                    || !m.present(s)
                    || (m.paint == Paint::DashedWhite && !on_dash(&g, m.d, s, 0.3))
                {
                    continue;
                }
                let (pu, pv, bu, bv) = (u.round(), v.round(), ub.round(), vb.round());
                let inside = |x: f64, y: f64| {
                    x >= 0.0 && y >= 0.0 && x < img.width as f64 && y < img.height as f64
                };
                if !inside(pu, pv) || !inside(bu, bv) {
                    continue;
                }
                let (pu, pv, bu, bv) = (pu as usize, pv as usize, bu as usize, bv as usize);
                if g.road_at_pixel(f, pu, pv).is_none() || g.road_at_pixel(f, bu, bv).is_none() {
                    continue;
                }
                let step_y = img.y[pv * img.width + pu] as f64 - img.y[bv * img.width + bu] as f64;
                if g.world().marking_lit(&veh, m, s) {
                    // Lit: at least 8 code values by the model; texture and grain take a few.
                    assert!(
                        step_y >= 3.0,
                        "f{f} s {:.1} ahead: lit line only {step_y} above asphalt",
                        s - veh.s
                    );
                    lit_checked += 1;
                } else {
                    assert!(
                        step_y <= 12.0,
                        "f{f} s {:.1} ahead: unlit line {step_y} above asphalt",
                        s - veh.s
                    );
                    dark_checked += 1;
                    nearest_dark = nearest_dark.min(s - veh.s);
                }
            }
        }
    }
    assert!(
        lit_checked > 100 && dark_checked > 20,
        "{lit_checked} lit, {dark_checked} dark"
    );
    // Headlights reach about 30 m: nearer than 20 m every line is seen.
    assert!(
        nearest_dark > 20.0,
        "a line goes dark {nearest_dark:.1} m ahead"
    );
    // The far rows of a line in view are not labelled.
    let t = g.truth(40);
    for line in &t.lanes {
        let first = line
            .iter()
            .position(|&x| x >= 0.0)
            .expect("near part labelled");
        assert!(first > 0, "every row of a night line is labelled");
    }
}

#[test]
fn night_is_dark_far_away_bright_near_and_shows_lights() {
    let g = generator(Scenario::Night, 150, 3, 2.0);
    let mut img = Yuv420::new(1, 1, g.config().color);
    let (mut sky_bright, mut road_level_bright) = (0, 0);
    let horizon = g.pixel_of_road(0, 5000.0, 0.0).map_or(215.0, |p| p.1) as usize;
    for f in (0..150).step_by(15) {
        g.render(f, &mut img);
        let veh = g.world().vehicle(g.pts_s(f));
        // Mean luma above black (16) of a 5x5 patch of the lane's centre `ahead` m away.
        let luma_at = |ahead: f64| {
            let (u, v) = g.pixel_of_road(f, veh.s + ahead, 0.0).unwrap();
            let (u, v) = (u.round() as usize, v.round() as usize);
            let sum: f64 = (v - 2..=v + 2)
                .flat_map(|y| (u - 2..=u + 2).map(move |x| (x, y)))
                .map(|(x, y)| img.y[y * img.width + x] as f64 - 16.0)
                .sum();
            sum / 25.0
        };
        let (near, far) = (luma_at(8.0), luma_at(40.0));
        assert!(
            near > 2.0 * far && far < 25.0,
            "f{f}: {near:.1} at 8 m, {far:.1} at 40 m"
        );
        for y in 0..img.height {
            for x in 0..img.width {
                if img.y[y * img.width + x] > 230 {
                    if y + 3 < horizon {
                        sky_bright += 1;
                    } else if y < horizon + 20 && x < img.width / 2 {
                        road_level_bright += 1;
                    }
                }
            }
        }
    }
    // Streetlamps above the horizon, oncoming headlamps at road level on the left.
    assert!(sky_bright > 20, "{sky_bright} bright sky pixels");
    assert!(
        road_level_bright > 5,
        "{road_level_bright} bright headlamp pixels"
    );
}

#[test]
fn double_yellow_is_two_stripes_where_the_layout_says() {
    let g = generator(Scenario::DoubleYellow, 300, 6, 2.0);
    let layout = g.world().layout.clone();
    assert_eq!(layout.markings.len(), 3);
    let centre = &layout.markings[1];
    let twin = centre.twin.expect("the centre line is double");
    let gap = -twin - centre.width;
    assert!((0.10..=0.15).contains(&centre.width) && (0.10..=0.20).contains(&gap));
    assert_eq!(centre.paint, Paint::SolidYellow);
    assert_eq!(layout.markings[0].paint, Paint::SolidWhite);
    assert_eq!(layout.markings[2].paint, Paint::SolidWhite);
    let t = g.truth(0);
    // The ego lane is right of the centre line; its left line is the right-hand stripe.
    assert_eq!(t.lane_index, 1);
    assert!((t.lane_width_m - (layout.markings[2].d - centre.d)).abs() < 1e-12);
    let mut img = Yuv420::new(1, 1, g.config().color);
    let mut checked = 0;
    for f in [0, 60, 150, 250] {
        g.render(f, &mut img);
        let t = g.truth(f);
        for (&x, &row) in t.lanes[0].iter().zip(&t.h_samples) {
            if x < 0.0 {
                continue;
            }
            let (px, py) = (x.round() as usize, row as usize);
            // Rounded onto the bonnet's edge: nothing to look at.
            let Some((s, d)) = g.road_at_pixel(f, px, py) else {
                continue;
            };
            assert!((d - centre.d).abs() < centre.width / 2.0, "row {row}: {d}");
            // Across the gap at this station: the other stripe, and asphalt in between where
            // the gap is wide enough to hold a pixel clear of both stripes' edges.
            let at = |dd: f64| {
                let (u, v) = g.pixel_of_road(f, s, dd).unwrap();
                (u, sample(&img, u.round() as usize, v.round() as usize))
            };
            let (u_in, _) = at(centre.d);
            let (u_gap0, _) = at(centre.d - centre.width / 2.0);
            let (u_gap1, _) = at(centre.d + twin + centre.width / 2.0);
            if (u_gap0 - u_gap1).abs() < 6.0 {
                continue;
            }
            let (u_out, c_out) = at(centre.d + twin);
            let (_, c_gap) = at(centre.d + twin / 2.0);
            assert!(u_out < u_in, "the twin stripe is on the left");
            assert!(is_yellow(c_out), "f{f} row {row}: outer stripe {c_out:?}");
            assert!(is_asphalt(c_gap), "f{f} row {row}: gap {c_gap:?}");
            checked += 1;
        }
    }
    assert!(checked >= 8, "{checked} rows checked");
    // Both ego lines through the general check too (inner yellow, white edge).
    let (y, w) = check_truth_on_paint(Scenario::DoubleYellow, &[0, 100, 200]);
    assert!(y >= 10 && w >= 10, "{y} yellow, {w} white");
}

#[test]
fn curvy_alternates_bends_of_60_to_200_m_and_stays_in_lane() {
    let g = generator(Scenario::Curvy, 900, 8, 8.0);
    let (mut left, mut right, mut switches, mut last_sign) = (0, 0, 0, 0.0f64);
    let mut k_prev = g.truth(0).curvature_per_m;
    for f in 0..900 {
        let t = g.truth(f);
        let k = t.curvature_per_m;
        assert!(
            k.abs() <= 1.0 / 60.0 + 1e-9,
            "frame {f}: radius {:?}",
            t.radius_m
        );
        assert!(
            t.offset_m.abs() < 0.5 && t.lane_index == 0,
            "frame {f}: {t:?}"
        );
        // Clothoids: curvature changes smoothly (14 m/s, at most 1/60 per 15 m).
        assert!(
            (k - k_prev).abs() < 14.0 / 30.0 / (60.0 * 15.0) + 1e-9,
            "frame {f}"
        );
        k_prev = k;
        if k.abs() > 1.0 / 200.0 - 1e-9 {
            if k > 0.0 {
                right += 1
            } else {
                left += 1
            }
            if k.signum() != last_sign {
                switches += 1;
                last_sign = k.signum();
            }
        }
    }
    assert!(
        left > 50 && right > 50 && switches >= 4,
        "{left} left, {right} right, {switches} bends"
    );
    // The truth lines are painted in the bends too.
    let (y, w) = check_truth_on_paint(Scenario::Curvy, &[0, 60, 120, 180, 240]);
    assert!(y >= 10 && w >= 3, "{y} yellow, {w} white");
}
