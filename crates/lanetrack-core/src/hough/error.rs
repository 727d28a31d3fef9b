//! Why the detector cannot be set up: its own leaf, so that the detector returns it and the
//! module root re-exports it without the two importing each other.

/// Why the detector cannot be set up.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum HoughError {
    #[error(transparent)]
    Config(#[from] crate::range::RangeError),
    #[error(
        "frame {width}x{height} is too small for the region of interest \
         (working plane {work_w}x{work_h}, expected at least 16x16)"
    )]
    FrameSize {
        width: usize,
        height: usize,
        work_w: usize,
        work_h: usize,
    },
}
