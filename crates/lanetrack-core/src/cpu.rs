//! What this CPU can do beyond the baseline target, and running a kernel compiled for it.
//!
//! The crate builds for baseline x86-64 (SSE2) so one binary runs everywhere. Kernels whose
//! loops the compiler vectorises are compiled a second time for AVX2 with `multiversion`, which
//! picks at run time; hand-written intrinsics (`remap::simd`) check [`have_avx2`] themselves.

/// Whether the CPU supports AVX2 (`std` caches the answer after the first call).
#[inline]
pub fn have_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
