//! The `--report` file: the writer chosen by the path's extension, behind a
//! [`PendingFile`] so that a failed run leaves no report that looks complete; or `-`, JSON
//! Lines on standard output, each line flushed as its frame is done, for a program that reads
//! the run as it goes.

use std::fs::File;
use std::io::{BufWriter, Stdout};
use std::path::{Path, PathBuf};

use super::csv::CsvRecords;
use super::jsonl::JsonLines;
use super::record::{FrameRecord, FrameSink};
use crate::output::{OutputError, PendingFile};

/// The report formats, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReportFormat {
    /// `.jsonl`: one JSON object per line, every field.
    JsonLines,
    /// `.csv`: a header row and flat columns (no TuSimple arrays).
    Csv,
}

impl ReportFormat {
    /// The accepted extensions, for messages.
    pub const EXTENSIONS: &'static str = ".jsonl, .csv";

    /// The format for `path`'s extension (case does not matter); `-` (standard output) is JSON
    /// Lines.
    ///
    /// # Errors
    /// Any other extension, or none.
    pub fn from_path(path: &Path) -> Result<Self, ReportError> {
        if is_stdout(path) {
            return Ok(ReportFormat::JsonLines);
        }
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("jsonl") => Ok(ReportFormat::JsonLines),
            Some("csv") => Ok(ReportFormat::Csv),
            _ => Err(ReportError::Extension {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// A report that cannot be opened or written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(
        "{}: unknown report format (expected a file name ending in {})",
        path.display(),
        ReportFormat::EXTENSIONS
    )]
    Extension { path: PathBuf },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{}: cannot write report: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Whether a report path names standard output (`-`).
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

enum Writer {
    JsonLines(JsonLines<BufWriter<File>>),
    // Boxed: the csv writer carries its own state (hundreds of bytes); one allocation per run.
    Csv(Box<CsvRecords<BufWriter<File>>>),
    /// `-`: flushed after every line, so a reader sees each frame as it is done. `closed_at`:
    /// the frame whose line the reader was gone for (a broken pipe), after which nothing more is
    /// written.
    Stdout {
        lines: JsonLines<BufWriter<Stdout>>,
        closed_at: Option<u64>,
    },
}

/// An open `--report` file; a [`FrameSink`]. It appears at its path only on
/// [`commit`](Self::commit); dropped uncommitted, it leaves nothing behind. On standard output
/// (`-`) every line is there as soon as its frame is done, and nothing is taken back.
pub struct ReportFile {
    /// `None` for standard output.
    pending: Option<PendingFile>,
    writer: Writer,
}

impl ReportFile {
    /// Open a temporary file beside `path` with the writer its extension asks for; for `-`,
    /// JSON Lines on standard output.
    ///
    /// # Errors
    /// An unknown extension, or the file cannot be created (missing or read-only directory).
    pub fn create(path: &Path) -> Result<Self, ReportError> {
        if is_stdout(path) {
            let lines = JsonLines::new(BufWriter::new(std::io::stdout()));
            return Ok(ReportFile {
                pending: None,
                writer: Writer::Stdout {
                    lines,
                    closed_at: None,
                },
            });
        }
        let format = ReportFormat::from_path(path)?;
        let (pending, w) = PendingFile::create_writer(path)?;
        let writer = match format {
            ReportFormat::JsonLines => Writer::JsonLines(JsonLines::new(w)),
            ReportFormat::Csv => {
                let csv = CsvRecords::new(w).map_err(|source| ReportError::Write {
                    path: path.to_path_buf(),
                    source,
                })?;
                Writer::Csv(Box::new(csv))
            }
        };
        Ok(ReportFile {
            pending: Some(pending),
            writer,
        })
    }

    pub fn format(&self) -> ReportFormat {
        match self.writer {
            Writer::JsonLines(_) | Writer::Stdout { .. } => ReportFormat::JsonLines,
            Writer::Csv(_) => ReportFormat::Csv,
        }
    }

    /// On standard output: the frame from which no line was written because the reader had
    /// closed its end (`None`: every line went out, or the report is a file).
    pub fn reader_gone_at(&self) -> Option<u64> {
        match self.writer {
            Writer::Stdout { closed_at, .. } => closed_at,
            _ => None,
        }
    }

    /// Flush and move the finished report into place.
    ///
    /// # Errors
    /// The flush or the rename fails; the temporary file is then removed.
    pub fn commit(self) -> Result<PathBuf, ReportError> {
        let flushed = match self.writer {
            Writer::JsonLines(w) => w.into_inner().map(drop),
            Writer::Csv(w) => w.into_inner().map(drop),
            // Every line was flushed as it was written.
            Writer::Stdout { .. } => Ok(()),
        };
        let Some(pending) = self.pending else {
            return Ok(PathBuf::from("-"));
        };
        flushed.map_err(|source| ReportError::Write {
            path: pending.target().to_path_buf(),
            source,
        })?;
        Ok(pending.commit()?)
    }
}

impl FrameSink for ReportFile {
    fn frame(&mut self, record: &FrameRecord) -> std::io::Result<()> {
        match &mut self.writer {
            Writer::JsonLines(w) => w.write(record),
            Writer::Csv(w) => w.write(record),
            Writer::Stdout {
                closed_at: Some(_), ..
            } => Ok(()),
            Writer::Stdout { lines, closed_at } => {
                match lines.write(record).and_then(|()| lines.flush()) {
                    // The program reading the lines has gone (`lanetrack ... | head`): the
                    // run, and the video it records, go on without the report.
                    Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
                        *closed_at = Some(record.frame);
                        Ok(())
                    }
                    r => r,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_follows_the_extension() {
        let f = |p: &str| ReportFormat::from_path(Path::new(p));
        assert_eq!(f("a/r.jsonl").unwrap(), ReportFormat::JsonLines);
        assert_eq!(f("r.CSV").unwrap(), ReportFormat::Csv);
        for bad in ["r.json", "r", "r.txt"] {
            let e = f(bad).unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains(".jsonl, .csv"), "{e}");
        }
    }

    #[test]
    fn uncommitted_report_leaves_nothing_and_committed_one_is_complete() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.csv");
        let mut r = ReportFile::create(&path).unwrap();
        r.frame(&FrameRecord::new(0, 0.0)).unwrap();
        drop(r);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

        let mut r = ReportFile::create(&path).unwrap();
        r.frame(&FrameRecord::new(0, 0.0)).unwrap();
        r.commit().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 2, "{text}");
        assert!(text.starts_with("frame,pts_s,"));
    }
}
