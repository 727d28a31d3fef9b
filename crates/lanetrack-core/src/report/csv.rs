//! [`FrameRecord`]s as CSV: one header row, then one row per frame, flat columns.
//!
//! The columns are the JSON fields in the same order, with each fit `[a, b, c]` spread over
//! `<name>_a`, `<name>_b`, `<name>_c` and the vanishing point `[x, y]` over
//! `vanishing_point_x`, `vanishing_point_y`; a null is an empty cell, booleans are `true`/`false`,
//! numbers are written in Rust's shortest round-trip form (so parsing a cell gives back the
//! exact `f64` the JSON line holds).
//!
//! The TuSimple arrays `h_samples` and `lanes` are left out: they hold one point per sample row
//! (dozens, depending on the frame height) and are empty on frames without a lane, so as
//! columns they would make the header depend on the video and bury the numbers a spreadsheet is
//! opened for. They exist for `lanetrack eval` and dataset tools, which read the JSON Lines.
//!
//! The `csv` crate does the quoting (a `rejection` reason holds commas and quotes); the columns
//! are listed by hand rather than derived with serde because its CSV serializer cannot flatten
//! the fit arrays. A unit test checks that every JSON field has its columns here, so a new
//! field cannot silently go missing from the CSV.

use std::io::Write;

use super::record::{FrameRecord, FrameSink};

/// The header row.
pub const CSV_COLUMNS: &[&str] = &[
    "frame",
    "pts_s",
    "detected",
    "rejection",
    "left_fit_a",
    "left_fit_b",
    "left_fit_c",
    "right_fit_a",
    "right_fit_b",
    "right_fit_c",
    "radius_m",
    "curvature_per_m",
    "offset_m",
    "lane_width_m",
    "left_pixels",
    "right_pixels",
    "measured_radius_m",
    "measured_offset_m",
    "status",
    "confidence",
    "measurement_accepted",
    "innovation",
    "since_accepted_s",
    "restarted",
    "departure",
    "tlc_s",
    "vanishing_point_x",
    "vanishing_point_y",
    "turn",
    "dropped",
];

/// JSON fields with no CSV column (see the module doc for why).
pub const CSV_OMITTED: &[&str] = &["h_samples", "lanes"];

/// Writes [`FrameRecord`]s as CSV rows.
pub struct CsvRecords<W: Write> {
    out: csv::Writer<W>,
    row: Vec<String>,
}

impl<W: Write> CsvRecords<W> {
    /// Start the file with its header row.
    ///
    /// # Errors
    /// The underlying writer fails.
    pub fn new(out: W) -> std::io::Result<Self> {
        let mut out = csv::Writer::from_writer(out);
        out.write_record(CSV_COLUMNS)?;
        Ok(CsvRecords {
            out,
            row: Vec::with_capacity(CSV_COLUMNS.len()),
        })
    }

    /// # Errors
    /// The underlying writer fails.
    pub fn write(&mut self, r: &FrameRecord) -> std::io::Result<()> {
        let row = &mut self.row;
        row.clear();
        row.push(r.frame.to_string());
        row.push(num(Some(r.pts_s)));
        row.push(r.detected.to_string());
        row.push(r.rejection.clone().unwrap_or_default());
        for fit in [r.left_fit, r.right_fit] {
            for i in 0..3 {
                row.push(num(fit.map(|f| f[i])));
            }
        }
        for v in [r.radius_m, r.curvature_per_m, r.offset_m, r.lane_width_m] {
            row.push(num(v));
        }
        row.push(r.left_pixels.to_string());
        row.push(r.right_pixels.to_string());
        row.push(num(r.measured_radius_m));
        row.push(num(r.measured_offset_m));
        row.push(r.status.map(|s| s.name().to_string()).unwrap_or_default());
        row.push(num(Some(r.confidence)));
        row.push(r.measurement_accepted.to_string());
        row.push(num(r.innovation));
        row.push(num(r.since_accepted_s));
        row.push(r.restarted.to_string());
        row.push(
            r.departure
                .map(|s| s.name().to_string())
                .unwrap_or_default(),
        );
        row.push(num(r.tlc_s));
        for i in 0..2 {
            row.push(num(r.vanishing_point.map(|p| p[i])));
        }
        row.push(r.turn.map(|t| t.name().to_string()).unwrap_or_default());
        row.push(r.dropped.to_string());
        debug_assert_eq!(row.len(), CSV_COLUMNS.len());
        self.out.write_record(row.iter())?;
        Ok(())
    }

    /// # Errors
    /// The underlying writer fails to flush.
    pub fn into_inner(self) -> std::io::Result<W> {
        self.out
            .into_inner()
            .map_err(|e| std::io::Error::new(e.error().kind(), e.error().to_string()))
    }
}

impl<W: Write + Send> FrameSink for CsvRecords<W> {
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        self.write(record)
    }
}

/// A number cell: empty for null and for non-finite values (which JSON also writes as null).
fn num(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => v.to_string(),
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::departure::Side;
    use crate::track::TrackStatus;

    fn sample() -> FrameRecord {
        let mut r = FrameRecord::new(7, 0.28);
        r.rejection = Some("lane width 5.10 m (expected 2.6 ..= 4.8), \"odd\"".into());
        r.left_fit = Some([1e-4, -0.25, 101.5]);
        r.right_fit = Some([2e-4, -0.5, 300.0]);
        r.offset_m = Some(-0.125);
        r.status = Some(TrackStatus::Coasting);
        r.confidence = 0.5;
        r.departure = Some(Side::Left);
        r.tlc_s = Some(0.75);
        r.vanishing_point = Some([640.5, 410.25]);
        r.turn = Some(crate::hough::Turn::Straight);
        r.h_samples = vec![240, 250];
        r.lanes = vec![vec![1.0, 2.0], vec![3.0, 4.0]];
        r.dropped = true;
        r
    }

    #[test]
    fn every_json_field_has_its_columns() {
        let json = serde_json::to_value(sample()).unwrap();
        for key in json.as_object().unwrap().keys() {
            let fits = ["a", "b", "c"].map(|s| format!("{key}_{s}"));
            let point = ["x", "y"].map(|s| format!("{key}_{s}"));
            assert!(
                CSV_COLUMNS.contains(&key.as_str())
                    || fits.iter().all(|f| CSV_COLUMNS.contains(&f.as_str()))
                    || point.iter().all(|f| CSV_COLUMNS.contains(&f.as_str()))
                    || CSV_OMITTED.contains(&key.as_str()),
                "JSON field {key} has no CSV column: add it to CSV_COLUMNS and CsvRecords::write"
            );
        }
    }

    #[test]
    fn rows_round_trip_with_quoting_and_empty_nulls() {
        let mut w = CsvRecords::new(Vec::new()).unwrap();
        w.write(&sample()).unwrap();
        w.write(&FrameRecord::new(8, 0.32)).unwrap();
        let bytes = w.into_inner().unwrap();
        let mut rd = csv::Reader::from_reader(bytes.as_slice());
        assert_eq!(
            rd.headers().unwrap().iter().collect::<Vec<_>>(),
            CSV_COLUMNS
        );
        let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 2);
        let col = |name: &str| CSV_COLUMNS.iter().position(|c| *c == name).unwrap();
        assert_eq!(&rows[0][col("rejection")], sample().rejection.unwrap());
        assert_eq!(rows[0][col("left_fit_a")].parse::<f64>().unwrap(), 1e-4);
        assert_eq!(&rows[0][col("status")], "coasting");
        assert_eq!(&rows[0][col("departure")], "left");
        assert_eq!(&rows[1][col("offset_m")], "");
        assert_eq!(&rows[1][col("status")], "");
        assert_eq!(&rows[1][col("detected")], "false");
    }
}
