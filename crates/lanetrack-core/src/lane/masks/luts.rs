//! Colour lookup tables: what a (U, V) pair means in RGB, built once per colour space.

use crate::color::ColorInfo;

/// What a (U, V) pair means in RGB, independent of luma.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct ChromaEntry {
    /// max(R,G,B) - Y and min(R,G,B) - Y, in 0..255 RGB units.
    pub(super) hi: i32,
    pub(super) lo: i32,
    /// Yellowness (R+G)/2 - B, in RGB units.
    pub(super) yb: i32,
    /// Hue inside the configured yellow range.
    pub(super) yellow_hue: bool,
}

/// Offset that makes each 10-bit field of a packed entry non-negative: every field stays within
/// ±300 even for out-of-range limited-range codes.
const BIAS: i32 = 512;
const FIELD: u32 = 0x3ff;

impl ChromaEntry {
    /// One `u32` per entry (three 10-bit fields and the hue bit) rather than a struct: the
    /// table is 256 KB instead of 512, and the mask loop fetches an entry with a single 32-bit
    /// load, which AVX2 can gather eight at a time.
    fn pack(self) -> u32 {
        let field = |v: i32| {
            debug_assert!((-BIAS..BIAS).contains(&v), "{v} outside a packed field");
            (v + BIAS) as u32 & FIELD
        };
        field(self.hi)
            | field(self.lo) << 10
            | field(self.yb) << 20
            | (self.yellow_hue as u32) << 30
    }

    #[inline(always)]
    pub(super) fn unpack(e: u32) -> Self {
        let field = |shift: u32| ((e >> shift) & FIELD) as i32 - BIAS;
        ChromaEntry {
            hi: field(0),
            lo: field(10),
            yb: field(20),
            yellow_hue: e >> 30 & 1 != 0,
        }
    }
}

/// Per-colour-space tables: built on the first frame and again only if the colour space changes.
#[derive(Clone, Debug)]
pub(super) struct ColorLuts {
    pub(super) color: ColorInfo,
    pub(super) hue: (f64, f64),
    /// Luma code value → full-scale luma 0..255.
    pub(super) luma: [i32; 256],
    /// Packed [`ChromaEntry`] of `(u << 8) | v`.
    pub(super) chroma: Vec<u32>,
}

impl ColorLuts {
    pub(super) fn new(color: ColorInfo, hue: (f64, f64)) -> Self {
        let (kr, kb) = color.matrix.kr_kb();
        let (kr, kb) = (kr as f64, kb as f64);
        let kg = 1.0 - kr - kb;
        let (off, ys, cs) = if color.full_range {
            (0.0, 255.0, 255.0)
        } else {
            (16.0, 219.0, 224.0)
        };
        let mut luma = [0i32; 256];
        for (i, l) in luma.iter_mut().enumerate() {
            *l = ((i as f64 - off) * 255.0 / ys).round() as i32;
        }
        let mut chroma = Vec::with_capacity(65536);
        for u in 0..256 {
            for v in 0..256 {
                let pb = (u as f64 - 128.0) / cs;
                let pr = (v as f64 - 128.0) / cs;
                let dr = 2.0 * (1.0 - kr) * pr * 255.0;
                let db = 2.0 * (1.0 - kb) * pb * 255.0;
                let dg = -(kr * dr + kb * db) / kg;
                let hi = dr.max(dg).max(db);
                let lo = dr.min(dg).min(db);
                let h = hue_degrees(dr, dg, db, hi, lo);
                let entry = ChromaEntry {
                    hi: hi.round() as i32,
                    lo: lo.round() as i32,
                    yb: ((dr + dg) / 2.0 - db).round() as i32,
                    yellow_hue: hi - lo > 0.5 && h >= hue.0 && h <= hue.1,
                };
                chroma.push(entry.pack());
            }
        }
        ColorLuts {
            color,
            hue,
            luma,
            chroma,
        }
    }
}

/// HSV/HLS hue in degrees of an RGB triple whose max and min are given.
pub(super) fn hue_degrees(r: f64, g: f64, b: f64, max: f64, min: f64) -> f64 {
    let c = max - min;
    if c <= 0.0 {
        return 0.0;
    }
    let h = if max == r {
        ((g - b) / c).rem_euclid(6.0)
    } else if max == g {
        (b - r) / c + 2.0
    } else {
        (r - g) / c + 4.0
    };
    60.0 * h
}
