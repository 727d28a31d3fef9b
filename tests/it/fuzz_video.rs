//! A seeded mutation fuzzer over the bundled sample: byte flips, cuts, inserted
//! garbage and swapped MP4 boxes. Every case must end without a panic or a crash, within 60 s,
//! and leave at the target path either nothing or a video that decodes cleanly; no temporary
//! file may be left behind.
//!
//! The must-hold is 500 cases: `LANETRACK_FUZZ_CASES=500 cargo test --release --test
//! it fuzz_video::`. By default 48 run (a few minutes of CI). `LANETRACK_FUZZ_SEED` picks another
//! seed (default 19). The cases are split over four tests so the harness runs them side by side;
//! a failure names its case, and the same seed and case number make the same input again.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::common::*;

const DEFAULT_CASES: u64 = 48;
const DEFAULT_SEED: u64 = 19;
const CHUNKS: u64 = 4;
/// A case that takes longer than this has hung (a one-second clip takes a few seconds).
const CASE_TIMEOUT: Duration = Duration::from_secs(60);

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// SplitMix64: a small, well-mixed generator, so a case is reproducible from (seed, case).
struct Rng(u64);

impl Rng {
    fn new(seed: u64, case: u64) -> Self {
        let mut r = Rng(seed ^ case.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        r.next();
        r
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (n > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Every MP4 box (offset, length), descending into the containers that hold other boxes.
fn boxes(data: &[u8]) -> Vec<(usize, usize, usize)> {
    const CONTAINERS: [&[u8; 4]; 9] = [
        b"moov", b"trak", b"mdia", b"minf", b"stbl", b"edts", b"dinf", b"udta", b"mvex",
    ];
    let mut out = Vec::new();
    let mut stack = vec![(0usize, data.len(), 0usize)];
    while let Some((start, end, depth)) = stack.pop() {
        let mut at = start;
        while at + 8 <= end {
            let size = u32::from_be_bytes(data[at..at + 4].try_into().unwrap()) as usize;
            if size < 8 || at + size > end {
                break;
            }
            out.push((at, size, depth));
            let kind = &data[at + 4..at + 8];
            if CONTAINERS.iter().any(|c| &c[..] == kind) {
                stack.push((at + 8, at + size, depth + 1));
            }
            at += size;
        }
    }
    out
}

/// One mutation of `base`, chosen and shaped by `rng`; its name says what was done.
fn mutate(base: &[u8], rng: &mut Rng) -> (Vec<u8>, String) {
    let mut data = base.to_vec();
    match rng.below(4) {
        0 => {
            let n = 1 + rng.below(64);
            for _ in 0..n {
                let i = rng.below(data.len());
                data[i] ^= 1 << rng.below(8);
            }
            (data, format!("{n} bit flips"))
        }
        1 => {
            if rng.below(2) == 0 {
                let at = rng.below(data.len());
                data.truncate(at);
                (data, format!("cut at byte {at}"))
            } else {
                let at = rng.below(data.len());
                let len = 1 + rng.below((data.len() - at).min(65536));
                data.drain(at..at + len);
                (data, format!("{len} bytes removed at {at}"))
            }
        }
        2 => {
            let at = rng.below(data.len());
            let len = 1 + rng.below(8192);
            let garbage: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
            data.splice(at..at, garbage);
            (data, format!("{len} bytes of garbage inserted at {at}"))
        }
        _ => {
            // Two boxes at the same depth change places (a whole box each, so sizes stay
            // consistent and only the order, and every offset into mdat, is wrong).
            let all = boxes(&data);
            let depth = all[rng.below(all.len())].2;
            let same: Vec<_> = all.iter().filter(|b| b.2 == depth).collect();
            let (a, b) = (same[rng.below(same.len())], same[rng.below(same.len())]);
            let (first, second) = if a.0 <= b.0 { (a, b) } else { (b, a) };
            if first.0 + first.1 > second.0 {
                // The same box, or nested: swap its halves instead.
                let (at, len) = (first.0, first.1);
                data[at..at + len].rotate_left(len / 2);
                return (data, format!("box at {at} rotated by half"));
            }
            let mut swapped = data[..first.0].to_vec();
            swapped.extend_from_slice(&data[second.0..second.0 + second.1]);
            swapped.extend_from_slice(&data[first.0 + first.1..second.0]);
            swapped.extend_from_slice(&data[first.0..first.0 + first.1]);
            swapped.extend_from_slice(&data[second.0 + second.1..]);
            let name = |o: usize| String::from_utf8_lossy(&data[o + 4..o + 8]).into_owned();
            let what = format!(
                "boxes {} at {} and {} at {} swapped",
                name(first.0),
                first.0,
                name(second.0),
                second.0
            );
            (swapped, what)
        }
    }
}

/// The base input: the first second of the bundled sample (video and audio), stream-copied.
fn base(dir: &Path) -> Vec<u8> {
    let clip = from_sample(dir, "base.mp4", &["-t", "1", "-c", "copy"]);
    std::fs::read(clip).unwrap()
}

/// What ffmpeg complains about decoding `path` with `map` (e.g. `-map 0:v`); empty = clean.
fn decode_errors_of(path: &Path, map: &[&str]) -> String {
    let out = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-i"])
        .arg(path)
        .args(map)
        .args(["-f", "null", "-"])
        .output()
        .expect("ffmpeg");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn hidden_temporaries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().contains(".partial-"))
        .collect()
}

fn fuzz_chunk(chunk: u64) {
    let cases = env_u64("LANETRACK_FUZZ_CASES", DEFAULT_CASES);
    let seed = env_u64("LANETRACK_FUZZ_SEED", DEFAULT_SEED);
    let dir = tempfile::tempdir().unwrap();
    let base = base(dir.path());
    let (mut ran, mut with_video) = (0, 0);
    for case in (chunk..cases).step_by(CHUNKS as usize) {
        let mut rng = Rng::new(seed, case);
        let (data, what) = mutate(&base, &mut rng);
        let work = dir.path().join(format!("case{case}"));
        std::fs::create_dir(&work).unwrap();
        let input = work.join("in.mp4");
        std::fs::write(&input, &data).unwrap();
        let out = work.join("out.mp4");
        let report = work.join("out.jsonl");
        let label = format!("seed {seed} case {case} ({what})");
        let a = lanetrack()
            .args([
                "run",
                "--quiet",
                "--preset",
                "ultrafast",
                "--threads",
                "1",
                "-o",
            ])
            .arg(&out)
            .arg("--report")
            .arg(&report)
            .arg(&input)
            .timeout(CASE_TIMEOUT)
            .assert();
        let o = a.get_output();
        let stderr = String::from_utf8_lossy(&o.stderr);
        // No exit code: killed by the timeout (a hang) or by a signal (a crash).
        let code = o.status.code();
        assert!(
            matches!(code, Some(0) | Some(1)),
            "{label}: exit {:?} (a hang or a crash): {stderr}",
            o.status
        );
        assert!(!stderr.contains("panicked"), "{label}: {stderr}");
        if out.exists() {
            // The video lanetrack encoded must decode cleanly; copied audio carries whatever
            // damage the input's had (it is copied unchanged), so for the whole file ffmpeg
            // need only get through it.
            let errors = decode_errors_of(&out, &["-map", "0:v"]);
            assert!(
                errors.is_empty(),
                "{label}: video does not decode: {errors}"
            );
            let whole = std::process::Command::new("ffmpeg")
                .args(["-v", "error", "-nostdin", "-i"])
                .arg(&out)
                .args(["-f", "null", "-"])
                .output()
                .unwrap();
            assert!(
                whole.status.success(),
                "{label}: ffmpeg cannot read the output"
            );
            assert!(
                !frame_times(&out).is_empty(),
                "{label}: output has no frames"
            );
            with_video += 1;
        } else {
            assert_eq!(code, Some(1), "{label}: exit 0 without a video");
        }
        assert_eq!(
            hidden_temporaries(&work),
            Vec::<PathBuf>::new(),
            "{label}: temporaries left"
        );
        std::fs::remove_dir_all(&work).unwrap();
        ran += 1;
    }
    // Seen with --nocapture: how much of the chunk got far enough to write a video.
    println!("fuzz chunk {chunk}: {ran} cases, {with_video} wrote a video that decodes cleanly");
}

#[test]
fn fuzz_chunk_0() {
    fuzz_chunk(0);
}

#[test]
fn fuzz_chunk_1() {
    fuzz_chunk(1);
}

#[test]
fn fuzz_chunk_2() {
    fuzz_chunk(2);
}

#[test]
fn fuzz_chunk_3() {
    fuzz_chunk(3);
}

#[test]
fn mutations_are_reproducible_and_varied() {
    let dir = tempfile::tempdir().unwrap();
    let base = base(dir.path());
    assert!(boxes(&base)
        .iter()
        .any(|b| &base[b.0 + 4..b.0 + 8] == b"moov"));
    let mut kinds = std::collections::BTreeSet::new();
    for case in 0..64 {
        let (a, what) = mutate(&base, &mut Rng::new(DEFAULT_SEED, case));
        let (b, again) = mutate(&base, &mut Rng::new(DEFAULT_SEED, case));
        assert!(a == b && what == again, "case {case} is not reproducible");
        assert_ne!(a, base, "case {case} ({what}) changed nothing");
        kinds.insert(what.split(' ').nth(1).unwrap_or("").to_string());
    }
    assert!(kinds.len() >= 4, "{kinds:?}");
}
