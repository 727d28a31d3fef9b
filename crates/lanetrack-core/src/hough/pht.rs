//! The progressive probabilistic Hough transform: line segments from an edge plane.
//!
//! Edge pixels are visited in a pseudo-random order. Each one votes for every line through it in
//! the allowed angle bands; as soon as one of those lines has `votes` votes, the line is followed
//! through the edge plane in both directions (bridging gaps up to `max_gap`), and if the run is
//! long enough it becomes a segment and its pixels leave the plane, taking their votes with them.
//! So a strong line is found after a fraction of its pixels have voted, and its pixels never
//! vote for anything else: cheaper than a full transform, and it yields end points, which the
//! standard transform (`imageproc::hough::detect_lines`) does not. Restricting each pixel's
//! votes to its gradient direction (as the detector runs it) is faster again; `benches/hough.rs`
//! compares all three, with the figures in `docs/benchmarks.md`.
//!
//! The order comes from a fixed-seed generator, so a frame always gives the same segments (the
//! report must not depend on thread scheduling).

use super::canny::{EDGE, NO_ANGLE};

/// One detected segment, in the coordinates of the plane it was found in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub x1: f64,
    pub y1: f64,
    pub x2: f64,
    pub y2: f64,
}

impl Segment {
    pub fn length(&self) -> f64 {
        (self.x2 - self.x1).hypot(self.y2 - self.y1)
    }
}

/// Transform parameters, fixed for a video.
#[derive(Clone, Debug)]
pub struct PhtParams {
    /// Normals `(cos θ, sin θ)` of the lines that may be voted for, one per degree, in fixed
    /// point (× 2^`FX`): integer votes are about twice as fast as rounding floats (measured in
    /// `benches/hough.rs`), and 1/1024 px is far below the 1 px rho bins.
    normals: Vec<(i32, i32)>,
    /// Index into `normals` of each whole degree, `usize::MAX` for degrees not voted for.
    index_of_degree: [usize; 180],
    /// Votes before a line is followed.
    pub votes: u32,
    /// Shortest segment kept (its longer extent, pixels).
    pub min_length: f64,
    /// Longest run of missing pixels bridged while following a line.
    pub max_gap: usize,
}

impl PhtParams {
    /// Lines leaning between `min_lean_deg` and `max_lean_deg` from the horizontal, either way.
    pub fn new(
        min_lean_deg: f64,
        max_lean_deg: f64,
        votes: u32,
        min_length: f64,
        max_gap: usize,
    ) -> Self {
        let mut normals = Vec::new();
        let mut index_of_degree = [usize::MAX; 180];
        // θ is the normal's angle; a line at lean φ (direction angle φ or 180° − φ) has its
        // normal at φ + 90° or 90° − φ.
        for (deg, index) in index_of_degree.iter_mut().enumerate() {
            let lean = (deg as f64 - 90.0).abs(); // lean of the line whose normal is at `deg`
            if (min_lean_deg..=max_lean_deg).contains(&lean) {
                let t = (deg as f64).to_radians();
                let fx = |v: f64| (v * (1 << FX) as f64).round() as i32;
                *index = normals.len();
                normals.push((fx(t.cos()), fx(t.sin())));
            }
        }
        PhtParams {
            normals,
            index_of_degree,
            votes,
            min_length,
            max_gap,
        }
    }
}

/// Scratch reused from frame to frame.
#[derive(Clone, Debug, Default)]
pub struct PhtScratch {
    acc: Vec<u16>,
    /// 0: no edge (or taken by a segment), 1: edge not yet voted, 2: edge that voted.
    mask: Vec<u8>,
    points: Vec<(u16, u16)>,
}

const FX: u32 = 10;
const UNVOTED: u8 = 1;
const VOTED: u8 = 2;

/// An edge pixel whose gradient direction is known votes only for lines whose normal is within
/// this many degrees of it: the gradient of a blurred step is within a few degrees of its true
/// normal, and the other ~100 angles would only add noise. This cuts the votes about tenfold;
/// measured in `benches/hough.rs`, it is what makes the transform cheaper than Canny.
const ANGLE_WINDOW_DEG: i32 = 5;

/// Segments of the `w x h` edge plane `edges` ([`EDGE`] = edge) into `out` (cleared first).
/// `angles`, when given, is each edge pixel's gradient direction
/// ([`super::canny::normal_angles`]), which restricts its votes.
// Over 120 lines: the progressive Hough transform's vote, peak test, walk and unvote share its
// accumulator and the remaining-pixel list in one hot loop (`benches/hough.rs` measures it).
pub fn segments(
    edges: &[u8],
    angles: Option<&[u8]>,
    w: usize,
    h: usize,
    p: &PhtParams,
    scratch: &mut PhtScratch,
    out: &mut Vec<Segment>,
) {
    out.clear();
    if w == 0 || h == 0 || p.normals.is_empty() || w > u16::MAX as usize || h > u16::MAX as usize {
        return;
    }
    let diag = ((w * w + h * h) as f64).sqrt().ceil() as i32;
    let n_rho = 2 * diag as usize + 1;
    let n_theta = p.normals.len();
    let s = scratch;
    s.acc.clear();
    s.acc.resize(n_theta * n_rho, 0);
    s.mask.clear();
    s.mask.extend(edges.iter().map(|&e| (e == EDGE) as u8));
    s.points.clear();
    for (y, row) in edges.chunks_exact(w).enumerate() {
        for (x, &e) in row.iter().enumerate() {
            if e == EDGE {
                s.points.push((x as u16, y as u16));
            }
        }
    }
    shuffle(&mut s.points);
    // Rounded rho, offset to be non-negative (`>>` floors, so adding half a unit rounds).
    let rho_of = |x: u16, y: u16, (c, sn): (i32, i32)| {
        (((x as i32 * c + y as i32 * sn + (1 << (FX - 1))) >> FX) + diag) as usize
    };
    let angles = angles.filter(|a| a.len() == edges.len());
    // The normals pixel `i` votes for: all, or those within the window of its gradient.
    let all: Vec<usize> = (0..n_theta).collect();
    let mut near: Vec<usize> = Vec::with_capacity(2 * ANGLE_WINDOW_DEG as usize + 1);
    let thetas_of = |i: usize, near: &mut Vec<usize>| match angles.map(|a| a[i]) {
        None | Some(NO_ANGLE) => false,
        Some(a) => {
            near.clear();
            for d in -ANGLE_WINDOW_DEG..=ANGLE_WINDOW_DEG {
                let t = p.index_of_degree[(a as i32 + d).rem_euclid(180) as usize];
                if t != usize::MAX {
                    near.push(t);
                }
            }
            true
        }
    };
    for k in 0..s.points.len() {
        let (x, y) = s.points[k];
        let i = y as usize * w + x as usize;
        if s.mask[i] != UNVOTED {
            continue; // taken by a segment found since
        }
        s.mask[i] = VOTED;
        let (mut best, mut best_t) = (0u16, 0usize);
        let ts = if thetas_of(i, &mut near) { &near } else { &all };
        for &t in ts {
            let a = &mut s.acc[t * n_rho + rho_of(x, y, p.normals[t])];
            *a = a.saturating_add(1);
            if *a > best {
                best = *a;
                best_t = t;
            }
        }
        if (best as u32) < p.votes {
            continue;
        }
        let (c, sn) = p.normals[best_t];
        // Direction along the line, stepped one pixel at a time along its major axis.
        let (dx, dy) = (-sn as f64, c as f64);
        let (sx, sy) = if dx.abs() > dy.abs() {
            (dx.signum(), dy / dx.abs())
        } else {
            (dx / dy.abs(), dy.signum())
        };
        let ends = [-1.0, 1.0].map(|dir| walk(&s.mask, w, h, x, y, sx * dir, sy * dir, p.max_gap));
        let (e0, e1) = (ends[0], ends[1]);
        let extent = ((e1.0 - e0.0).abs()).max((e1.1 - e0.1).abs()) as f64;
        if extent < p.min_length {
            continue;
        }
        // Take the segment's pixels (and their neighbours across it: Canny edges wobble by a
        // pixel) out of the plane; those that voted take their votes back.
        let steps = ((e1.0 - e0.0) as f64 / sx)
            .abs()
            .max(((e1.1 - e0.1) as f64 / sy).abs())
            .round() as usize;
        let (mut fx, mut fy) = (e0.0 as f64, e0.1 as f64);
        let across: [(isize, isize); 3] = if sx.abs() >= 1.0 {
            [(0, 0), (0, -1), (0, 1)]
        } else {
            [(0, 0), (-1, 0), (1, 0)]
        };
        for _ in 0..=steps {
            for (ax, ay) in across {
                let (px, py) = (fx.round() as isize + ax, fy.round() as isize + ay);
                if px < 0 || py < 0 || px >= w as isize || py >= h as isize {
                    continue;
                }
                let j = py as usize * w + px as usize;
                if s.mask[j] == VOTED {
                    let ts = if thetas_of(j, &mut near) { &near } else { &all };
                    for &t in ts {
                        let a = &mut s.acc[t * n_rho + rho_of(px as u16, py as u16, p.normals[t])];
                        *a = a.saturating_sub(1);
                    }
                }
                s.mask[j] = 0;
            }
            fx += sx;
            fy += sy;
        }
        out.push(Segment {
            x1: e0.0 as f64,
            y1: e0.1 as f64,
            x2: e1.0 as f64,
            y2: e1.1 as f64,
        });
    }
}

/// Follow the line from `(x, y)` by steps `(sx, sy)` while edge pixels keep coming (gaps of at
/// most `max_gap` bridged); returns the last edge pixel met.
// Over 7 parameters: the plane, its size, the start, the step and the gap are plain scalars of
// the transform's hot loop, called twice a peak; a struct would be built for each call.
#[allow(clippy::too_many_arguments)]
fn walk(
    mask: &[u8],
    w: usize,
    h: usize,
    x: u16,
    y: u16,
    sx: f64,
    sy: f64,
    max_gap: usize,
) -> (i32, i32) {
    let (mut fx, mut fy) = (x as f64, y as f64);
    let mut last = (x as i32, y as i32);
    let mut gap = 0;
    loop {
        fx += sx;
        fy += sy;
        let (px, py) = (fx.round() as i64, fy.round() as i64);
        if px < 0 || py < 0 || px >= w as i64 || py >= h as i64 {
            return last;
        }
        if mask[py as usize * w + px as usize] != 0 {
            gap = 0;
            last = (px as i32, py as i32);
        } else {
            gap += 1;
            if gap > max_gap {
                return last;
            }
        }
    }
}

/// Fisher–Yates with a fixed-seed xorshift: the same edge plane always gives the same order.
fn shuffle<T>(v: &mut [T]) {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    for i in (1..v.len()).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let j = (state % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An edge plane with a one-pixel line from `(x1, y1)` to `(x2, y2)`.
    fn plane_with_line(w: usize, h: usize, a: (f64, f64), b: (f64, f64)) -> Vec<u8> {
        let mut e = vec![0u8; w * h];
        let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs())).ceil() as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            e[y.round() as usize * w + x.round() as usize] = EDGE;
        }
        e
    }

    fn run(e: &[u8], w: usize, h: usize) -> Vec<Segment> {
        let p = PhtParams::new(20.0, 80.0, 15, 30.0, 3);
        let mut out = Vec::new();
        segments(e, None, w, h, &p, &mut PhtScratch::default(), &mut out);
        out
    }

    #[test]
    fn a_drawn_line_is_found_with_its_angle_and_end_points() {
        let (w, h) = (200, 120);
        // Leaning 50° from the horizontal, going up to the right.
        let (a, b) = (
            (40.0, 110.0),
            (40.0 + 90.0 / 50f64.to_radians().tan(), 20.0),
        );
        let segs = run(&plane_with_line(w, h, a, b), w, h);
        assert_eq!(segs.len(), 1, "{segs:?}");
        let s = segs[0];
        let lean = ((s.y2 - s.y1).abs())
            .atan2((s.x2 - s.x1).abs())
            .to_degrees();
        assert!((lean - 50.0).abs() < 1.0, "lean {lean}");
        // End points within two pixels of the drawn ones, in either order.
        let near = |p: (f64, f64), q: (f64, f64)| (p.0 - q.0).hypot(p.1 - q.1) < 2.0;
        let (p1, p2) = ((s.x1, s.y1), (s.x2, s.y2));
        assert!(
            (near(p1, a) && near(p2, b)) || (near(p1, b) && near(p2, a)),
            "{s:?}"
        );
    }

    #[test]
    fn lines_outside_the_lean_bands_and_short_ones_are_not_segments() {
        let (w, h) = (200, 120);
        let flat = plane_with_line(w, h, (10.0, 60.0), (190.0, 66.0)); // ~2°
        assert!(run(&flat, w, h).is_empty());
        let short = plane_with_line(w, h, (50.0, 50.0), (60.0, 70.0));
        assert!(run(&short, w, h).is_empty());
        assert!(run(&vec![0; w * h], w, h).is_empty());
    }

    #[test]
    fn two_lines_give_two_segments_in_a_repeatable_order() {
        let (w, h) = (240, 120);
        let mut e = plane_with_line(w, h, (20.0, 115.0), (100.0, 10.0));
        for (i, v) in plane_with_line(w, h, (220.0, 115.0), (140.0, 10.0))
            .into_iter()
            .enumerate()
        {
            e[i] |= v;
        }
        let a = run(&e, w, h);
        assert_eq!(a.len(), 2, "{a:?}");
        assert!(a.iter().any(|s| (s.x1 - s.x2) * (s.y1 - s.y2) < 0.0));
        assert!(a.iter().any(|s| (s.x1 - s.x2) * (s.y1 - s.y2) > 0.0));
        assert_eq!(a, run(&e, w, h));
    }
}
