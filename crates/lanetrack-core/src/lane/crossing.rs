//! A crosswalk in the bird's-eye view. A lane ends at one (a junction follows), so a lane drawn
//! on through it is drawn on nothing; and its bars run along the road like lane lines, so the
//! line search takes two of them for the lane's lines.
//!
//! In the bird's-eye view a crosswalk is a stretch of road crossed by many parallel stripes of
//! paint (its bars, or each bar's two edges when a bar is wider than the paint masks' widest
//! line) side by side: far more than the two lines of a lane (three with a double line)
//! across a lane's width and a half either side of the car, and stripes inside the lane, where
//! a lane has none. The test reads the combined paint mask, so it inherits the masks' rejection
//! of shade, glare and vehicles (not stripes), and counts only stripes that run unbroken along
//! a metre of road, which drops, speckle and letters do not. Grass and gravel beside a bend
//! fill the view's sides with streaks too, but never the road between the lane's lines.
//!
//! The masks adapt to the picture's light, so on a dark or low-contrast road they also pass
//! texture (concrete seams, grain lifted by the light adaptation) as stripes. A crosswalk is
//! paint like the lane's lines: each stripe counted must stand above the clean road between
//! the stripes by at least half as much as the lane's own lines do, in the view's luma, and
//! the road between them must be one even surface (verges and leaves are a patchwork).

use super::fit::{fit_x, Fit};
use super::geometry::ViewScale;
use super::masks::Masks;

/// Half the width looked at, either side of the car's column: the ego lane and the half of
/// each neighbour next to it (neighbouring lines, 1.8 m beyond the ego lane's, stay outside).
const SPAN_HALF_M: f64 = 3.0;
/// Depth of road the stripes must run along unbroken, metres: crosswalks are 2–4 m deep, a
/// lane line's dash 3 m long. Windows of this depth step along the view by half of it.
const DEPTH_M: f64 = 1.0;
/// Share of a window's rows a column must hold paint on to be part of a stripe (worn paint).
const STRIPE_COVER: f64 = 0.7;
/// Stripes side by side a crosswalk has in EACH half of the span (left and right of the car): a
/// lane has one line a side, two with a double line; a crosswalk's bars 1–1.5 m apart give two
/// or three a half, twice that where each bar shows as its two edges. Both halves must hold
/// them: grass or gravel beside the road can fill one side with streaks, never both.
const MIN_STRIPES: usize = 3;
/// A stripe is at most this wide: wider runs are blobs (a patch of sunlight under trees).
const MAX_STRIPE_M: f64 = 0.6;
/// Columns a crosswalk leaves partly painted, as a share of those it paints fully: bars and
/// the road between them are clean; leaf shadow and texture leave most columns half covered.
const MAX_PARTIAL: f64 = 0.5;
/// Stripes a crosswalk puts between the lane's two lines, kept [`CLEAR_OF_LINE_M`] from them.
const MIN_INSIDE: usize = 2;
/// Distance from each line inside which a stripe is the line itself or a double line's partner.
const CLEAR_OF_LINE_M: f64 = 0.45;
/// Share of the lane lines' luma contrast over the road that a stripe must have to be paint.
const PAINT_SHARE: f64 = 0.5;
/// Picture rows a window's metre of road must be drawn from. The far rows of the view stretch
/// a handful of picture rows over many, so any texture there (leaf shadow, a verge, a dark
/// road's grain) becomes stripes running a metre unbroken; at 4 rows a metre a crosswalk 3 m
/// deep is still a dozen picture rows of bars. (Measured: the nearer 45 % of a 31 m view of
/// 720p frames, the nearer 80 % of a 360-row picture's view that starts closer.)
const MIN_PICTURE_ROWS: f64 = 4.0;
/// Interquartile range of the clean road's luma between the stripes, as a share of the
/// lines' contrast, above which the window is not one road surface.
const ROAD_EVEN: f64 = 0.4;
/// Half the width, metres, either side of a fitted line in which its peak luma is looked for.
const LINE_HALF_M: f64 = 0.12;

/// A crosswalk found in one frame's bird's-eye view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Distance from the car to its near edge, metres.
    pub distance_m: f64,
}

/// The crosswalk nearest the car in the combined mask of `m` (with `luma`, the bird's-eye
/// view's luma it was computed from) that crosses the lane between `left` and `right` (a
/// fitted pair), if any.
pub fn find_crossing(
    m: &Masks,
    luma: &[u8],
    s: &ViewScale,
    picture_row: impl Fn(f64) -> Option<f64>,
    (left, right): (&Fit, &Fit),
) -> Option<Crossing> {
    let (w, h) = (m.width, m.height);
    if w < 3 || h == 0 || m.combined.len() < w * h || luma.len() < w * h {
        return None;
    }
    let half = SPAN_HALF_M / s.xm;
    let x0 = (s.vehicle_x - half).round().max(1.0) as usize;
    let x1 = ((s.vehicle_x + half).round() as usize).min(w - 2);
    if x1 < x0 + 4 * MIN_STRIPES {
        return None;
    }
    let depth = ((DEPTH_M / s.ym).round() as usize).clamp(4, h);
    let need = (depth as f64 * STRIPE_COVER).ceil() as u32;
    let widest = ((MAX_STRIPE_M / s.xm).round() as usize).max(1);
    let mut cover = vec![0u32; x1 - x0 + 1];
    // Per column of the whole view: the window's summed luma (the lines may lie outside the span).
    let mut lum = vec![0u32; w];
    let mut road = Vec::with_capacity(cover.len());
    let mut bottom = h;
    while bottom >= depth {
        // Farther on, a metre of road comes from too few picture rows to tell stripes from
        // stretched texture; every window beyond is drawn from fewer still.
        let rows = picture_row(bottom as f64).zip(picture_row((bottom - depth) as f64));
        if rows.is_none_or(|(near, far)| near - far < MIN_PICTURE_ROWS) {
            break;
        }
        cover.fill(0);
        lum.fill(0);
        for y in bottom - depth..bottom {
            let row = &m.combined[y * w..(y + 1) * w];
            for (c, x) in cover.iter_mut().zip(x0..=x1) {
                // A column one pixel either side counts too: a bar slants a little when the
                // view's yaw is off.
                *c += u32::from(row[x - 1] | row[x] | row[x + 1] != 0);
            }
            for (l, &v) in lum.iter_mut().zip(&luma[y * w..(y + 1) * w]) {
                *l += u32::from(v);
            }
        }
        // Bars and clean road between them, not a dappled patch.
        let full = cover.iter().filter(|&&c| c >= need).count();
        let partial = cover.iter().filter(|&&c| c > need / 4 && c < need).count();
        if partial as f64 > MAX_PARTIAL * full as f64 {
            bottom -= (depth / 2).max(1);
            continue;
        }
        // The clean road's level: the median luma of the columns no paint covers.
        road.clear();
        road.extend(
            cover
                .iter()
                .zip(&lum[x0..=x1])
                .filter(|(&c, _)| c <= need / 4)
                .map(|(_, &l)| l),
        );
        if road.is_empty() {
            bottom -= (depth / 2).max(1);
            continue;
        }
        let (road_level, spread) = level_and_spread(&mut road);
        // How far the lane's own lines stand above it, at the window's middle row.
        let y = (bottom - depth / 2) as f64;
        let reach = (LINE_HALF_M / s.xm).ceil() as usize;
        let peak_over_road = |fit: &Fit| {
            let x = fit_x(fit, y).round();
            if !(0.0..w as f64).contains(&x) {
                return 0;
            }
            let x = x as usize;
            let (a, b) = (x.saturating_sub(reach), (x + reach).min(w - 1));
            lum[a..=b]
                .iter()
                .max()
                .map_or(0, |&p| p.saturating_sub(road_level))
        };
        let lines = (peak_over_road(left) + peak_over_road(right)) / 2;
        // The road between a crosswalk's bars is one even surface; verges, leaves and
        // shade beside a bend are a patchwork as uneven as the paint is bright.
        if f64::from(spread) > ROAD_EVEN * f64::from(lines) {
            bottom -= (depth / 2).max(1);
            continue;
        }
        // Paint's least summed contrast over the road; at least one code value a row.
        let paint_over = ((f64::from(lines) * PAINT_SHARE) as u32).max(depth as u32);
        let paint = |a: usize, b: usize| {
            // Without the column either side that the cover's slant allowance added.
            let (a, b) = if b - a > 2 { (a + 1, b - 1) } else { (a, b) };
            let sum: u32 = lum[x0 + a..x0 + b].iter().sum();
            sum / (b - a) as u32 >= road_level + paint_over
        };
        let count = |from: usize, to: usize| stripes(&cover[from..to], need, widest, from, paint);
        let centre = (s.vehicle_x.round() as usize).clamp(x0, x1) - x0;
        // The lane's inside, where both lines are in the view.
        let clear = CLEAR_OF_LINE_M / s.xm;
        let (xl, xr) = (fit_x(left, y) + clear, fit_x(right, y) - clear);
        let inside = if xl >= x0 as f64 && xr <= x1 as f64 && xr > xl {
            count(xl as usize - x0, xr as usize - x0 + 1)
        } else {
            0
        };
        if inside >= MIN_INSIDE
            && count(0, centre) >= MIN_STRIPES
            && count(centre, cover.len()) >= MIN_STRIPES
        {
            return Some(Crossing {
                distance_m: (s.y_camera - bottom as f64).max(0.0) * s.ym,
            });
        }
        bottom -= (depth / 2).max(1);
    }
    None
}

/// The median of `values` (not empty) and their interquartile range; reorders them.
fn level_and_spread(values: &mut [u32]) -> (u32, u32) {
    let n = values.len();
    let median = *values.select_nth_unstable(n / 2).1;
    let q3 = *values.select_nth_unstable(n * 3 / 4).1;
    let q1 = *values.select_nth_unstable(n / 4).1;
    (median, q3 - q1)
}

/// Runs of columns covered at least `need` times, at most `widest` columns wide, that
/// `paint(start, end)` (span columns, `cover` starting at span column `offset`) calls paint.
fn stripes(
    cover: &[u32],
    need: u32,
    widest: usize,
    offset: usize,
    paint: impl Fn(usize, usize) -> bool,
) -> usize {
    let mut n = 0;
    let mut run = 0;
    for (i, c) in cover.iter().chain(std::iter::once(&0)).enumerate() {
        if *c >= need {
            run += 1;
        } else {
            let start = offset + i - run;
            n += usize::from(run > 0 && run <= widest && paint(start, start + run));
            run = 0;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lane::masks::ON;

    /// 400 x 480 at 2 cm across and 6.25 cm along (8 m by 30 m), the car at column 200 and
    /// 2 m below the view.
    const S: ViewScale = ViewScale {
        xm: 0.02,
        ym: 0.0625,
        y_car: 479.0,
        y_camera: 511.0,
        vehicle_x: 200.0,
    };
    const W: usize = 400;
    const H: usize = 480;

    /// A mask with a lane's two lines 3.6 m apart (0.15 m wide) and a double line's partner.
    fn lane() -> Masks {
        let mut m = Masks {
            width: W,
            height: H,
            combined: vec![0; W * H],
            ..Masks::default()
        };
        paint(&mut m, 0..H, |x| {
            let d = x as f64 - 200.0;
            [-1.8, -1.5, 1.8]
                .iter()
                .any(|c| (d * S.xm - c).abs() <= 0.075)
        });
        m
    }

    fn paint(m: &mut Masks, ys: std::ops::Range<usize>, xs: impl Fn(usize) -> bool) {
        for y in ys {
            for x in 0..W {
                if xs(x) {
                    m.combined[y * W + x] = ON;
                }
            }
        }
    }

    /// The lane's lines as fits: x = 200 ∓ 1.8 m.
    fn fits() -> (Fit, Fit) {
        (
            [0.0, 0.0, 200.0 - 1.8 / S.xm],
            [0.0, 0.0, 200.0 + 1.8 / S.xm],
        )
    }

    /// Luma as the mask says: paint at 200 on road at 80.
    fn luma_of(m: &Masks) -> Vec<u8> {
        m.combined
            .iter()
            .map(|&v| if v != 0 { 200 } else { 80 })
            .collect()
    }

    fn find(m: &Masks) -> Option<Crossing> {
        find_with(m, &luma_of(m))
    }

    fn find_with(m: &Masks, luma: &[u8]) -> Option<Crossing> {
        let (l, r) = fits();
        // The picture as the view: a metre is 16 of its rows.
        find_crossing(m, luma, &S, Some, (&l, &r))
    }

    /// Bars' edges: stripes 0.1 m wide every 0.6 m, 3 m deep (rows 300..348).
    fn crosswalk_rows(m: &mut Masks) {
        paint(m, 300..348, |x| x % 30 < 5);
    }

    #[test]
    fn a_lane_with_a_double_line_is_not_a_crosswalk() {
        assert_eq!(find(&lane()), None);
    }

    #[test]
    fn streaks_beside_the_lane_are_not_a_crosswalk() {
        let mut m = lane();
        // Grass on both sides of the road, none of it between the lines.
        paint(&mut m, 0..H, |x| {
            let d = (x as f64 - 200.0).abs() * S.xm;
            d > 2.0 && x % 9 < 2
        });
        assert_eq!(find(&m), None);
    }

    #[test]
    fn a_crosswalk_is_found_at_its_distance() {
        let mut m = lane();
        crosswalk_rows(&mut m);
        let c = find(&m).expect("a crosswalk");
        // Found by the first window holding a metre of it: its near edge within half a window.
        let near = (511.0 - 348.0) * S.ym;
        assert!(
            (c.distance_m - near).abs() <= 0.6,
            "{c:?}, near edge {near:.1} m"
        );
    }

    #[test]
    fn speckle_and_short_marks_are_not_a_crosswalk() {
        let mut m = lane();
        // Drops: dots everywhere, none a metre long; and letters 0.5 m tall side by side.
        for y in (0..H).step_by(4) {
            paint(&mut m, y..y + 1, |x| x % 23 == 0);
        }
        paint(&mut m, 100..108, |x| x % 20 < 4);
        assert_eq!(find(&m), None);
    }

    #[test]
    fn stripes_fainter_than_the_lane_lines_are_not_a_crosswalk() {
        let mut m = lane();
        crosswalk_rows(&mut m);
        // The same stripes in the mask, but in the picture 12 code values over the road where
        // the lane's lines stand 120 over it: texture the light adaptation lifted, not paint.
        let lines = luma_of(&lane());
        let luma: Vec<u8> = m
            .combined
            .iter()
            .zip(&lines)
            .map(|(&v, &l)| {
                if l > 80 {
                    l
                } else if v != 0 {
                    92
                } else {
                    80
                }
            })
            .collect();
        assert_eq!(find_with(&m, &luma), None);
        // As bright as the lines' half, they are paint again.
        let luma: Vec<u8> = luma
            .iter()
            .map(|&v| if v == 92 { 140 } else { v })
            .collect();
        assert!(find_with(&m, &luma).is_some());
    }

    #[test]
    fn stripes_on_a_patchwork_are_not_a_crosswalk() {
        let mut m = lane();
        crosswalk_rows(&mut m);
        // Bright stripes, but the ground between them alternates dark and light every 0.3 m
        // (leaves and sky on a verge the view stretched), not one road surface.
        let luma: Vec<u8> = luma_of(&m)
            .iter()
            .enumerate()
            .map(|(i, &v)| match (v, (i % W) / 15 % 2) {
                (200, _) => 200,
                (_, 0) => 50,
                _ => 120,
            })
            .collect();
        assert_eq!(find_with(&m, &luma), None);
        // The same stripes on even road are one.
        assert!(find(&m).is_some());
    }
}
