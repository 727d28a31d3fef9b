//! Checking drawn lines against the paint on real stills that have no labels.
//!
//! The reference is deliberately simple and independent of the lane masks: on an undistorted
//! RGB still, columns whose pixels are plainly paint-coloured (white: every channel bright and
//! little colour; yellow: red and green well above blue) in a band of rows around the checked
//! row, grouped into runs. A drawn line is then compared with the run nearest to it. Used by
//! `tests/it/lane_images.rs` and `examples/mask_domain.rs`.

use crate::lane::{fit_x, Fit, LaneFinder};

/// Udacity's eight road stills (`assets/test_images/NAME.jpg`, 1280x720, their camera), the set
/// the drawn lines are checked on.
pub const UDACITY_STILLS: [&str; 8] = [
    "straight_lines1",
    "straight_lines2",
    "test1",
    "test2",
    "test3",
    "test4",
    "test5",
    "test6",
];

/// Rows above and below a checked row that make its band.
const BAND_HALF: u32 = 4;
/// Band rows that must be paint-coloured for a column to count, with at least one of them above
/// the row and one below: a lane line crosses the row, while the edge of a horizontal marking
/// ends at it. (Counting any three rows, test4's row 635 took the lower-left corner of a white
/// patch, columns 1006..1038 on rows 627..633, for its right line, about 15 px left of the worn
/// line itself.)
const MIN_BAND_ROWS: u32 = 3;
/// Narrowest run of paint columns, in pixels.
const MIN_RUN_PX: usize = 3;
/// Paint further than this from a drawn line belongs to another line, or the row falls in a gap
/// between dashes: such a row says nothing about the line.
pub const DASH_GAP_PX: f64 = 90.0;

/// Centres of the paint runs around row `v` of `img` (undistorted frame pixels).
pub fn paint_columns(img: &image::RgbImage, v: u32) -> Vec<f64> {
    let w = img.width() as usize;
    let mut count = vec![0u32; w];
    let (mut above, mut below) = (vec![false; w], vec![false; w]);
    for y in v.saturating_sub(BAND_HALF)..=(v + BAND_HALF).min(img.height() - 1) {
        for x in 0..w {
            let p = img.get_pixel(x as u32, y);
            let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
            let white = r.min(g).min(b) >= 195 && r.max(g).max(b) - r.min(g).min(b) < 45;
            let yellow = r >= 150 && g >= 120 && r - b >= 70 && g - b >= 50;
            if white || yellow {
                count[x] += 1;
                above[x] |= y < v;
                below[x] |= y > v;
            }
        }
    }
    let is_paint = |x: usize| count[x] >= MIN_BAND_ROWS && above[x] && below[x];
    let mut centres = Vec::new();
    let mut x = 0;
    while x < w {
        let start = x;
        while x < w && is_paint(x) {
            x += 1;
        }
        if x - start >= MIN_RUN_PX {
            centres.push((start + x - 1) as f64 / 2.0);
        }
        x += 1;
    }
    centres
}

/// Column where the bird's-eye `fit` crosses undistorted row `v`, if it does.
pub fn line_column_at_row(finder: &LaneFinder, fit: &Fit, v: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = (0..finder.warp.height)
        .filter_map(|y| {
            let y = y as f64;
            finder
                .warp
                .undistorted_from_birdseye
                .apply(fit_x(fit, y), y)
        })
        .collect();
    pts.windows(2).find_map(|p| {
        let ((u0, v0), (u1, v1)) = (p[0], p[1]);
        ((v0 - v) * (v1 - v) <= 0.0 && v1 != v0).then(|| u0 + (v - v0) * (u1 - u0) / (v1 - v0))
    })
}

/// One checked row of one line: where it is drawn and where the nearest paint is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowCheck {
    pub row: u32,
    /// 0 left, 1 right.
    pub line: usize,
    pub drawn: f64,
    pub paint: f64,
}

impl RowCheck {
    pub fn error(&self) -> f64 {
        (self.paint - self.drawn).abs()
    }
}

/// Every row of `rows` where a line of `fits` (left, right) has paint within [`DASH_GAP_PX`].
pub fn check_rows(
    finder: &LaneFinder,
    fits: [&Fit; 2],
    img: &image::RgbImage,
    rows: impl IntoIterator<Item = u32>,
) -> Vec<RowCheck> {
    let mut out = Vec::new();
    for v in rows {
        let paint = paint_columns(img, v);
        for (line, fit) in fits.iter().enumerate() {
            let Some(drawn) = line_column_at_row(finder, fit, v as f64) else {
                continue;
            };
            let nearest = paint
                .iter()
                .copied()
                .min_by(|a, b| (a - drawn).abs().total_cmp(&(b - drawn).abs()))
                .filter(|p| (p - drawn).abs() < DASH_GAP_PX);
            if let Some(paint) = nearest {
                out.push(RowCheck {
                    row: v,
                    line,
                    drawn,
                    paint,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dark still with a vertical white bar and the bottom-left corner of a horizontal one.
    fn still() -> image::RgbImage {
        let mut img = image::RgbImage::from_pixel(60, 40, image::Rgb([50, 50, 50]));
        for y in 0..40 {
            for x in 10..14 {
                img.put_pixel(x, y, image::Rgb([230, 230, 230]));
            }
        }
        for y in 14..19 {
            for x in 30..50 {
                img.put_pixel(x, y, image::Rgb([230, 230, 230]));
            }
        }
        img
    }

    #[test]
    fn a_line_crossing_the_band_counts_a_marking_ending_in_it_does_not() {
        // Row 20: the horizontal bar covers rows 14..19 of the band 16..24, all above the row.
        assert_eq!(paint_columns(&still(), 20), vec![11.5]);
        // Row 16 is inside the bar: paint above and below.
        assert_eq!(paint_columns(&still(), 16), vec![11.5, 39.5]);
    }
}
