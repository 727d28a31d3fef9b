//! AVX2 kernel for the grid remap's interior spans: eight output samples per step.
//!
//! Why `unsafe` and intrinsics: the scalar loop spends ~25 instructions per sample on index
//! arithmetic, four byte loads and two lerps, and the compiler cannot vectorise it for the
//! baseline x86-64 target (no gathers in SSE2). With AVX2, two 32-bit gathers fetch the
//! 2x2 footprints of eight samples and the lerps run eight-wide; the measured gain is in
//! `benches/undistort.rs` and docs/benchmarks.md. The results are bit-identical to the scalar
//! path (same fixed-point formula), which `tests` below check.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Fill `dst` with bilinear samples of `src` (rows `stride` bytes apart) along the positions
/// `start + k·step` (16.16 fixed point, rounding offset included), `k = 0..dst.len()`.
///
/// # Safety
/// The CPU must support AVX2 ([`crate::cpu::have_avx2`]), `stride` must be below 32768, and for
/// every `k` the position's integer part `(x0, y0)` must lie inside the plane's `src_w x src_h`
/// with its 2x2 footprint (`x0 + 1 < src_w <= stride`, `y0 + 1 < src_h`): each gather reads four
/// bytes from the top-left of the footprint and four from the row below, so the bytes up to
/// `(y0 + 1)·stride + x0 + 3` must exist in `src` (true when `y0 + 2 < src_h`, or when
/// `x0 + 3 < src_w` on a plane whose last row is complete).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) unsafe fn span_avx2(
    src: &[u8],
    stride: usize,
    start: [i64; 2],
    step: [i64; 2],
    dst: &mut [u8],
) {
    let n = dst.len();
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let byte = _mm256_set1_epi32(0xff);
    let half = _mm256_set1_epi32(1 << 15);
    let high_word = _mm256_set1_epi32(0xffff_0000_u32 as i32);
    // (1, stride) word pairs: `madd` of (x0, y0) pairs with it is the byte offset
    // y0·stride + x0 (all below 32768: the caller's positions lie inside the source, and
    // `apply` only takes this path for strides and heights below that).
    let one_w = _mm256_set1_epi32(1 | (stride as i32) << 16);
    let w = _mm256_set1_epi32(stride as i32);
    // The two low bytes of each 32-bit lane (a footprint's left and right pixel) as two 16-bit
    // words, so one `madd` per row does the horizontal lerp.
    let spread = _mm256_setr_epi8(
        0, -1, 1, -1, 4, -1, 5, -1, 8, -1, 9, -1, 12, -1, 13, -1, 0, -1, 1, -1, 4, -1, 5, -1, 8,
        -1, 9, -1, 12, -1, 13, -1,
    );
    // Low byte of each 32-bit lane to the front of its 128-bit half, then both halves together.
    let pick = _mm256_setr_epi8(
        0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 0, 4, 8, 12, -1, -1, -1, -1,
        -1, -1, -1, -1, -1, -1, -1, -1,
    );
    let join = _mm256_setr_epi32(0, 4, 1, 1, 1, 1, 1, 1);
    let base = src.as_ptr() as *const i32;
    // Positions fit in i32: the caller's span lies inside the source (< 32768 px).
    let mut sx = _mm256_add_epi32(
        _mm256_set1_epi32(start[0] as i32),
        _mm256_mullo_epi32(lanes, _mm256_set1_epi32(step[0] as i32)),
    );
    let mut sy = _mm256_add_epi32(
        _mm256_set1_epi32(start[1] as i32),
        _mm256_mullo_epi32(lanes, _mm256_set1_epi32(step[1] as i32)),
    );
    let advance = [0, 1].map(|k| _mm256_set1_epi32((step[k] * 8) as i32));
    let mut k = 0;
    while k + 8 <= n {
        let xy = _mm256_or_si256(_mm256_srli_epi32::<16>(sx), _mm256_and_si256(sy, high_word));
        let idx = _mm256_madd_epi16(xy, one_w);
        let fx = _mm256_and_si256(_mm256_srai_epi32::<8>(sx), byte);
        let fy = _mm256_and_si256(_mm256_srai_epi32::<8>(sy), byte);
        // SAFETY: the caller guarantees every footprint's four top and four bottom bytes are
        // inside `src`; scale 1 makes the indices byte offsets.
        let top = unsafe { _mm256_i32gather_epi32::<1>(base, idx) };
        let bot = unsafe { _mm256_i32gather_epi32::<1>(base, _mm256_add_epi32(idx, w)) };
        // (256 − fx, fx) word pairs: t = a·(256 − fx) + b·fx, the same value as the scalar
        // a·256 + (b − a)·fx, in one instruction.
        let wx = _mm256_or_si256(
            _mm256_sub_epi32(_mm256_set1_epi32(256), fx),
            _mm256_slli_epi32::<16>(fx),
        );
        let t = _mm256_madd_epi16(_mm256_shuffle_epi8(top, spread), wx);
        let u = _mm256_madd_epi16(_mm256_shuffle_epi8(bot, spread), wx);
        let v = _mm256_add_epi32(
            _mm256_add_epi32(
                _mm256_slli_epi32::<8>(t),
                _mm256_mullo_epi32(_mm256_sub_epi32(u, t), fy),
            ),
            half,
        );
        let v = _mm256_srli_epi32::<16>(v);
        let packed = _mm256_permutevar8x32_epi32(_mm256_shuffle_epi8(v, pick), join);
        let bytes = _mm256_castsi256_si128(packed);
        // SAFETY: k + 8 <= n, so eight bytes from dst[k] are inside `dst`.
        unsafe { _mm_storel_epi64(dst.as_mut_ptr().add(k) as *mut __m128i, bytes) };
        sx = _mm256_add_epi32(sx, advance[0]);
        sy = _mm256_add_epi32(sy, advance[1]);
        k += 8;
    }
    for (j, d) in dst.iter_mut().enumerate().skip(k) {
        let sx = start[0] + step[0] * j as i64;
        let sy = start[1] + step[1] * j as i64;
        let (x0, y0) = ((sx >> 16) as usize, (sy >> 16) as usize);
        let (fx, fy) = (((sx >> 8) & 0xff) as u32, ((sy >> 8) & 0xff) as u32);
        *d = super::sample::blend(src, stride, y0 * stride + x0, fx, fy);
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    /// `span_avx2` against the scalar formula at every sample.
    fn check(src: &[u8], w: usize, start: [i64; 2], step: [i64; 2], n: usize) {
        let mut got = vec![0u8; n];
        // SAFETY: AVX2 checked by the callers; their positions stay inside the source with the
        // margins `span_avx2` needs.
        unsafe { span_avx2(src, w, start, step, &mut got) };
        for (k, &g) in got.iter().enumerate() {
            let sx = start[0] + step[0] * k as i64;
            let sy = start[1] + step[1] * k as i64;
            let (x0, y0) = ((sx >> 16) as usize, (sy >> 16) as usize);
            let (fx, fy) = (((sx >> 8) & 0xff) as u32, ((sy >> 8) & 0xff) as u32);
            let want = crate::remap::sample::blend(src, w, y0 * w + x0, fx, fy);
            assert_eq!(g, want, "sample {k} of start {start:?} step {step:?}");
        }
    }

    #[test]
    fn matches_the_scalar_formula() {
        if !crate::cpu::have_avx2() {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let (w, h) = (97usize, 41usize);
        let src: Vec<u8> = (0..w * h).map(|i| (i * 37 % 253) as u8).collect();
        // A slanted span with fractional steps in both directions, 29 samples (8-wide + tail).
        check(
            &src,
            w,
            [(3 << 16) + 12345, (5 << 16) + 777],
            [(1 << 16) + 4321, 3001],
            29,
        );
    }

    proptest::proptest! {
        /// Any span inside the source: steps up and down both axes, extreme weights included.
        #[test]
        fn matches_the_scalar_formula_on_random_spans(
            w in 8usize..300,
            fx0 in 0i64..65536,
            fy0 in 0i64..65536,
            step_x in -(3i64 << 16)..(3 << 16),
            step_y in -(1i64 << 16)..(1 << 16),
            n in 1usize..40,
            seed in 0u32..1000,
        ) {
            if !crate::cpu::have_avx2() {
                return Ok(());
            }
            let h = 64usize;
            let src: Vec<u8> = (0..w * h).map(|i| (((i as u32 * 2654435761) ^ seed) >> 13) as u8).collect();
            // Start where the whole span, plus the kernel's margins, stays inside.
            let reach = |step: i64| (step * (n as i64 - 1)).abs();
            let (lo_x, hi_x) = (reach(step_x.min(0)), ((w as i64 - 4) << 16) - reach(step_x.max(0)));
            let (lo_y, hi_y) = (reach(step_y.min(0)), ((h as i64 - 3) << 16) - reach(step_y.max(0)));
            proptest::prop_assume!(lo_x < hi_x && lo_y < hi_y);
            let x = lo_x + (fx0 * 7919) % (hi_x - lo_x);
            let y = lo_y + (fy0 * 7919) % (hi_y - lo_y);
            check(&src, w, [x, y], [step_x, step_y], n);
        }
    }
}
