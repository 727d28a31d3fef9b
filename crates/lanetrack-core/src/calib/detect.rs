//! Inner-corner detection on chessboard photos.
//!
//! Uses the `calib-targets-chessboard` crate (ChESS corner response, grid growing with local
//! geometric checks, sub-pixel refinement) rather than a detector of our own. Tried on the
//! Udacity set: it labels the board in all 20 photos (17 whole, the three cut-off ones as
//! consistent fragments), ~10 ms per image in release, and the corners reproject to 0.87 px
//! RMS after calibration (OpenCV's detector + calibration: 1.00 px). A robust detector of our
//! own (saddle response, grid growing, mislabel rejection, sub-pixel fit) would be a project
//! in itself. The cost is weight: 37 more crates (rayon, kiddo, tracing among them) and
//! Rust 1.91. We depend on the chessboard crate directly, not on the `calib-targets` facade,
//! which also pulls ChArUco/ArUco/PuzzleBoard detectors, `image` with every codec, and a
//! second `nalgebra` (0.35); the chessboard crate accepts our `nalgebra` 0.34 and `image`.
//!
//! The detector returns whatever grid it can label, so the size and the label range are
//! checked here against the board the user named.

use image::GrayImage;

use super::board::BoardSize;

/// A detected corner: its grid label (column `i`, row `j`, from 0) and its pixel position
/// (pixel-centre convention: `(0, 0)` is the centre of the top-left pixel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelledCorner {
    pub i: u32,
    pub j: u32,
    pub x: f64,
    pub y: f64,
}

/// The labelled corners of one board in one image.
#[derive(Clone, Debug, PartialEq)]
pub struct BoardDetection {
    pub corners: Vec<LabelledCorner>,
    /// Label extent: `i < cols`, `j < rows`. For a full board this is the board size, possibly
    /// transposed (a board held in portrait).
    pub cols: u32,
    pub rows: u32,
    /// Whether every inner corner of the named board was found.
    pub complete: bool,
}

/// Why an image did not contribute a board.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SkipReason {
    NotFound,
    /// Only part of the board was labelled (cut off by the frame edge, or glare).
    Partial {
        found: usize,
        expected: usize,
    },
    /// The labels span more than the named board: a different board, or mislabelled.
    WrongGrid {
        cols: u32,
        rows: u32,
    },
}

impl std::fmt::Display for SkipReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SkipReason::NotFound => write!(f, "no chessboard found"),
            SkipReason::Partial { found, expected } => {
                write!(
                    f,
                    "only {found} of {expected} corners found (board cut off?)"
                )
            }
            SkipReason::WrongGrid { cols, rows } => {
                write!(f, "found a {cols}x{rows} grid, larger than the board")
            }
        }
    }
}

/// Find the inner corners of a `board` chessboard in `img`.
///
/// A partial board (fewer corners than `board`) is returned only when `allow_partial` is set,
/// at least half the corners were labelled, and the labels span at least
/// [`MIN_PARTIAL_SIDE`] corners each way and fit inside the board. The detector grows its
/// grid through local geometric checks and never emits duplicate labels, so a labelled
/// fragment of that size is one consistent grid. Its labels are relative (the board is cut
/// off, so which corner is which is unknown), which calibration does not need: each view has
/// its own pose, and an offset of the labels only shifts that pose. On the Udacity set the
/// three partial boards reproject as well as the whole ones (~1 px RMS), which is the check
/// that the labels hold.
///
/// # Errors
/// The [`SkipReason`] when no acceptable board is found.
pub fn detect_board(
    img: &GrayImage,
    board: BoardSize,
    allow_partial: bool,
) -> Result<BoardDetection, SkipReason> {
    use calib_targets_chessboard::{
        default_chess_config, detect_corner_frame, ChessboardDetector, ChessboardParams,
        GrayImageView,
    };
    let view = GrayImageView {
        width: img.width() as usize,
        height: img.height() as usize,
        data: img.as_raw(),
    };
    let frame = detect_corner_frame(&view, &default_chess_config());
    let detector =
        ChessboardDetector::new(ChessboardParams::default()).map_err(|_| SkipReason::NotFound)?;
    let det = detector
        .detect(&frame.corners)
        .ok_or(SkipReason::NotFound)?;
    let found = det.corners.len();
    let expected = (board.cols * board.rows) as usize;
    if found == 0 {
        return Err(SkipReason::NotFound);
    }
    let (mut u0, mut u1, mut v0, mut v1) = (i32::MAX, i32::MIN, i32::MAX, i32::MIN);
    for c in &det.corners {
        u0 = u0.min(c.grid.u);
        u1 = u1.max(c.grid.u);
        v0 = v0.min(c.grid.v);
        v1 = v1.max(c.grid.v);
    }
    let (cols, rows) = ((u1 - u0 + 1) as u32, (v1 - v0 + 1) as u32);
    let fits = |a: u32, b: u32| {
        (a <= board.cols && b <= board.rows) || (a <= board.rows && b <= board.cols)
    };
    if !fits(cols, rows) {
        return Err(SkipReason::WrongGrid { cols, rows });
    }
    // No duplicate labels (a detector invariant), so `found` corners in a span of the board's
    // size means every corner is there.
    let complete = found == expected && (cols * rows) as usize == found;
    let partial_ok = allow_partial && found * 2 >= expected && cols.min(rows) >= MIN_PARTIAL_SIDE;
    if !(complete || partial_ok) {
        return Err(SkipReason::Partial { found, expected });
    }
    let mut corners: Vec<LabelledCorner> = det
        .corners
        .iter()
        .map(|c| LabelledCorner {
            i: (c.grid.u - u0) as u32,
            j: (c.grid.v - v0) as u32,
            x: c.position.x as f64,
            y: c.position.y as f64,
        })
        .collect();
    corners.sort_by_key(|c| (c.j, c.i));
    Ok(BoardDetection {
        corners,
        cols,
        rows,
        complete,
    })
}

/// Smallest side, in corners, of a partial board that is still used.
pub const MIN_PARTIAL_SIDE: u32 = 4;
