//! The masks on tiny literal frames, and the vectorised kernels against a per-pixel reference.

use super::luts::hue_degrees;
use super::*;
use crate::color::{ColorInfo, Matrix, Rgb};

const FULL: ColorInfo = ColorInfo {
    matrix: Matrix::Bt601,
    full_range: true,
};

fn params() -> MaskParams {
    MaskParams {
        gap: 3,
        window: 3,
        road: 7,
        ..MaskParams::new(&MaskConfig::default(), 0.1)
    }
}

/// A `w x 4` frame whose columns have the given RGB colours.
fn frame_from_columns(cols: &[Rgb]) -> Yuv420 {
    let w = cols.len();
    let mut f = Yuv420::new(w, 4, FULL);
    let cw = f.chroma_width();
    for y in 0..4 {
        for (x, &c) in cols.iter().enumerate() {
            let yuv = FULL.yuv_from_rgb(c);
            f.y[y * w + x] = yuv.y;
            f.u[(y / 2) * cw + x / 2] = yuv.u;
            f.v[(y / 2) * cw + x / 2] = yuv.v;
        }
    }
    f
}

fn run(f: &Yuv420) -> Masks {
    let mut m = Masks::default();
    compute_masks(f, &params(), &mut m, &mut MaskScratch::default());
    m
}

fn row(m: &[u8], w: usize) -> String {
    m[w..2 * w]
        .iter()
        .map(|&v| if v == ON { '#' } else { '.' })
        .collect()
}

const ROAD: Rgb = Rgb(60, 60, 60);
const WHITE: Rgb = Rgb(200, 200, 200);
const YELLOW: Rgb = Rgb(220, 180, 40);

#[test]
fn white_bar_on_dark_road() {
    let mut cols = vec![ROAD; 16];
    cols[8] = WHITE;
    cols[9] = WHITE;
    let m = run(&frame_from_columns(&cols));
    assert_eq!(row(&m.white, 16), "........##......");
    assert_eq!(row(&m.yellow, 16), "................");
    assert!(m.gradient[16 + 8] == ON && m.gradient[16 + 9] == ON);
    assert_eq!(m.combined[16 + 8], ON);
}

#[test]
fn dim_bar_at_dusk_is_still_found() {
    // Everything four times darker: Weber contrast is unchanged.
    let mut cols = vec![Rgb(15, 15, 15); 16];
    cols[8] = Rgb(50, 50, 50);
    cols[9] = Rgb(50, 50, 50);
    let m = run(&frame_from_columns(&cols));
    assert_eq!(row(&m.white, 16), "........##......");
}

#[test]
fn step_edge_is_not_a_line() {
    // Shadow border / asphalt seam: dark left half, bright right half.
    let cols: Vec<Rgb> = (0..16).map(|x| if x < 8 { ROAD } else { WHITE }).collect();
    let m = run(&frame_from_columns(&cols));
    assert_eq!(row(&m.combined, 16), "................");
}

#[test]
fn concrete_between_two_stains_is_not_a_line() {
    // Stains as wide as gap + side window fool the two-sided test; the road level (here over
    // 61 px, of which the stains cover a fifth) does not.
    let mut cols = vec![Rgb(190, 190, 190); 64];
    for x in (24..30).chain(32..38) {
        cols[x] = Rgb(110, 110, 110);
    }
    let f = frame_from_columns(&cols);
    let mut m = Masks::default();
    let p = MaskParams {
        road: 30,
        ..params()
    };
    compute_masks(&f, &p, &mut m, &mut MaskScratch::default());
    assert_eq!(m.white[64 + 30..64 + 32], [0, 0]);
    assert_eq!(m.gradient[64 + 30..64 + 32], [0, 0]);
}

#[test]
fn dark_crack_is_not_a_line() {
    let mut cols = vec![Rgb(150, 150, 150); 16];
    cols[8] = Rgb(40, 40, 40);
    let m = run(&frame_from_columns(&cols));
    assert_eq!(row(&m.combined, 16), "................");
}

#[test]
fn yellow_bar_on_concrete_is_yellow_not_white() {
    // Bright concrete about as light as the paint: only colour can tell them apart.
    let mut cols = vec![Rgb(185, 180, 170); 16];
    for c in &mut cols[8..10] {
        *c = YELLOW;
    }
    let m = run(&frame_from_columns(&cols));
    assert_eq!(row(&m.yellow, 16), "........##......");
    assert_eq!(row(&m.white, 16), "................");
}

#[test]
fn uniformly_yellowish_ground_is_not_paint() {
    let m = run(&frame_from_columns(&[YELLOW; 16]));
    assert_eq!(row(&m.yellow, 16), "................");
}

#[test]
fn limited_range_gives_the_same_yellow() {
    let lim = ColorInfo {
        matrix: Matrix::Bt709,
        full_range: false,
    };
    let mut f = frame_from_columns(&[ROAD; 16]);
    f.color = lim;
    let cw = f.chroma_width();
    for y in 0..4 {
        for x in 0..16 {
            let c = if (8..10).contains(&x) { YELLOW } else { ROAD };
            let yuv = lim.yuv_from_rgb(c);
            f.y[y * 16 + x] = yuv.y;
            f.u[(y / 2) * cw + x / 2] = yuv.u;
            f.v[(y / 2) * cw + x / 2] = yuv.v;
        }
    }
    let m = run(&f);
    assert_eq!(row(&m.yellow, 16), "........##......");
}

#[test]
fn hue_of_primaries() {
    assert_eq!(hue_degrees(1.0, 0.0, 0.0, 1.0, 0.0), 0.0);
    assert_eq!(hue_degrees(1.0, 1.0, 0.0, 1.0, 0.0), 60.0);
    assert_eq!(hue_degrees(0.0, 0.0, 1.0, 1.0, 0.0), 240.0);
}

/// The chroma-resolution tests sample by sample: (`low_sat`, `yellow_c`), 0 or [`ON`].
fn reference_chroma(view: &Yuv420, p: &MaskParams) -> [Vec<u8>; 2] {
    let (w, h, cw, ch) = (
        view.width,
        view.height,
        view.chroma_width(),
        view.chroma_height(),
    );
    let luts = luts::ColorLuts::new(view.color, p.yellow_hue);
    let entry = |cx: usize, cy: usize| {
        let i = cy * cw + cx;
        luts::ChromaEntry::unpack(luts.chroma[(view.u[i] as usize) << 8 | view.v[i] as usize])
    };
    let (mut low_sat, mut yellow) = (vec![0; cw * ch], vec![0; cw * ch]);
    let (gap, window) = (p.gap.div_ceil(2), p.window.div_ceil(2).max(1));
    for cy in 0..ch {
        for cx in 0..cw {
            let mut sum = 2;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (x, y) = ((2 * cx + dx).min(w - 1), (2 * cy + dy).min(h - 1));
                sum += view.y[y * w + x] as u32;
            }
            let l = luts.luma[(sum / 4) as usize];
            let e = entry(cx, cy);
            let max = (l + e.hi).clamp(0, 255) as u32;
            let min = (l + e.lo).clamp(0, 255) as u32;
            // HLS saturation (max - min) / (255 - |max + min - 255|), cross-multiplied.
            let denom = 255 - (max + min).abs_diff(255);
            let sat = (max - min) * 255;
            low_sat[cy * cw + cx] = if sat <= p.white_max_sat * denom {
                ON
            } else {
                0
            };
            let side = |a: usize, b: usize| {
                (b > a).then(|| (a..b).map(|x| entry(x, cy).yb).sum::<i32>() / (b - a) as i32)
            };
            let left = side(cx.saturating_sub(gap + window), cx.saturating_sub(gap));
            let right = side((cx + gap + 1).min(cw), (cx + gap + 1 + window).min(cw));
            let yellower = left
                .zip(right)
                .is_some_and(|(a, b)| e.yb - a.max(b) >= p.yellow_min_step);
            if e.yellow_hue && denom > 0 && sat >= p.yellow_min_sat * denom && yellower {
                yellow[cy * cw + cx] = ON;
            }
        }
    }
    [low_sat, yellow]
}

/// The luma-resolution masks defined pixel by pixel, written for clarity rather than speed (no
/// prefix sums, no row passes): the kernels must give exactly this. The chroma-resolution tests
/// (`low_sat`, `yellow_c`) are taken from the scratch of the run under test.
fn reference_luma(view: &Yuv420, p: &MaskParams, s: &MaskScratch) -> [Vec<u8>; 3] {
    let (w, h, cw) = (view.width, view.height, view.chroma_width());
    let px = |x: usize, y: usize| view.y[y * w + x] as u32;
    // Mean in the kernels' fixed point: sum · ⌊65536 / n⌋ >> 16.
    let mean = |y: usize, a: usize, b: usize| {
        let sum: u32 = (a..b).map(|x| px(x, y)).sum();
        (sum * (65536 / (b - a) as u32)) >> 16
    };
    let lift = |m: u32, step: u32, q8: u32| m + step.max((m * q8) >> 8);
    let level = |x: usize, y: usize| mean(y, x.saturating_sub(p.road), (x + p.road + 1).min(w));
    let need = |x: usize, y: usize| lift(level(x, y), p.white_min_step, p.white_contrast_q8);
    let (mut white, mut yellow, mut gradient) = (vec![0; w * h], vec![0; w * h], vec![0; w * h]);
    let reach = p.gap + p.window;
    for y in 0..h {
        for x in 0..w {
            let c = (y / 2) * cw + x / 2;
            yellow[y * w + x] = s.yellow_c[c];
            if x < reach || x + reach >= w || s.low_sat[c] == 0 {
                continue;
            }
            let left = mean(y, x - reach, x - p.gap);
            let right = mean(y, x + p.gap + 1, x + reach + 1);
            let v = px(x, y);
            if v >= need(x, y) && v >= lift(left.max(right), p.white_min_step, p.white_contrast_q8)
            {
                white[y * w + x] = ON;
            }
        }
        if y == 0 || y + 1 == h || w < 3 {
            continue;
        }
        let mut rise = None;
        for x in 1..w - 1 {
            let d = |yy: usize| px(x + 1, yy) as i32 - px(x - 1, yy) as i32;
            let gx = d(y - 1) + 2 * d(y) + d(y + 1);
            let thr = p
                .gradient_min
                .max(((level(x, y) * p.gradient_contrast_q8) >> 8) as i32);
            if gx >= thr {
                rise = Some(x);
            } else if gx <= -thr {
                if let Some(r) = rise.take() {
                    if x - r <= p.gap && mean(y, r, x + 1) >= need((r + x) / 2, y) {
                        gradient[y * w + r..=y * w + x].fill(ON);
                    }
                }
            }
        }
    }
    [white, yellow, gradient]
}

fn assert_matches_reference(view: &Yuv420, p: &MaskParams) {
    let (mut m, mut s) = (Masks::default(), MaskScratch::default());
    compute_masks(view, p, &mut m, &mut s);
    let [low_sat, yellow_c] = reference_chroma(view, p);
    let [white, yellow, gradient] = reference_luma(view, p, &s);
    let union: Vec<u8> = (0..white.len())
        .map(|i| white[i] | yellow[i] | gradient[i])
        .collect();
    for (name, got, want, w) in [
        ("low saturation", &s.low_sat, &low_sat, view.chroma_width()),
        (
            "yellow (chroma)",
            &s.yellow_c,
            &yellow_c,
            view.chroma_width(),
        ),
        ("white", &m.white, &white, view.width),
        ("yellow", &m.yellow, &yellow, view.width),
        ("gradient", &m.gradient, &gradient, view.width),
        ("combined", &m.combined, &union, view.width),
    ] {
        assert_eq!(got.len(), want.len(), "{name}: length");
        if let Some(i) = (0..want.len()).find(|&i| got[i] != want[i]) {
            panic!(
                "{name} differs at ({}, {}) of a {}x{} frame: {} vs {}",
                i % w,
                i / w,
                view.width,
                view.height,
                got[i],
                want[i]
            );
        }
    }
}

#[test]
fn kernels_match_the_reference_on_a_real_birdseye_view() {
    use crate::lane::{BirdsEyeBuffers, LaneConfig, LaneFinder};
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/test_images/test4.jpg"
    );
    let img = image::open(path).expect("test image").to_rgb8();
    let frame = crate::lane::still::yuv420_from_rgb(&img, FULL);
    let cfg = LaneConfig::default();
    let camera = crate::synth::udacity_camera();
    let finder = LaneFinder::new(&cfg, 1280, 720, Some(&camera)).expect("finder");
    let mut b = BirdsEyeBuffers::default();
    finder.prepare(&frame, &mut b);
    let p = MaskParams::new(&cfg.masks, cfg.warp.xm_per_px());
    // Enough of every mask that a mismatch would show.
    for m in [&b.masks.white, &b.masks.yellow, &b.masks.gradient] {
        assert!(m.iter().filter(|&&v| v == ON).count() > 500);
    }
    assert_matches_reference(&b.view, &p);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]
    /// Random sizes (odd ones, and narrower than the windows), windows and noisy bars.
    #[test]
    fn kernels_match_the_reference_on_random_frames(
        w in 1usize..90,
        h in 1usize..7,
        gap in 1usize..6,
        window in 1usize..6,
        road in 1usize..20,
        seed in proptest::prelude::any::<u64>(),
    ) {
        let mut f = Yuv420::new(w, h, FULL);
        let mut state = seed | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let bars: Vec<(usize, usize, u8)> = (0..3)
            .map(|_| ((next() % 90) as usize, 1 + (next() % 5) as usize, (next() % 256) as u8))
            .collect();
        for y in 0..h {
            for x in 0..w {
                let base = 60 + (next() % 24) as u8;
                let bar = bars.iter().find(|b| x >= b.0 && x < b.0 + b.1);
                f.y[y * w + x] = bar.map_or(base, |b| b.2);
            }
        }
        // Grey road with a tint, and some yellow samples (U low, V high).
        for (u, v) in f.u.iter_mut().zip(f.v.iter_mut()) {
            let yellow = next() % 4 == 0;
            *u = if yellow { 60 + (next() % 30) as u8 } else { 116 + (next() % 24) as u8 };
            *v = if yellow { 140 + (next() % 20) as u8 } else { 116 + (next() % 24) as u8 };
        }
        let p = MaskParams { gap, window, road, ..params() };
        assert_matches_reference(&f, &p);
    }
}
