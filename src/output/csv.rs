//! The CSV outputs: series.csv (one row per output time, flushed after every row so an
//! interrupted run keeps every row up to its last frame) and bodies.csv (one row per step,
//! flushed at each output time); a header of `name [unit]`.

use crate::diagnostics::Column;
use std::io::Write;
use std::path::{Path, PathBuf};

pub struct SeriesWriter {
    out: std::fs::File,
    path: PathBuf,
    /// Rows formatted and not yet written.
    pending: String,
    /// Bytes of whole rows on disk: a failed write is cut back to it, so no row is torn.
    len: u64,
    /// Write after every row (series.csv) or only on `flush` (bodies.csv, one row per step).
    eager: bool,
}

/// An I/O error with the file it happened on.
pub fn at(path: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

impl SeriesWriter {
    pub fn create(path: &Path, columns: &[Column]) -> std::io::Result<Self> {
        let mut open = std::fs::OpenOptions::new();
        open.write(true).create(true).truncate(true);
        #[cfg(unix)]
        std::os::unix::fs::OpenOptionsExt::custom_flags(&mut open, libc::O_NOFOLLOW);
        let out = open.open(path).map_err(|e| at(path, e))?;
        let header: Vec<String> = columns.iter().map(|c| format!("{} [{}]", c.name, c.unit)).collect();
        let mut w = Self {
            out,
            path: path.to_path_buf(),
            pending: header.join(",") + "\n",
            len: 0,
            eager: true,
        };
        w.flush()?;
        Ok(w)
    }

    /// As `create`, flushed only by `flush` (and on drop).
    pub fn create_buffered(path: &Path, columns: &[Column]) -> std::io::Result<Self> {
        let mut w = Self::create(path, columns)?;
        w.eager = false;
        Ok(w)
    }

    /// Write the pending rows; on failure cut the file back to its last whole row.
    pub fn flush(&mut self) -> std::io::Result<()> {
        if self.pending.is_empty() {
            return Ok(());
        }
        match self.out.write_all(self.pending.as_bytes()) {
            Ok(()) => {
                self.len += self.pending.len() as u64;
                self.pending.clear();
                Ok(())
            }
            Err(e) => {
                self.pending.clear();
                self.out.set_len(self.len).ok();
                Err(at(&self.path, e))
            }
        }
    }

    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        let cells: Vec<String> = values.iter().map(|v| format!("{v:e}")).collect();
        self.pending.push_str(&cells.join(","));
        self.pending.push('\n');
        if self.eager {
            self.flush()?;
        }
        Ok(())
    }
}

impl Drop for SeriesWriter {
    fn drop(&mut self) {
        self.flush().ok();
    }
}

/// Read a series.csv back: column names (units stripped) and rows.
pub fn read(path: &Path) -> std::io::Result<(Vec<String>, Vec<Vec<f64>>)> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let names = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(|h| h.split(" [").next().unwrap_or(h).trim().to_string())
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| v.trim().parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    Ok((names, rows))
}

/// `series.csv`: one row per new output time, flushed at once.
pub struct SeriesSink {
    path: PathBuf,
    writer: Option<SeriesWriter>,
}

impl SeriesSink {
    pub fn new(dir: &Path) -> Self {
        SeriesSink {
            path: dir.join("series.csv"),
            writer: None,
        }
    }
}

impl super::Sink for SeriesSink {
    fn start(&mut self, run: &super::Start<'_>) -> std::io::Result<()> {
        let mut w = SeriesWriter::create(&self.path, &crate::diagnostics::columns_of(run.case))?;
        for r in &run.loop_state.rows {
            w.row(r)?;
        }
        self.writer = Some(w);
        Ok(())
    }

    fn sample(&mut self, sample: &super::Sample<'_>) -> std::io::Result<()> {
        match self.writer.as_mut() {
            Some(w) if sample.new => w.row(sample.row),
            _ => Ok(()),
        }
    }
}

/// `bodies.csv`: `t`, `step`, `dt` and every body's columns after every step (forces: the
/// step's mean), flushed at each output time and at the end.
pub struct BodiesSink {
    path: PathBuf,
    writer: Option<SeriesWriter>,
}

impl BodiesSink {
    pub fn new(dir: &Path) -> Self {
        BodiesSink {
            path: dir.join("bodies.csv"),
            writer: None,
        }
    }
}

impl super::Sink for BodiesSink {
    fn start(&mut self, run: &super::Start<'_>) -> std::io::Result<()> {
        let mut w = SeriesWriter::create_buffered(&self.path, &crate::diagnostics::step_columns(run.case))?;
        for r in &run.loop_state.body_rows {
            w.row(r)?;
        }
        w.flush()?;
        self.writer = Some(w);
        Ok(())
    }

    fn step(&mut self, _solver: &crate::scheme::Solver, lp: &super::LoopState) -> std::io::Result<()> {
        match (self.writer.as_mut(), lp.body_rows.last()) {
            (Some(w), Some(row)) => w.row(row),
            _ => Ok(()),
        }
    }

    fn sample(&mut self, _sample: &super::Sample<'_>) -> std::io::Result<()> {
        self.writer.as_mut().map_or(Ok(()), |w| w.flush())
    }

    fn finish(&mut self, _end: &super::Finish<'_>) -> std::io::Result<()> {
        self.writer.as_mut().map_or(Ok(()), |w| w.flush())
    }
}
