//! The JSON Lines report writer.

use std::io::Write;

use super::record::{FrameRecord, FrameSink};

/// Writes [`FrameRecord`]s as JSON Lines.
pub struct JsonLines<W: Write> {
    out: W,
}

impl<W: Write> JsonLines<W> {
    pub fn new(out: W) -> Self {
        JsonLines { out }
    }

    /// # Errors
    /// The underlying writer fails.
    pub fn write(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        serde_json::to_writer(&mut self.out, record)?;
        self.out.write_all(b"\n")
    }

    /// Hand what was written so far on (a line-by-line reader sees it).
    ///
    /// # Errors
    /// The underlying writer fails to flush.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }

    /// # Errors
    /// The underlying writer fails to flush.
    pub fn into_inner(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

impl<W: Write + Send> FrameSink for JsonLines<W> {
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        self.write(record)
    }
}
