//! The CSV of a run: the header and every row from the output table
//! ([`crate::io::outputs`]), values in Rust's shortest round-trip exponent form,
//! streamed row by row to a temporary file that is published when the run ends
//! ([`crate::io::atomic`]), within an [`OutputBudget`] of rows and bytes that stops a
//! run before it fills a disk.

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

/// How much a run's CSV may hold: a run that would write more stops with an error
/// saying so (and how to raise it) before the disk fills.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputBudget {
    /// Most rows.
    pub max_rows: u64,
    /// Most bytes.
    pub max_bytes: u64,
}

impl OutputBudget {
    /// The default rows (`simulate --max-rows`).
    pub const DEFAULT_MAX_ROWS: u64 = 2_000_000;
    /// The default megabytes (`simulate --max-output-mb`): 10⁶ bytes each.
    pub const DEFAULT_MAX_MB: u64 = 1_000;
}

impl Default for OutputBudget {
    /// Two million rows, 1 GB: some 50 times the longest built-in run's CSV.
    fn default() -> Self {
        OutputBudget { max_rows: Self::DEFAULT_MAX_ROWS, max_bytes: Self::DEFAULT_MAX_MB * 1_000_000 }
    }
}

/// A CSV being streamed to its temporary.
pub struct CsvWriter {
    file: Pending,
    line: String,
    budget: OutputBudget,
    rows: u64,
    bytes: u64,
}

impl CsvWriter {
    /// Starts the CSV for `path` with its header, within the default budget.
    pub fn create(path: &Path) -> Result<CsvWriter, WriteError> {
        CsvWriter::with_budget(path, OutputBudget::default())
    }

    /// Starts the CSV for `path` with its header, within `budget`.
    pub fn with_budget(path: &Path, budget: OutputBudget) -> Result<CsvWriter, WriteError> {
        let mut file = Pending::create(path)?;
        let header = header().join(",");
        writeln!(file.writer(), "{header}").map_err(|e| file.error(e))?;
        Ok(CsvWriter { file, line: String::new(), budget, rows: 0, bytes: header.len() as u64 + 1 })
    }

    /// Appends the row of `s`; an error once the row would exceed the budget.
    pub fn write(&mut self, s: &Sample) -> Result<(), WriteError> {
        self.line.clear();
        for (i, q) in outputs().iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            let _ = write!(self.line, "{:e}", q.value(s));
        }
        self.line.push('\n');
        self.rows += 1;
        self.bytes += self.line.len() as u64;
        if self.rows > self.budget.max_rows || self.bytes > self.budget.max_bytes {
            let spent = if self.rows > self.budget.max_rows {
                format!("{} rows (--max-rows)", self.budget.max_rows)
            } else {
                format!("{} MB (--max-output-mb)", self.budget.max_bytes as f64 / 1e6)
            };
            return Err(self.file.error(std::io::Error::other(format!(
                "the output budget of {spent} is spent at t = {} s; raise it, or record less often with \
                 --output-interval",
                crate::naming::number(s.t)
            ))));
        }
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
