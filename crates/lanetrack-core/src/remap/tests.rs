use super::*;

#[test]
fn identity_map_copies_the_plane() {
    let src: Vec<u8> = (0..35).map(|i| (i * 7) as u8).collect();
    let t = RemapTable::from_fn(7, 5, 7, 5, |x, y| (x, y));
    let mut dst = vec![0; 35];
    t.apply(&src, &mut dst, 0);
    assert_eq!(dst, src);
}

#[test]
fn half_pixel_shift_averages_neighbours() {
    let src = vec![0, 100, 200, 0, 100, 200];
    let t = RemapTable::from_fn(2, 2, 3, 2, |x, y| (x + 0.5, y));
    let mut dst = vec![0; 4];
    t.apply(&src, &mut dst, 0);
    assert_eq!(dst, vec![50, 150, 50, 150]);
}

#[test]
fn outside_and_nan_get_the_fill_value() {
    let src = vec![9; 16];
    let t = RemapTable::from_fn(3, 1, 4, 4, |x, _| match x as i32 {
        0 => (-3.0, 0.0),
        1 => (f64::NAN, 1.0),
        _ => (3.4, 3.4),
    });
    let mut dst = vec![0; 3];
    t.apply(&src, &mut dst, 7);
    assert_eq!(dst, vec![7, 7, 9]);
}

/// A texture with detail at every scale up to a few pixels, like a road scene.
fn texture(w: usize, h: usize) -> Vec<u8> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            let v = 128.0
                + 60.0 * (x / 3.1).sin() * (y / 4.3).cos()
                + 50.0 * (x / 37.0 + y / 23.0).sin();
            v as u8
        })
        .collect()
}

#[test]
fn lens_map_uses_the_grid_and_matches_the_exact_table() {
    let cam = crate::camera::udacity_reference();
    let (w, h) = (1280, 720);
    let map = |x, y| cam.distort_pixel(x, y);
    let grid = RemapTable::from_fn(w, h, w, h, map);
    let exact = RemapTable::exact_from_fn(w, h, w, h, map);
    assert_eq!(grid.is_grid(), crate::cpu::have_avx2());
    assert!(!exact.is_grid());
    let src = texture(w, h);
    let (mut a, mut b) = (vec![0; w * h], vec![0; w * h]);
    grid.apply(&src, &mut a, 16);
    exact.apply(&src, &mut b, 16);
    let diffs: Vec<i32> = a
        .iter()
        .zip(&b)
        .map(|(&p, &q)| (p as i32 - q as i32).abs())
        .collect();
    let max = *diffs.iter().max().unwrap();
    let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
    // Steepest texture slope is ~35 codes/px; 0.05 px of position error is under 2 codes.
    assert!(max <= 2, "max difference {max}");
    // Most pixels agree exactly; the rest by one code.
    assert!(mean < 0.25, "mean difference {mean}");
    // The black corners of the barrel lens are the same pixels.
    let fill_a = a.iter().filter(|&&p| p == 16).count();
    let fill_b = b.iter().filter(|&&p| p == 16).count();
    assert!(fill_a.abs_diff(fill_b) <= w / 10, "{fill_a} vs {fill_b}");
}

#[test]
fn maps_that_are_not_smooth_keep_the_exact_table() {
    // A mirror seam down the middle: no grid can interpolate across it.
    let t = RemapTable::from_fn(64, 32, 64, 32, |x, y| {
        if x < 30.0 {
            (x, y)
        } else {
            (93.0 - x, y)
        }
    });
    assert!(!t.is_grid());
    let src = texture(64, 32);
    let mut dst = vec![0; 64 * 32];
    t.apply(&src, &mut dst, 0);
    assert_eq!(dst[5 * 64 + 40], src[5 * 64 + 53]);
    // A map that is not finite somewhere, likewise.
    let t = RemapTable::from_fn(
        8,
        8,
        8,
        8,
        |x, y| if x > 6.0 { (f64::NAN, y) } else { (x, y) },
    );
    assert!(!t.is_grid());
}

#[test]
fn far_outside_maps_fill_without_overflow() {
    // Node positions tens of thousands of pixels apart (clamped to the grid's limit): the
    // interpolation must not overflow, and everything is outside.
    let t = RemapTable::from_fn(64, 64, 16, 16, |x, y| {
        (x * 2000.0 - 40_001.5, y * 2000.0 - 40_001.5)
    });
    let src = texture(16, 16);
    let mut dst = vec![0; 64 * 64];
    t.apply(&src, &mut dst, 7);
    assert!(dst.iter().all(|&p| p == 7));
}

/// `f` laid out with padded rows, as FFmpeg does: each luma row `pad_y` bytes longer, each
/// chroma row `pad_c` longer, padding (and nothing after the last row) filled with 0xee.
fn padded(f: &Yuv420, pad_y: usize, pad_c: usize) -> [(Vec<u8>, usize); 3] {
    let (cw, ch) = (f.chroma_width(), f.chroma_height());
    let lay = |p: &[u8], w: usize, h: usize, pad: usize| {
        let stride = w + pad;
        let mut out = vec![0xee; crate::frame::plane_len(stride, w, h)];
        for (r, row) in p.chunks_exact(w).enumerate() {
            out[r * stride..r * stride + w].copy_from_slice(row);
        }
        (out, stride)
    };
    [
        lay(&f.y, f.width, f.height, pad_y),
        lay(&f.u, cw, ch, pad_c),
        lay(&f.v, cw, ch, pad_c),
    ]
}

#[test]
fn strided_sources_give_the_packed_result() {
    // Odd sizes (odd chroma too), a smooth map that stays inside (the grid's AVX2 spans),
    // one that reaches past the borders (fill and clamping), both table kinds; one stride
    // past the AVX2 kernel's 16-bit limit.
    let barrel = |w: usize, h: usize| {
        let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
        move |x: f64, y: f64| {
            let (dx, dy) = ((x - cx) / cx, (y - cy) / cy);
            let k = 1.0 - 0.02 * (dx * dx + dy * dy);
            (cx + (x - cx) * k, cy + (y - cy) * k)
        }
    };
    let beyond = |x: f64, y: f64| (1.1 * x - 0.05 * y - 6.3, 1.05 * y + 0.02 * x - 3.7);
    let cases: [(usize, usize, usize, usize); 3] =
        [(131, 77, 13, 7), (96, 57, 32, 16), (37, 21, 40_000 - 37, 1)];
    for (w, h, pad_y, pad_c) in cases {
        let color = crate::color::ColorInfo::default();
        let mut src = Yuv420::new(w, h, color);
        src.y = texture(w, h);
        src.u = texture(src.chroma_width(), src.chroma_height());
        src.v = src.u.iter().map(|&p| 255 - p).collect();
        // Two layouts: a per-pixel table re-indexes itself for the first stride it meets
        // and takes a slower path for any other; both must give the packed result.
        let layouts = [
            padded(&src, pad_y, pad_c),
            padded(&src, pad_y + 5, pad_c + 3),
        ];
        let views: Vec<Planes> = layouts
            .iter()
            .map(|[y, u, v]| Planes::new(w, h, color, (&y.0, y.1), (&u.0, u.1), (&v.0, v.1)))
            .collect();
        let (ow, oh) = (w - 6, h + 3);
        let tables = [
            Yuv420Remap::from_fn(ow, oh, w, h, barrel(w, h)),
            Yuv420Remap::exact_from_fn(ow, oh, w, h, barrel(w, h)),
            Yuv420Remap::from_fn(ow, oh, w, h, beyond),
            Yuv420Remap::exact_from_fn(ow, oh, w, h, beyond),
        ];
        assert_eq!(tables[0].luma.is_grid(), crate::cpu::have_avx2(), "{w}x{h}");
        assert!(!tables[1].luma.is_grid() && !tables[1].chroma.is_grid());
        for (k, t) in tables.iter().enumerate() {
            let mut want = Yuv420::new(0, 0, color);
            let mut got = Yuv420::new(0, 0, color);
            t.apply(&src, &mut want);
            for (view, again) in views.iter().chain(&views).zip([0, 0, 1, 1]) {
                t.apply(*view, &mut got);
                let strides = (view.y().1, view.u().1);
                assert_eq!(
                    got, want,
                    "{w}x{h} strides {strides:?} ({again}), table {k}"
                );
            }
        }
    }
}

#[test]
fn affine_maps_on_the_grid_are_exact() {
    let src = texture(100, 60);
    let map = |x: f64, y: f64| (0.9 * x + 0.1 * y + 2.37, 0.95 * y - 0.05 * x + 1.73);
    let grid = RemapTable::from_fn(90, 50, 100, 60, map);
    let exact = RemapTable::exact_from_fn(90, 50, 100, 60, map);
    assert_eq!(grid.is_grid(), crate::cpu::have_avx2());
    let (mut a, mut b) = (vec![0; 90 * 50], vec![0; 90 * 50]);
    grid.apply(&src, &mut a, 0);
    exact.apply(&src, &mut b, 0);
    let max = a
        .iter()
        .zip(&b)
        .map(|(&p, &q)| p.abs_diff(q))
        .max()
        .unwrap();
    assert!(max <= 1, "max difference {max}");
}
