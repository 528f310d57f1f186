//! series.csv: one row per output time, a header of `name [unit]`, flushed after every row so an
//! interrupted run keeps every row up to its last frame.

use crate::diagnostics::Column;
use std::io::{BufWriter, Write};
use std::path::Path;

pub struct SeriesWriter {
    out: BufWriter<std::fs::File>,
    /// Flush after every row (series.csv) or only on `flush` (bodies.csv, one row per step).
    eager: bool,
}

impl SeriesWriter {
    pub fn create(path: &Path, columns: &[Column]) -> std::io::Result<Self> {
        let mut out = BufWriter::new(std::fs::File::create(path)?);
        let header: Vec<String> = columns.iter().map(|c| format!("{} [{}]", c.name, c.unit)).collect();
        writeln!(out, "{}", header.join(","))?;
        out.flush()?;
        Ok(Self { out, eager: true })
    }

    /// As `create`, flushed only by `flush` (and on drop).
    pub fn create_buffered(path: &Path, columns: &[Column]) -> std::io::Result<Self> {
        let mut w = Self::create(path, columns)?;
        w.eager = false;
        Ok(w)
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }

    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        let cells: Vec<String> = values.iter().map(|v| format!("{v:e}")).collect();
        writeln!(self.out, "{}", cells.join(","))?;
        if self.eager {
            self.out.flush()?;
        }
        Ok(())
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
