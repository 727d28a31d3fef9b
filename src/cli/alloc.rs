//! The process's allocator policy (glibc's), which is the program's to set, not the library's:
//! the library's runs allocate the same either way, and a program embedding it may want its own.

/// Keep glibc's threshold for serving a block by `mmap` at its default (128 KiB) instead of
/// letting it rise. glibc raises it to the size of each `mmap`ed block freed (up to 32 MiB):
/// once the view's sampling readers free their pictures, the run's pictures and FFmpeg's frame
/// pools come from the heap arenas instead, where freed memory stays resident. Measured with
/// video written (two alternating runs each, GNU time, load 6-12): peak RSS on project_video
/// 205.9 / 209.6 MB without this, 201.0 / 201.2 with it; on the bench's 1080p25 clip 383.9 /
/// 386.7 against 362.8 / 361.5 MB; CPU time the same within noise (docs/benchmarks.md). Set
/// once at start: it only stops the threshold from moving.
pub fn keep_mmap_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets a glibc tuning parameter; it has no preconditions.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 128 * 1024);
    }
}

/// Hand the memory freed so far back to the system: called as a run starts its first frame,
/// once the view's sampling is done. The sampling readers decode on threads of their own, and
/// glibc keeps what a thread freed in that thread's arena, where the run's threads do not
/// reuse it. Measured on the project video writing video, three alternating runs each: peak
/// RSS 199.0–200.5 MB with this, 199.5–209.1 MB without, CPU time the same within noise.
pub fn release_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only walks glibc's own free lists; it has no preconditions.
    unsafe {
        libc::malloc_trim(0);
    }
}
