//! The calibration target: inner-corner grid size and square size.

use std::str::FromStr;

use super::error::CalibError;

/// Fewest inner corners along a side that still constrain a homography well.
pub const MIN_BOARD_SIDE: u32 = 3;
/// More than this is not a printed chessboard but a typo.
pub const MAX_BOARD_SIDE: u32 = 100;

/// A chessboard with `cols x rows` inner corners (OpenCV's "pattern size") and square side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardSpec {
    pub cols: u32,
    pub rows: u32,
    pub square_mm: f64,
}

impl BoardSpec {
    /// # Errors
    /// [`CalibError::BadBoard`] if a side is outside 3..=100 or the square is not positive.
    pub fn new(cols: u32, rows: u32, square_mm: f64) -> Result<Self, CalibError> {
        let range = MIN_BOARD_SIDE..=MAX_BOARD_SIDE;
        if !range.contains(&cols) || !range.contains(&rows) {
            return Err(CalibError::BadBoard {
                spec: format!("{cols}x{rows}"),
                problem: format!(
                    "each side must be {MIN_BOARD_SIDE}..={MAX_BOARD_SIDE} inner corners"
                ),
            });
        }
        if !(square_mm.is_finite() && square_mm > 0.0) {
            return Err(CalibError::BadBoard {
                spec: format!("square {square_mm} mm"),
                problem: "the square size must be a positive number of millimetres".into(),
            });
        }
        Ok(BoardSpec {
            cols,
            rows,
            square_mm,
        })
    }
}

/// Inner-corner count `"COLSxROWS"`, e.g. `"9x6"`.
impl FromStr for BoardSize {
    type Err = CalibError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || CalibError::BadBoard {
            spec: s.to_string(),
            problem: "expected COLSxROWS inner corners, e.g. 9x6".into(),
        };
        let (c, r) = s.split_once(['x', 'X']).ok_or_else(bad)?;
        let cols = c.trim().parse().map_err(|_| bad())?;
        let rows = r.trim().parse().map_err(|_| bad())?;
        BoardSpec::new(cols, rows, 1.0)?;
        Ok(BoardSize { cols, rows })
    }
}

/// Just the corner grid, as parsed from `--board 9x6`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoardSize {
    pub cols: u32,
    pub rows: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_rejects_sizes() {
        assert_eq!(
            "9x6".parse::<BoardSize>().unwrap(),
            BoardSize { cols: 9, rows: 6 }
        );
        for bad in ["9", "9x", "x6", "2x6", "9x600", "ax6"] {
            let e = bad.parse::<BoardSize>().unwrap_err().to_string();
            assert!(e.contains(bad), "{e}");
        }
        assert!(BoardSpec::new(9, 6, 0.0).is_err());
    }
}
