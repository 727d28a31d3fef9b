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

/// Fill `dst` with bilinear samples of `src` (`src_w` wide) along the positions
/// `start + k·step` (16.16 fixed point, rounding offset included), `k = 0..dst.len()`.
///
/// # Safety
/// The CPU must support AVX2 ([`crate::cpu::have_avx2`]), and for every `k` the position's integer part
/// `(x0, y0)` must satisfy `x0 + 3 < src_w` or `y0 + 2 < src_h`, plus `x0 + 1 < src_w`,
/// `y0 + 1 < src_h`: each gather reads four bytes from the top-left of the footprint and four
/// from the row below, so the bytes up to `(y0 + 1)·src_w + x0 + 3` must exist in `src`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) unsafe fn span_avx2(
    src: &[u8],
    src_w: usize,
    start: [i64; 2],
    step: [i64; 2],
    dst: &mut [u8],
) {
    let n = dst.len();
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let w = _mm256_set1_epi32(src_w as i32);
    let byte = _mm256_set1_epi32(0xff);
    let half = _mm256_set1_epi32(1 << 15);
    // Low byte of each 32-bit lane to the front of its 128-bit half, then both halves together.
    let pick = _mm256_setr_epi8(
        0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 0, 4, 8, 12, -1, -1, -1, -1,
        -1, -1, -1, -1, -1, -1, -1, -1,
    );
    let join = _mm256_setr_epi32(0, 4, 1, 1, 1, 1, 1, 1);
    let base = src.as_ptr() as *const i32;
    let mut k = 0;
    while k + 8 <= n {
        // Positions fit in i32: the caller's span lies inside the source (< 32768 px).
        let sx0 = (start[0] + step[0] * k as i64) as i32;
        let sy0 = (start[1] + step[1] * k as i64) as i32;
        let sx = _mm256_add_epi32(
            _mm256_set1_epi32(sx0),
            _mm256_mullo_epi32(lanes, _mm256_set1_epi32(step[0] as i32)),
        );
        let sy = _mm256_add_epi32(
            _mm256_set1_epi32(sy0),
            _mm256_mullo_epi32(lanes, _mm256_set1_epi32(step[1] as i32)),
        );
        let x0 = _mm256_srai_epi32::<16>(sx);
        let y0 = _mm256_srai_epi32::<16>(sy);
        let fx = _mm256_and_si256(_mm256_srai_epi32::<8>(sx), byte);
        let fy = _mm256_and_si256(_mm256_srai_epi32::<8>(sy), byte);
        let idx = _mm256_add_epi32(_mm256_mullo_epi32(y0, w), x0);
        // SAFETY: the caller guarantees every footprint's four top and four bottom bytes are
        // inside `src`; scale 1 makes the indices byte offsets.
        let top = unsafe { _mm256_i32gather_epi32::<1>(base, idx) };
        let bot = unsafe { _mm256_i32gather_epi32::<1>(base, _mm256_add_epi32(idx, w)) };
        let a = _mm256_and_si256(top, byte);
        let b = _mm256_and_si256(_mm256_srli_epi32::<8>(top), byte);
        let c = _mm256_and_si256(bot, byte);
        let d = _mm256_and_si256(_mm256_srli_epi32::<8>(bot), byte);
        // t = a·(256 − fx) + b·fx, written as a·256 + (b − a)·fx (same value, one multiply).
        let t = _mm256_add_epi32(
            _mm256_slli_epi32::<8>(a),
            _mm256_mullo_epi32(_mm256_sub_epi32(b, a), fx),
        );
        let u = _mm256_add_epi32(
            _mm256_slli_epi32::<8>(c),
            _mm256_mullo_epi32(_mm256_sub_epi32(d, c), fx),
        );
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
        k += 8;
    }
    for (j, d) in dst.iter_mut().enumerate().skip(k) {
        let sx = start[0] + step[0] * j as i64;
        let sy = start[1] + step[1] * j as i64;
        let (x0, y0) = ((sx >> 16) as usize, (sy >> 16) as usize);
        let (fx, fy) = (((sx >> 8) & 0xff) as u32, ((sy >> 8) & 0xff) as u32);
        *d = super::blend(src, src_w, y0 * src_w + x0, fx, fy);
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    #[test]
    fn matches_the_scalar_formula() {
        if !crate::cpu::have_avx2() {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let (w, h) = (97usize, 41usize);
        let src: Vec<u8> = (0..w * h).map(|i| (i * 37 % 253) as u8).collect();
        // A slanted span with fractional steps in both directions, 29 samples (8-wide + tail).
        let start = [(3i64 << 16) + 12345, (5i64 << 16) + 777];
        let step = [(1i64 << 16) + 4321, 3001];
        let mut got = vec![0u8; 29];
        // SAFETY: AVX2 checked above; positions run x 3..34, y 5..7, far inside the 97x41 source.
        unsafe { span_avx2(&src, w, start, step, &mut got) };
        for (k, &g) in got.iter().enumerate() {
            let sx = start[0] + step[0] * k as i64;
            let sy = start[1] + step[1] * k as i64;
            let (x0, y0) = ((sx >> 16) as usize, (sy >> 16) as usize);
            let (fx, fy) = (((sx >> 8) & 0xff) as u32, ((sy >> 8) & 0xff) as u32);
            assert_eq!(
                g,
                crate::remap::blend(&src, w, y0 * w + x0, fx, fy),
                "sample {k}"
            );
        }
    }
}
