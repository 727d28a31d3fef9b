//! Finding each line's pixels in the combined mask: a histogram of the lower half for the two
//! bases, then sliding windows up the view; or, when a prior fit is known, a band around it.
//!
//! Pixels go straight into [`FitAccumulator`]s row by row, so a search allocates nothing; the
//! windows are recorded only when the caller asks for a [`SearchTrace`] (debug pictures).
//!
//! Everywhere the search looks it takes a row's pixels only when they form a stripe: a painted
//! line crosses a window row as one narrow run, while gravel, leaves, a barrier's face or the
//! texture of a shadow spread their pixels across it (see [`SearchParams::max_row_spread`]).
//! On bends the windows step sideways with the line's slope, and a line that leaves the side of
//! the view is followed only up to where it leaves (the fit rests on the rows below).

use super::fit::{fit_x, Fit, FitAccumulator};
use multiversion::multiversion;

/// The widest bird's-eye view the stack-allocated histogram supports.
pub const MAX_WIDTH: usize = 4096;

/// Search parameters in bird's-eye pixels, derived once per video from the config.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchParams {
    pub windows: usize,
    pub margin: usize,
    pub min_fill: f64,
    pub prior_margin: f64,
    pub refine_margin: f64,
    pub base_min: usize,
    pub base_max: usize,
    pub base_max_offset: f64,
    /// Bird's-eye column of the camera (vehicle centre).
    pub vehicle_x: f64,
    /// Box smoothing of the histogram, pixels (about a line width).
    pub smooth: usize,
    /// Largest standard deviation of the columns of one row's pixels inside a window or band,
    /// pixels: above it the row holds clutter, not one line, and none of its pixels count.
    /// `f64::INFINITY` turns the test off.
    pub max_row_spread: f64,
}

/// One sliding window, for debug pictures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub x0: usize,
    pub x1: usize,
    pub y0: usize,
    pub y1: usize,
    pub left: bool,
}

/// What a search looked at.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SearchTrace {
    pub windows: Vec<Window>,
    pub bases: Option<(usize, usize)>,
}

/// Add the set pixels of `mask` row `y` within columns `x0..x1` to `acc` when they form a
/// stripe (their columns' standard deviation at most `max_spread`); returns the count added.
#[inline]
/// The count, Σx and Σx² of the set pixels of `row`, whose first column is `x0`.
///
/// Branch-free, in chunks whose sums fit `u32` (64 columns below 8192: Σx² < 64·2²⁶ = 2³²),
/// and compiled for AVX2 too, so that it is vectorised: the set pixels of a band are
/// scattered, and a branch on each was most of the tracking search's time (`search_around`,
/// 2.7 % of a `--no-video` run). Integer sums: the same totals as one pixel at a time.
#[multiversion(targets("x86_64+avx2"))]
fn row_sums(row: &[u8], x0: usize) -> (u32, u64, u64) {
    const CHUNK: usize = 64;
    let (mut n, mut sx, mut sxx) = (0u32, 0u64, 0u64);
    for (c, chunk) in row.chunks(CHUNK).enumerate() {
        let base = x0 + c * CHUNK;
        if base + CHUNK > 8192 {
            // Wider than any bird's-eye view: the plain sums.
            for (i, &m) in chunk.iter().enumerate() {
                let (b, x) = (u64::from(m != 0), (base + i) as u64);
                n += b as u32;
                sx += b * x;
                sxx += b * x * x;
            }
            continue;
        }
        let (mut cn, mut csx, mut csxx) = (0u32, 0u32, 0u32);
        for (i, &m) in chunk.iter().enumerate() {
            let (b, x) = (u32::from(m != 0), (base + i) as u32);
            cn += b;
            csx += b * x;
            csxx += b * x * x;
        }
        n += cn;
        sx += u64::from(csx);
        sxx += u64::from(csxx);
    }
    (n, sx, sxx)
}

fn add_run(
    mask: &[u8],
    w: usize,
    y: usize,
    (x0, x1): (usize, usize),
    max_spread: f64,
    acc: &mut FitAccumulator,
) -> u32 {
    let row = &mask[y * w + x0..y * w + x1];
    let (n, sx, sxx) = row_sums(row, x0);
    if n == 0 {
        return 0;
    }
    let (nf, sx, sxx) = (n as f64, sx as f64, sxx as f64);
    // n²·variance = n·Σx² − (Σx)², compared without a division.
    if nf * sxx - sx * sx > max_spread * max_spread * nf * nf {
        return 0;
    }
    acc.add_row(y, n, sx, sxx);
    n
}

/// Column histogram of the lower half and the best pair of bases: the two columns, a plausible
/// lane width apart and centred near the vehicle, with the most pixels (√ of each count, so a
/// pair of two visible lines beats one strong line and noise).
pub fn find_bases(mask: &[u8], w: usize, h: usize, p: &SearchParams) -> Option<(usize, usize)> {
    if w == 0 || w > MAX_WIDTH || h < 2 {
        return None;
    }
    let mut hist = [0u32; MAX_WIDTH];
    for row in mask[(h / 2) * w..h * w].chunks_exact(w) {
        for (hc, &m) in hist.iter_mut().zip(row) {
            *hc += (m != 0) as u32;
        }
    }
    // Box-smooth over a line width so a line split between columns counts once.
    let mut smooth = [0f32; MAX_WIDTH];
    let r = p.smooth / 2;
    let mut acc = 0u32;
    for x in 0..w + r {
        if x < w {
            acc += hist[x];
        }
        if x > 2 * r {
            acc -= hist[x - 2 * r - 1];
        }
        if x >= r {
            smooth[x - r] = (acc as f32).sqrt();
        }
    }
    let mut best: Option<(f32, usize, usize)> = None;
    for xl in 0..w {
        if smooth[xl] == 0.0 {
            continue;
        }
        for xr in (xl + p.base_min)..=(xl + p.base_max).min(w - 1) {
            let centre = (xl + xr) as f64 / 2.0;
            if (centre - p.vehicle_x).abs() > p.base_max_offset || smooth[xr] == 0.0 {
                continue;
            }
            // The ego lane contains the car: one base on each side of it.
            if !((xl as f64) < p.vehicle_x && p.vehicle_x < xr as f64) {
                continue;
            }
            let score = smooth[xl] + smooth[xr];
            if best.is_none_or(|b| score > b.0) {
                best = Some((score, xl, xr));
            }
        }
    }
    best.map(|(_, l, r)| (l, r))
}

/// One line's sliding-window state.
struct Climb {
    /// Centre of the next window.
    cur: f64,
    /// Predicted shift from one window to the next.
    step: f64,
    /// Mean column of the last window with enough pixels (moved on by `step` across gaps).
    prev_mean: Option<f64>,
    /// The line has left the side of the view.
    done: bool,
}

/// Sliding windows from the bases up to the top of the view. Each window re-centres on the mean
/// of its pixels when it holds enough of them; otherwise it keeps the last step (so windows
/// follow a curve across the gaps of a dashed line). The step may be up to a whole margin, so the
/// windows keep up with a line crossing the view at 45° on a tight bend; once the next window's
/// centre is outside the view the line has left it, and its search stops there (searching on
/// would collect whatever lies along the view's edge).
pub fn sliding_windows(
    mask: &[u8],
    w: usize,
    h: usize,
    bases: (usize, usize),
    p: &SearchParams,
    mut trace: Option<&mut SearchTrace>,
) -> (FitAccumulator, FitAccumulator) {
    let mut accs = (FitAccumulator::new(h), FitAccumulator::new(h));
    let n = p.windows.max(1);
    let wh = h.div_ceil(n);
    if let Some(t) = trace.as_deref_mut() {
        t.bases = Some(bases);
    }
    // Both lines climb together, window by window: a window that finds too few pixels (a gap
    // in a dashed line) takes the step its partner measured at the same height, since the two
    // lines of a lane bend alike; with no partner either it keeps its own last step.
    let mut lines = [bases.0, bases.1].map(|b| Climb {
        cur: b as f64,
        step: 0.0,
        prev_mean: None,
        done: false,
    });
    let lim = p.margin as f64;
    for i in 0..n {
        let y1 = h.saturating_sub(i * wh);
        let y0 = y1.saturating_sub(wh);
        if y1 == y0 {
            break;
        }
        let mut measured = [None, None];
        for (k, line) in lines.iter_mut().enumerate() {
            // A centre outside the view: the line has left it.
            if line.done || line.cur < 0.0 || line.cur > (w - 1) as f64 {
                line.done = true;
                continue;
            }
            let x0 = (line.cur - lim).round().clamp(0.0, w as f64) as usize;
            let x1 = (line.cur + lim + 1.0).round().clamp(0.0, w as f64) as usize;
            if let Some(t) = trace.as_deref_mut() {
                t.windows.push(Window {
                    x0,
                    x1,
                    y0,
                    y1,
                    left: k == 0,
                });
            }
            // Per-window sums first: the window's own mean decides where the next one goes.
            let mut win = FitAccumulator::new(h);
            let mut count = 0u32;
            if x1 > x0 {
                for y in y0..y1 {
                    count += add_run(mask, w, y, (x0, x1), p.max_row_spread, &mut win);
                }
            }
            if k == 0 { &mut accs.0 } else { &mut accs.1 }.merge(&win);
            let area = ((x1 - x0) * (y1 - y0)) as f64;
            if let Some(mean) = win.mean_x().filter(|_| count as f64 >= p.min_fill * area) {
                // Predict the next window from the last step (the line's slope), limited to a
                // margin so one noisy window cannot throw the search off the line.
                if let Some(prev) = line.prev_mean {
                    line.step = (mean - prev).clamp(-lim, lim);
                    measured[k] = Some(line.step);
                }
                line.prev_mean = Some(mean);
                line.cur = mean;
            }
        }
        for k in 0..2 {
            let line = &mut lines[k];
            if line.done {
                continue;
            }
            if measured[k].is_none() {
                if let Some(partner) = measured[1 - k] {
                    line.step = partner;
                }
                line.prev_mean = line.prev_mean.map(|m| m + line.step);
            }
            line.cur += line.step;
        }
    }
    accs
}

/// Pixels within `margin` of each prior fit, in rows where they form a stripe (`max_spread`, as
/// [`SearchParams::max_row_spread`]).
pub fn search_around(
    mask: &[u8],
    (w, h): (usize, usize),
    prior: (&Fit, &Fit),
    margin: f64,
    max_spread: f64,
) -> (FitAccumulator, FitAccumulator) {
    let mut accs = (FitAccumulator::new(h), FitAccumulator::new(h));
    for y in 0..h {
        for (fit, acc) in [(prior.0, &mut accs.0), (prior.1, &mut accs.1)] {
            let xc = fit_x(fit, y as f64);
            let x0 = (xc - margin).round().clamp(0.0, w as f64) as usize;
            let x1 = (xc + margin + 1.0).round().clamp(0.0, w as f64) as usize;
            if x1 > x0 {
                add_run(mask, w, y, (x0, x1), max_spread, acc);
            }
        }
    }
    accs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SearchParams {
        SearchParams {
            windows: 5,
            margin: 4,
            min_fill: 0.01,
            prior_margin: 3.0,
            refine_margin: 2.0,
            base_min: 10,
            base_max: 30,
            base_max_offset: 8.0,
            vehicle_x: 20.0,
            smooth: 1,
            max_row_spread: f64::INFINITY,
        }
    }

    /// A 40x50 mask with vertical lines at the given columns (rows from `from` down).
    fn mask_with_lines(cols: &[usize], from: usize) -> Vec<u8> {
        let (w, h) = (40, 50);
        let mut m = vec![0u8; w * h];
        for y in from..h {
            for &c in cols {
                m[y * w + c] = 255;
            }
        }
        m
    }

    #[test]
    fn bases_are_the_lane_pair_not_the_strongest_column() {
        // A barrier at x=2 would make a lane centred too far from the vehicle.
        let p = SearchParams {
            base_max_offset: 2.0,
            ..params()
        };
        let mut m = mask_with_lines(&[2, 10, 31], 0);
        for y in 25..50 {
            m[y * 40 + 3] = 255;
        }
        assert_eq!(find_bases(&m, 40, 50, &p), Some((10, 31)));
    }

    #[test]
    fn no_pixels_no_bases() {
        assert_eq!(find_bases(&[0; 2000], 40, 50, &params()), None);
    }

    #[test]
    fn windows_collect_both_lines() {
        let m = mask_with_lines(&[10, 31], 0);
        let mut trace = SearchTrace::default();
        let (l, r) = sliding_windows(&m, 40, 50, (10, 31), &params(), Some(&mut trace));
        assert_eq!((l.pixels(), r.pixels()), (50, 50));
        assert_eq!(trace.windows.len(), 10);
        let lf = l.solve().unwrap();
        assert!((fit_x(&lf.fit, 25.0) - 10.0).abs() < 1e-6);
    }

    #[test]
    fn windows_follow_a_slanted_line() {
        let (w, h) = (40, 50);
        let mut m = vec![0u8; w * h];
        for y in 0..h {
            m[y * w + 5 + (h - 1 - y) / 3] = 255; // drifts right going up
        }
        let (l, _) = sliding_windows(&m, w, h, (5, 30), &params(), None);
        // Without the step prediction the windows fall off the line half way up (39 pixels).
        assert!(l.pixels() >= 45, "{}", l.pixels());
    }

    #[test]
    fn a_dashed_line_takes_its_partners_step_across_its_gaps() {
        // Both lines drift right going up; the right one is a single dash at the bottom. Its
        // windows follow the solid left line's drift and find the far dash at the top.
        let (w, h) = (60, 50);
        let mut m = vec![0u8; w * h];
        for y in 0..h {
            let drift = (h - 1 - y) / 3;
            m[y * w + 8 + drift] = 255;
            if !(8..40).contains(&y) {
                m[y * w + 30 + drift] = 255;
            }
        }
        let (_, r) = sliding_windows(&m, w, h, (8, 30), &params(), None);
        assert!(r.pixels() >= 16, "both dashes: {}", r.pixels());
    }

    #[test]
    fn band_around_prior_ignores_far_pixels() {
        let m = mask_with_lines(&[10, 20, 31], 0);
        let (l, r) = search_around(
            &m,
            (40, 50),
            (&[0.0, 0.0, 11.0], &[0.0, 0.0, 30.0]),
            3.0,
            f64::INFINITY,
        );
        assert_eq!((l.pixels(), r.pixels()), (50, 50));
    }

    #[test]
    fn rows_of_clutter_do_not_count_but_a_line_beside_a_speck_does() {
        let (w, h) = (40, 50);
        let mut m = mask_with_lines(&[10, 31], 0);
        // Gravel: the rows 0..20 of the left window are filled across it.
        for y in 0..20 {
            for x in (6..15).step_by(2) {
                m[y * w + x] = 255;
            }
        }
        // A speck one pixel from the right line keeps its rows a stripe.
        for y in 0..h {
            m[y * w + 32] = 255;
        }
        let p = SearchParams {
            max_row_spread: 1.5,
            ..params()
        };
        let (l, r) = search_around(&m, (w, h), (&[0.0, 0.0, 10.0], &[0.0, 0.0, 31.0]), 4.0, 1.5);
        assert_eq!(l.pixels(), 30, "only the 30 clean rows of the left line");
        assert_eq!(r.pixels(), 100);
        let (l, _) = sliding_windows(&m, w, h, (10, 31), &p, None);
        assert_eq!(l.pixels(), 30);
    }

    #[test]
    fn a_line_leaving_the_side_is_followed_to_the_edge_only() {
        // The right line runs off the right side 20 rows up; a wall of pixels stands along the
        // edge above that. The windows stop where the line leaves and never reach the wall.
        let (w, h) = (40, 50);
        let mut m = vec![0u8; w * h];
        for y in 0..h {
            let x = 30 + (h - 1 - y) / 2;
            if x < w {
                m[y * w + x] = 255;
            }
            if y < 18 {
                m[y * w + w - 1] = 255;
            }
        }
        let mut trace = SearchTrace::default();
        let (_, r) = sliding_windows(&m, w, h, (10, 30), &params(), Some(&mut trace));
        let rf = r.solve().unwrap();
        assert!(
            (fit_x(&rf.fit, 40.0) - 34.5).abs() < 1.0,
            "the fit follows the line: {:?}",
            rf.fit
        );
        let right_windows = trace.windows.iter().filter(|w| !w.left).count();
        assert!(right_windows < 5, "{right_windows} windows");
    }
}
