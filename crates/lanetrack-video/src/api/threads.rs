//! How many threads FFmpeg's decoder and libx264 get for a run: what their automatic settings
//! would pick for the cores the run may use, and more decoder frame threads when no video is
//! written; and the most worker threads a run accepts.

use lanetrack_core::range::Expected;

/// Most worker threads one run accepts: more only costs memory (each holds frames in flight).
pub const MAX_THREADS: usize = 256;

/// What `threads` and `cpu_limit` accept.
pub const THREADS_RANGE: Expected = Expected::closed(1.0, MAX_THREADS as f64);

/// FFmpeg's decoder and libx264 threads for a run bounded to `cores`: what their automatic
/// settings pick on a machine with that many cores (the decoder `cores + 1` frame threads,
/// libx264 1.5 per core: both pipeline frames, so a thread more than cores keeps them busy;
/// exactly `cores` threads made x264 measurably slower, see docs/benchmarks.md). One core
/// means one thread each, and then FFmpeg runs on the calling stage's thread, inside its permit.
pub(super) fn ffmpeg_threads(cores: usize) -> (usize, usize) {
    match cores {
        0 | 1 => (1, 1),
        n => (n + 1, n * 3 / 2),
    }
}

/// FFmpeg's frame threads for a run that writes no video and is not bounded, for frames of
/// `(width, height)`: decoding is then most of the work, and with FFmpeg's automatic
/// `cores + 1` its threads often all wait on each other's rows while the lane stages have
/// nothing queued, leaving a core idle (even a plain `ffmpeg -f null` decode leaves part of a
/// core idle). More frames in flight fill those gaps, each holding a decoded picture: up to
/// `cores + 1` more, while their pictures stay within [`EXTRA_DECODE_FRAMES_BYTES`]. Measured
/// (docs/benchmarks.md) on two cores: at 720p and 1080p the three extra threads make the run
/// 3-8 % faster; at 4K, where a picture is 12 MB, three, four and six threads ran within 2 %
/// of each other and peaked at 233, 271 and 299 MB, so a 4K run gets none. A run that writes
/// video keeps the automatic count: x264 needs the cores.
pub(super) fn numbers_only_decode_threads(cores: usize, (width, height): (usize, usize)) -> usize {
    match cores {
        0 | 1 => 0,
        n => {
            let picture = width * height * 3 / 2;
            let extra = match picture {
                0 => 0,
                p => (EXTRA_DECODE_FRAMES_BYTES / p).min(n + 1),
            };
            // FFmpeg's own ceiling for automatic frame threads.
            (n + 1 + extra).min(16)
        }
    }
}

/// Decoded pictures the extra frame threads of [`numbers_only_decode_threads`] may hold: three
/// 1080p ones (3.1 MB each), no 4K one (12.4 MB).
const EXTRA_DECODE_FRAMES_BYTES: usize = 10 << 20;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_only_runs_fill_the_decoder_with_frames_while_they_are_small() {
        // Two cores: FFmpeg's automatic three frame threads, and three more up to 1080p.
        assert_eq!(numbers_only_decode_threads(2, (1280, 720)), 6);
        assert_eq!(numbers_only_decode_threads(2, (1920, 1080)), 6);
        assert_eq!(numbers_only_decode_threads(2, (2560, 1440)), 4);
        assert_eq!(numbers_only_decode_threads(2, (3840, 2160)), 3);
        // One core: the decoder runs on the calling stage (FFmpeg's own choice).
        assert_eq!(numbers_only_decode_threads(1, (1280, 720)), 0);
        // Many cores: FFmpeg's ceiling, and the same memory bound on the extra frames.
        assert_eq!(numbers_only_decode_threads(32, (1280, 720)), 16);
        assert_eq!(numbers_only_decode_threads(8, (1920, 1080)), 12);
        assert_eq!(numbers_only_decode_threads(8, (3840, 2160)), 9);
        // A stream that does not say its size gets no extra threads rather than sixteen.
        assert_eq!(numbers_only_decode_threads(2, (0, 0)), 3);
    }
}
