//! The CSV of a run: the header and every row from the output table
//! ([`crate::io::outputs`]), values in Rust's shortest round-trip exponent form,
//! streamed row by row to a temporary file that is published when the run ends
//! ([`crate::io::atomic`]).

use std::fmt::Write as _;
use std::path::Path;

use crate::io::atomic::{publish, Pending, WriteError};
use crate::io::outputs::outputs;
use crate::scenario::run::{Run, Sample};

/// The CSV header: the output table's names, each ending in its unit.
pub fn header() -> Vec<&'static str> {
    outputs().iter().map(|q| q.name.as_str()).collect()
}

/// The values of one CSV row, in [`header`] order (NaN where a quantity does not apply).
pub fn row(s: &Sample) -> Vec<f64> {
    outputs().iter().map(|q| q.value(s)).collect()
}

/// A CSV being streamed to its temporary.
pub struct CsvWriter {
    file: Pending,
    line: String,
}

impl CsvWriter {
    /// Starts the CSV for `path` with its header.
    pub fn create(path: &Path) -> Result<CsvWriter, WriteError> {
        let mut file = Pending::create(path)?;
        let header = header().join(",");
        writeln!(file.writer(), "{header}").map_err(|e| file.error(e))?;
        Ok(CsvWriter { file, line: String::new() })
    }

    /// Appends the row of `s`.
    pub fn write(&mut self, s: &Sample) -> Result<(), WriteError> {
        self.line.clear();
        for (i, q) in outputs().iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            let _ = write!(self.line, "{:e}", q.value(s));
        }
        self.line.push('\n');
        let line = &self.line;
        self.file.writer().write_all(line.as_bytes()).map_err(|e| self.file.error(e))
    }

    /// The finished temporary, ready to publish.
    pub fn finish(self) -> Result<Pending, WriteError> {
        self.file.finish()
    }
}

/// Writes the run as CSV to `path`, atomically.
pub fn write_csv(run: &Run, path: &Path) -> Result<(), WriteError> {
    let mut csv = CsvWriter::create(path)?;
    for s in &run.samples {
        csv.write(s)?;
    }
    publish(vec![csv.finish()?])
}
