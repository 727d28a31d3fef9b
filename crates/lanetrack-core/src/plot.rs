//! `--plot`: offset, radius (log scale) and confidence over time, one panel each, with the
//! stretches where the track was lost shaded, as PNG or SVG (by extension).
//!
//! The series are collected by [`PlotSeries`], a [`FrameSink`] fed in the same pass as the
//! report, then drawn with `plotters` once the run is over. Text uses the bundled DejaVu Sans
//! through plotters' `ab_glyph` backend, so no system font library is involved. PNGs are
//! [`PLOT_WIDTH`] x [`PLOT_HEIGHT`] pixels; SVGs have the same size in user units.

use std::io::Write;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::departure::Side;
use crate::output::{OutputError, PendingFile};
use crate::report::{FrameRecord, FrameSink};
use crate::track::TrackStatus;

/// Width of the picture, pixels.
pub const PLOT_WIDTH: u32 = 1200;
/// Height of the picture, pixels.
pub const PLOT_HEIGHT: u32 = 900;

/// Radii are drawn between these (log axis): the lane checks reject radii below 150 m and the
/// tracker caps straights at 100 km.
const RADIUS_RANGE_M: (f64, f64) = (50.0, 200_000.0);

/// Shading of lost stretches (light red) and departure warnings (light orange).
const LOST_SHADE: RGBColor = RGBColor(250, 200, 200);
const DEPARTURE_SHADE: RGBColor = RGBColor(255, 220, 150);
const SERIES: RGBColor = RGBColor(20, 80, 180);
const MEASURED: RGBColor = RGBColor(150, 150, 150);

/// The plot formats, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotFormat {
    Png,
    Svg,
}

impl PlotFormat {
    /// The accepted extensions, for messages.
    pub const EXTENSIONS: &'static str = ".png, .svg";

    /// # Errors
    /// Any extension but `.png` or `.svg` (any case).
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(PlotFormat::Png),
            Some("svg") => Ok(PlotFormat::Svg),
            _ => Err(PlotError::Extension {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// A plot that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error(
        "{}: unknown plot format (expected a file name ending in {})",
        path.display(),
        PlotFormat::EXTENSIONS
    )]
    Extension { path: PathBuf },
    #[error("{}: drawing the plot failed: {message}", path.display())]
    Draw { path: PathBuf, message: String },
    #[error("{}: cannot write plot: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// One frame's values, as drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Point {
    t: f64,
    offset_m: Option<f64>,
    measured_offset_m: Option<f64>,
    radius_m: Option<f64>,
    confidence: f64,
    lost: bool,
    departure: Option<Side>,
}

/// The per-frame values a plot needs, collected from the records (56 bytes a frame).
#[derive(Clone, Debug, Default)]
pub struct PlotSeries {
    points: Vec<Point>,
}

impl PlotSeries {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn add(&mut self, r: &FrameRecord) {
        self.points.push(Point {
            t: r.pts_s,
            offset_m: r.offset_m.filter(|v| v.is_finite()),
            measured_offset_m: r.measured_offset_m.filter(|v| v.is_finite()),
            radius_m: r.radius_m.filter(|v| v.is_finite()).map(f64::abs),
            confidence: r.confidence,
            lost: r.status == Some(TrackStatus::Lost),
            departure: r.departure,
        });
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// `[start, end)` time spans of consecutive frames for which `pred` holds; a frame lasts
    /// until the next one starts (the last one as long as the one before it).
    fn spans(&self, pred: impl Fn(&Point) -> bool) -> Vec<(f64, f64)> {
        let p = &self.points;
        let end_of = |i: usize| match (p.get(i + 1), i.checked_sub(1).and_then(|j| p.get(j))) {
            (Some(next), _) => next.t,
            (None, Some(prev)) => p[i].t + (p[i].t - prev.t),
            (None, None) => p[i].t,
        };
        let mut spans: Vec<(f64, f64)> = Vec::new();
        let mut open: Option<f64> = None;
        for (i, pt) in p.iter().enumerate() {
            match (pred(pt), open) {
                (true, None) => open = Some(pt.t),
                (false, Some(s)) => {
                    spans.push((s, pt.t));
                    open = None;
                }
                _ => {}
            }
            if let (Some(s), true) = (open, i + 1 == p.len()) {
                spans.push((s, end_of(i)));
            }
        }
        spans
    }

    /// Time spans with the track lost.
    pub fn lost_spans(&self) -> Vec<(f64, f64)> {
        self.spans(|p| p.lost)
    }

    /// Runs of consecutive frames that have a value, as line segments.
    fn segments(&self, value: impl Fn(&Point) -> Option<f64>) -> Vec<Vec<(f64, f64)>> {
        let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut cur = Vec::new();
        for p in &self.points {
            match value(p) {
                Some(v) => cur.push((p.t, v)),
                None if !cur.is_empty() => out.push(std::mem::take(&mut cur)),
                None => {}
            }
        }
        if !cur.is_empty() {
            out.push(cur);
        }
        out
    }
}

impl FrameSink for PlotSeries {
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        self.add(record);
        Ok(())
    }
}

/// Draw `series` into `path` (PNG or SVG, by extension), titled `title`. The file appears only
/// when complete.
///
/// # Errors
/// An unknown extension, a file that cannot be written, or a drawing failure.
pub fn write_plot(path: &Path, series: &PlotSeries, title: &str) -> Result<PathBuf, PlotError> {
    let format = PlotFormat::from_path(path)?;
    register_font();
    let draw_err = |e: String| PlotError::Draw {
        path: path.to_path_buf(),
        message: e,
    };
    let write_err = |source: std::io::Error| PlotError::Write {
        path: path.to_path_buf(),
        source,
    };
    let (pending, mut out) = PendingFile::create_writer(path)?;
    let size = (PLOT_WIDTH, PLOT_HEIGHT);
    match format {
        PlotFormat::Png => {
            let mut rgb = vec![0u8; PLOT_WIDTH as usize * PLOT_HEIGHT as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
                draw(&root, series, title).map_err(|e| draw_err(e.to_string()))?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            use image::ImageEncoder;
            image::codecs::png::PngEncoder::new(&mut out)
                .write_image(
                    &rgb,
                    PLOT_WIDTH,
                    PLOT_HEIGHT,
                    image::ExtendedColorType::Rgb8,
                )
                .map_err(|e| write_err(std::io::Error::other(e)))?;
        }
        PlotFormat::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                draw(&root, series, title).map_err(|e| draw_err(e.to_string()))?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            out.write_all(svg.as_bytes()).map_err(write_err)?;
        }
    }
    out.flush().map_err(write_err)?;
    drop(out);
    Ok(pending.commit()?)
}

/// plotters' `ab_glyph` text looks fonts up by family name in a process-wide table.
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bundled font is a fixed, known-good file; if it ever failed to parse, text would
        // be missing from the plot (and the drawing would report it), not the process.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            crate::overlay::FONT_BYTES,
        );
    });
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &PlotSeries,
    title: &str,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("{title}  —  grey: measured offset · red: lane lost · orange: departure warning"),
        ("sans-serif", 22),
    )?;
    let (t0, t1) = match (s.points.first(), s.points.last()) {
        (Some(a), Some(b)) if b.t > a.t => (a.t, b.t),
        (Some(a), _) => (a.t, a.t + 1.0),
        _ => (0.0, 1.0),
    };
    let panels = root.split_evenly((3, 1));
    let lost = s.lost_spans();
    let departures = s.spans(|p| p.departure.is_some());

    // Offset: symmetric range that holds every value, at least ±1 m.
    let reach = s
        .points
        .iter()
        .filter_map(|p| p.offset_m)
        .fold(1.0f64, |m, v| m.max(v.abs() * 1.1));
    let mut c = chart(&panels[0], t0..t1, -reach..reach)?;
    c.configure_mesh()
        .y_desc("offset (m, + right)")
        .x_desc("time (s)")
        .label_style(("sans-serif", 15))
        .max_light_lines(2)
        .draw()?;
    shade(&mut c, &departures, -reach, reach, DEPARTURE_SHADE)?;
    shade(&mut c, &lost, -reach, reach, LOST_SHADE)?;
    c.draw_series(LineSeries::new([(t0, 0.0), (t1, 0.0)], BLACK.mix(0.4)))?;
    lines(&mut c, s.segments(|p| p.measured_offset_m), MEASURED, 1)?;
    lines(&mut c, s.segments(|p| p.offset_m), SERIES, 2)?;

    let (lo, hi) = RADIUS_RANGE_M;
    let mut c = ChartBuilder::on(&panels[1])
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(80)
        .build_cartesian_2d(t0..t1, (lo..hi).log_scale())?;
    c.configure_mesh()
        .y_desc("|radius| (m, log)")
        .x_desc("time (s)")
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style(("sans-serif", 15))
        .max_light_lines(2)
        .draw()?;
    shade(&mut c, &lost, lo, hi, LOST_SHADE)?;
    let clamp = |p: &Point| p.radius_m.map(|r| r.clamp(lo, hi));
    lines(&mut c, s.segments(clamp), SERIES, 2)?;

    let mut c = chart(&panels[2], t0..t1, 0.0..1.05)?;
    c.configure_mesh()
        .y_desc("confidence")
        .x_desc("time (s)")
        .label_style(("sans-serif", 15))
        .max_light_lines(2)
        .draw()?;
    shade(&mut c, &lost, 0.0, 1.05, LOST_SHADE)?;
    lines(&mut c, s.segments(|p| Some(p.confidence)), SERIES, 2)?;
    Ok(())
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(80)
        .build_cartesian_2d(x, y)
}

fn shade<DB: DrawingBackend, X, Y>(
    c: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    spans: &[(f64, f64)],
    y0: f64,
    y1: f64,
    color: RGBColor,
) -> DrawResult<DB>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    c.draw_series(
        spans
            .iter()
            .map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], color.filled())),
    )?;
    Ok(())
}

fn lines<DB: DrawingBackend, X, Y>(
    c: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    segments: Vec<Vec<(f64, f64)>>,
    color: RGBColor,
    width: u32,
) -> DrawResult<DB>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for seg in segments {
        c.draw_series(LineSeries::new(seg, color.stroke_width(width)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(lost: &[bool]) -> PlotSeries {
        let mut s = PlotSeries::new();
        for (i, &l) in lost.iter().enumerate() {
            let mut r = FrameRecord::new(i as u64, i as f64 * 0.5);
            r.status = Some(if l {
                TrackStatus::Lost
            } else {
                TrackStatus::Tracking
            });
            s.add(&r);
        }
        s
    }

    #[test]
    fn lost_spans_cover_their_frames() {
        let s = series(&[false, true, true, false, true]);
        assert_eq!(s.lost_spans(), [(0.5, 1.5), (2.0, 2.5)]);
        assert!(series(&[false, false]).lost_spans().is_empty());
    }

    #[test]
    fn extension_picks_the_format() {
        assert_eq!(
            PlotFormat::from_path(Path::new("p.PNG")).unwrap(),
            PlotFormat::Png
        );
        let e = PlotFormat::from_path(Path::new("p.jpg"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.jpg") && e.contains(".png, .svg"), "{e}");
    }
}
