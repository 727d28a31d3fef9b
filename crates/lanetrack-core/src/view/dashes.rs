//! The length of road a bird's-eye view covers, from the period of a dashed lane line seen in
//! it over several frames.

use crate::lane::config::WarpConfig;
use crate::lane::warp::Homography;
use crate::markings::{peak_over_road, PAINT_CONTRAST};

use super::ridge::CarDirection;
use super::types::{AutoWarpOptions, LumaSample, ViewError, ViewEstimator, MAX_VIEW_LENGTH_M};
use crate::frame::Yuv420;

/// Rows of the bird's-eye profiles the dashes are read in, whatever the height the lane finder
/// works at: the period is found to a row, so a finer profile measures the length finer (a
/// 12 m period in a 25 m view is 230 of these rows), and the view estimated does not depend on
/// the processing size.
pub const DASH_PROFILE_ROWS: usize = 480;

impl ViewEstimator<'_> {
    /// The length of road the bird's-eye view of `warp` covers, measured from the period of a
    /// dashed line in one undistorted picture (`calibrate-warp`'s), as the automatic view
    /// measures it in many: metres, with the options' dash period. `None` when neither of the
    /// view's lines is dashed with a clear period.
    ///
    /// # Errors
    /// [`ViewError::Degenerate`] when `warp`'s trapezoid has no bird's-eye view.
    pub fn dash_length(&self, frame: &Yuv420, warp: &WarpConfig) -> Result<Option<f64>, ViewError> {
        let sample = super::luma::reduce(frame, 0.0);
        let (length, _) = dash_view_length(
            &[&sample],
            &[],
            warp,
            frame.width,
            frame.height,
            &self.opts,
            1,
        )?;
        Ok(length)
    }
}

/// The view's length from the dashes seen in the samples' bird's-eye views: metres, and how
/// many samples showed a dashed line (at least `min_frames` must).
///
/// Along each of the two lines, a profile of paint contrast per bird's-eye row; its
/// autocorrelation, summed over the frames, peaks at the dash period (rows are proportional to
/// distance in a bird's-eye view). Unlike counting dash starts, a dash broken in two by worn
/// paint or a far, blurred row does not halve the period, and the frames' dashes need not line
/// up. The autocorrelation is not normalised by the overlap, so the period itself beats its
/// multiples. A line counts as dashed when it is paint on at most `DASH_MAX_ON` of the rows;
/// `None` when neither is, or the peak is weak.
///
/// Each profile is read along where the sample's line is: its traced lane (`traces`, by
/// sample, from [`super::ridge`]) where it has one, else the view's column for that line. A
/// view's columns are the lane's lines only near the car: the car weaves (a heading of ±0.015
/// rad is ±0.75 m at 50 m) and the road bends (a 1 km bend is 1 m aside 45 m ahead), and the
/// band read is 0.2 m wide; in a long view the dashes beyond the first few are not under its
/// columns (measured: a 34° lens 1.8 m up, its view 25-170 m ahead, showed one or two dashes per
/// sample at its near edge and no period in the video's samples, and a wrong one, 20.7 m of
/// 96.6, in the same drive's frames as rendered).
// Over 120 lines: the view's homographies, the lags to try and the per-sample profiles are
// built once and read by one loop over the samples; its parts share all of them. Over 7
// parameters: the samples and their traces, the view, the frame's size and the options are
// what every caller has apart; `min_frames` is one picture's 1 or many samples' consensus.
#[allow(clippy::too_many_arguments)]
pub(super) fn dash_view_length(
    samples: &[&LumaSample],
    traces: &[Option<CarDirection>],
    warp: &WarpConfig,
    frame_w: usize,
    frame_h: usize,
    opts: &AutoWarpOptions,
    min_frames: usize,
) -> Result<(Option<f64>, usize), ViewError> {
    let (bw, bh) = (warp.width, DASH_PROFILE_ROWS);
    let src = warp
        .src
        .map(|p| (p[0] * frame_w as f64, p[1] * frame_h as f64));
    let (xl, xr) = (
        warp.dst_margin * bw as f64,
        (1.0 - warp.dst_margin) * bw as f64,
    );
    let dst = [
        (xl, 0.0),
        (xr, 0.0),
        (xr, bh as f64 - 1.0),
        (xl, bh as f64 - 1.0),
    ];
    let frame_from_view = Homography::from_points(dst, src)?;
    let view_from_frame = Homography::from_points(src, dst)?;
    let band = (bw / 40).max(2) as i64;
    // Lags from the period in the longest view there is (a 12 m period in 200 m: 29 rows of
    // 480) to three quarters of the view. (A floor of a tenth, a 120 m view, missed the 40-row
    // period of a 145 m view and took its double instead: the length half the truth.)
    let lag_lo = ((opts.dash_period_m / MAX_VIEW_LENGTH_M * bh as f64).floor() as usize).max(4);
    let lag_hi = bh * 3 / 4;
    // The frame row of every view row (the trapezoid's rows are the picture's rows).
    let frame_rows: Vec<Option<f64>> = (0..bh)
        .map(|r| frame_from_view.apply(xl, r as f64).map(|p| p.1))
        .collect();
    let mut ac = [vec![0.0f64; lag_hi + 1], vec![0.0f64; lag_hi + 1]];
    let mut dashed_frames = [0usize; 2];
    // The profiles read only the columns within three bands of each line: those are looked up
    // (once for every sample: they all share the view) and gathered per sample, rather than
    // warping the whole view of every sample (which cost about a tenth of the estimate).
    let first = samples.first().copied();
    let centres = [xl, xr].map(|col| col.round() as i64);
    let lookups: Vec<SideLookup> = match first {
        Some(s) => centres
            .iter()
            .map(|&c| SideLookup::new(s, &frame_from_view, bw, bh, c - 3 * band, c + 3 * band))
            .collect(),
        None => Vec::new(),
    };
    let mut strip = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let trace = traces.get(i).copied().flatten();
        for (side, look) in lookups.iter().enumerate() {
            let along = trace.and_then(|d| {
                let half = (s.scale - 1.0) / 2.0;
                let cols: Vec<Option<f64>> = frame_rows
                    .iter()
                    .map(|&y| {
                        let y = y?;
                        let u = d.column_at(side, (y - half) / s.scale)?;
                        view_from_frame.apply(u * s.scale + half, y).map(|p| p.0)
                    })
                    .collect();
                // A side not fitted in this sample: its view column as for the others.
                cols.iter().any(Option::is_some).then_some(cols)
            });
            let profile: Vec<f64> = match along {
                Some(cols) => traced_profile(s, &frame_from_view, &cols, band),
                None => {
                    look.gather(s, &mut strip);
                    let at =
                        |y: usize, x: i64| i32::from(strip[y * look.cols + (x - look.lo) as usize]);
                    let c = centres[side];
                    (0..bh)
                        .map(|y| f64::from(peak_over_road(|x| at(y, x), c, band).max(0)))
                        .collect()
                }
            };
            let on = profile
                .iter()
                .filter(|&&p| p > f64::from(PAINT_CONTRAST))
                .count();
            // A solid line (on nearly everywhere) or no line (never on) has no period.
            if on as f64 > DASH_MAX_ON * bh as f64 || on < bh / 20 {
                continue;
            }
            dashed_frames[side] += 1;
            let mean = profile.iter().sum::<f64>() / bh as f64;
            let p: Vec<f64> = profile.iter().map(|v| v - mean).collect();
            for (lag, a) in ac[side].iter_mut().enumerate() {
                *a += p[..bh - lag]
                    .iter()
                    .zip(&p[lag..])
                    .map(|(x, y)| x * y)
                    .sum::<f64>();
            }
        }
    }
    let best = (0..2)
        .filter(|&side| dashed_frames[side] >= min_frames && ac[side][0] > 0.0)
        .filter_map(|side| {
            let a = &ac[side];
            // The highest local maximum in the lag range that follows a trough: a period's
            // profile (mean removed) anti-correlates at half its lag. A solid line that fades
            // with distance gives a slowly falling autocorrelation whose ripples are local
            // maxima too, high but with no trough before them; they are not periods. The
            // strength is the peak's rise over that trough.
            let (lag, strength) = (lag_lo..lag_hi)
                .filter(|&l| a[l] >= a[l - 1] && a[l] >= a[l + 1])
                .filter_map(|l| {
                    let trough = a[..l].iter().copied().fold(f64::INFINITY, f64::min);
                    (trough < 0.0).then_some((l, (a[l] - trough) / a[0]))
                })
                .max_by(|x, y| x.1.total_cmp(&y.1))?;
            (strength >= DASH_MIN_CORRELATION).then_some((side, lag, strength))
        })
        .max_by(|x, y| x.2.total_cmp(&y.2));
    Ok(match best {
        Some((side, lag, _)) => {
            let a = &ac[side];
            // Parabolic interpolation of the peak for a sub-row period.
            let (y0, y1, y2) = (a[lag - 1], a[lag], a[lag + 1]);
            let d = y0 - 2.0 * y1 + y2;
            let offset = if d.abs() > 1e-12 {
                (0.5 * (y0 - y2) / d).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            let period_rows = lag as f64 + offset;
            (
                Some(opts.dash_period_m * bh as f64 / period_rows),
                dashed_frames[side],
            )
        }
        None => (None, 0),
    })
}

/// The paint contrast of each view row of `s` at the view column `cols[row]` (0 where that is
/// `None` or outside the sample): the brightest pixel within `band` view columns of it over
/// the darker of the road three bands either side, as the fixed columns' profile has it.
fn traced_profile(
    s: &LumaSample,
    frame_from_view: &Homography,
    cols: &[Option<f64>],
    band: i64,
) -> Vec<f64> {
    let half = (s.scale - 1.0) / 2.0;
    let at = |c: f64, r: usize| -> i32 {
        frame_from_view
            .apply(c, r as f64)
            .and_then(|(x, y)| {
                let (sx, sy) = (
                    ((x - half) / s.scale).round(),
                    ((y - half) / s.scale).round(),
                );
                (sx >= 0.0 && sy >= 0.0 && (sx as usize) < s.width && (sy as usize) < s.height)
                    .then(|| s.y.get(sy as usize * s.width + sx as usize).copied())
                    .flatten()
            })
            .map_or(0, i32::from)
    };
    cols.iter()
        .enumerate()
        .map(|(r, c)| {
            let Some(c) = *c else { return 0.0 };
            let c = c.round() as i64;
            f64::from(peak_over_road(|x| at(x as f64, r), c, band).max(0))
        })
        .collect()
}

/// A dashed line is paint on at most this share of the view's rows.
const DASH_MAX_ON: f64 = 0.7;
/// The autocorrelation's peak must rise this share of its value at lag 0 above the trough before it.
const DASH_MIN_CORRELATION: f64 = 0.2;

/// Where the bird's-eye pixels of one strip of view columns (`lo..=hi`, each clamped to the
/// view, every row) come from in a sample: the sample pixel's index, nearest neighbour (enough
/// to see dashes), or `None` outside the sample.
struct SideLookup {
    lo: i64,
    cols: usize,
    from: Vec<Option<u32>>,
}

impl SideLookup {
    /// The strip for samples shaped like `s`.
    fn new(
        s: &LumaSample,
        frame_from_view: &Homography,
        bw: usize,
        bh: usize,
        lo: i64,
        hi: i64,
    ) -> Self {
        let cols = (hi - lo + 1).max(1) as usize;
        let half = (s.scale - 1.0) / 2.0;
        let mut from = Vec::with_capacity(cols * bh);
        for r in 0..bh {
            for k in 0..cols {
                let c = (lo + k as i64).clamp(0, bw as i64 - 1);
                let at = frame_from_view
                    .apply(c as f64, r as f64)
                    .and_then(|(x, y)| {
                        let (sx, sy) = (
                            ((x - half) / s.scale).round(),
                            ((y - half) / s.scale).round(),
                        );
                        (sx >= 0.0
                            && sy >= 0.0
                            && (sx as usize) < s.width
                            && (sy as usize) < s.height)
                            .then(|| (sy as usize * s.width + sx as usize) as u32)
                    });
                from.push(at);
            }
        }
        SideLookup { lo, cols, from }
    }

    /// The strip's luma in `s` (0 outside it), row-major, `cols` wide.
    fn gather(&self, s: &LumaSample, out: &mut Vec<u8>) {
        out.clear();
        out.extend(
            self.from
                .iter()
                .map(|i| i.map_or(0, |i| s.y.get(i as usize).copied().unwrap_or(0))),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::ColorInfo;
    use crate::hough::HoughConfig;

    /// A 400x480 picture that is its own bird's-eye view (a rectangle for trapezoid): a solid
    /// line at column 80 and, at column 320, dashes on for 25 rows of every 100 (3 m + 9 m at
    /// 12 m per 100 rows).
    fn flat(dashes: bool) -> (Yuv420, WarpConfig) {
        let (w, h) = (400, 480);
        let mut f = Yuv420::new(w, h, ColorInfo::default());
        f.y.fill(60);
        for y in 0..h {
            f.y[y * w + 77..y * w + 84].fill(200);
            if dashes && (y + 40) % 100 < 25 {
                f.y[y * w + 317..y * w + 324].fill(200);
            }
        }
        let warp = WarpConfig {
            src: [[0.2, 0.0], [0.8, 0.0], [0.8, 1.0], [0.2, 1.0]],
            ..WarpConfig::default()
        };
        (f, warp)
    }

    #[test]
    fn one_picture_s_dashes_give_the_view_length_and_a_solid_line_none() {
        let (f, warp) = flat(true);
        let est = ViewEstimator::new(
            f.width,
            f.height,
            &warp,
            &HoughConfig::default(),
            &AutoWarpOptions::default(),
        );
        // 480 picture rows are 480 profile rows (less one): 12 m per 100 of them.
        let length = est.dash_length(&f, &warp).unwrap().expect("a period");
        let truth = 12.0 * 480.0 / 100.0;
        assert!(
            (length - truth).abs() < 0.01 * truth,
            "{length} m, truth {truth} m"
        );
        let (solid, warp) = flat(false);
        assert_eq!(est.dash_length(&solid, &warp).unwrap(), None);
    }
}
