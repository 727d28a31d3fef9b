//! Per-frame records (the `--report` JSON Lines) and the run summary (`--summary`).

use std::collections::BTreeMap;
use std::io::Write;

use serde::Serialize;

use crate::pipeline::StageStat;

/// One frame's results, written as one JSON line, in frame order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameRecord {
    /// Index in decode order, from 0.
    pub frame: u64,
    /// Presentation time in seconds (input stream clock).
    pub pts_s: f64,
}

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

    /// # Errors
    /// The underlying writer fails to flush.
    pub fn into_inner(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// The whole run in numbers (`--summary`).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub input: String,
    pub output: Option<String>,
    pub frames: u64,
    pub wall_s: f64,
    pub fps: f64,
    pub stages: BTreeMap<String, StageStat>,
    pub threads: usize,
    pub width: usize,
    pub height: usize,
    /// Stopped early by SIGINT/SIGTERM; the output holds the frames done so far.
    pub interrupted: bool,
    /// Damage found in the input (corrupt packets, early end), with where it was met.
    pub input_damage: Vec<String>,
}
