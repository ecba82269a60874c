//! The CSV of a run: the header and every row from the output table
//! ([`crate::io::outputs`]), written by the `csv` crate, values as the shortest decimals
//! that read back to the same numbers ([`knuckle_naming::Decimal`]: `0.5270894341022875`,
//! `6.6e-63`, never `-0`), streamed row by row to a temporary file that is published when
//! the run ends ([`crate::io::atomic`]), within an [`OutputBudget`] of rows and bytes
//! that stops a run before it fills a disk. A value below 1e-12 of its column's scale
//! is written as `0` ([`Decimal::denoised`]): the scale is the larger of 1 (in the
//! column's SI unit) and the largest magnitude the column has held so far (the CSV
//! streams, so a later row cannot rescale an earlier one).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use knuckle_naming::Decimal;

use crate::io::atomic::{publish, Pending, WriteError};
use crate::io::outputs::{outputs, run_outputs};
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

/// A CSV being streamed to its temporary: the run's table ([`CsvWriter::write`]) or
/// another of its tables (the wire's, [`crate::io::wire_table`]) row by row
/// ([`CsvWriter::write_values`]).
pub struct CsvWriter {
    csv: csv::Writer<Pending>,
    /// The file's path, for errors.
    path: PathBuf,
    /// One field's text, reused from field to field.
    field: String,
    budget: OutputBudget,
    rows: u64,
    /// Each column's scale so far: the largest magnitude it held, at least 1.
    scales: Vec<f64>,
    /// The bytes of the rows so far (the numbers need no quotes: their fields' lengths,
    /// the commas and the newlines).
    bytes: u64,
    /// Whether the run's table has the columns of a run at sea.
    at_sea: bool,
}

impl CsvWriter {
    /// Starts the CSV for `path` with its header, within the default budget.
    pub fn create(path: &Path) -> Result<CsvWriter, WriteError> {
        CsvWriter::with_budget(path, OutputBudget::default())
    }

    /// Starts the CSV for `path` with its header, within `budget`.
    pub fn with_budget(path: &Path, budget: OutputBudget) -> Result<CsvWriter, WriteError> {
        CsvWriter::with_header(path, &header(), budget)
    }

    /// Starts the CSV of a run at sea (`at_sea`) or not for `path`, within `budget`.
    pub fn for_run(path: &Path, budget: OutputBudget, at_sea: bool) -> Result<CsvWriter, WriteError> {
        let header: Vec<&str> = run_outputs(at_sea).map(|q| q.name.as_str()).collect();
        let mut writer = CsvWriter::with_header(path, &header, budget)?;
        writer.at_sea = at_sea;
        Ok(writer)
    }

    /// Starts a CSV for `path` with the columns `header`, within `budget`.
    pub fn with_header(path: &Path, header: &[impl AsRef<str>], budget: OutputBudget) -> Result<CsvWriter, WriteError> {
        let file = Pending::create(path)?;
        let bytes = header.iter().map(|h| h.as_ref().len() as u64 + 1).sum();
        let mut csv = csv::WriterBuilder::new().from_writer(file);
        let error = |e: csv::Error| WriteError { path: path.to_path_buf(), source: e.into() };
        csv.write_record(header.iter().map(AsRef::as_ref)).map_err(error)?;
        let scales = vec![1.0; header.len()];
        Ok(CsvWriter {
            csv,
            path: path.to_path_buf(),
            field: String::new(),
            budget,
            rows: 0,
            scales,
            bytes,
            at_sea: false,
        })
    }

    /// The error of this file for `source`.
    fn error(&self, source: std::io::Error) -> WriteError {
        WriteError { path: self.path.clone(), source }
    }

    /// Appends the row of `s`; an error once the row would exceed the budget.
    pub fn write(&mut self, s: &Sample) -> Result<(), WriteError> {
        self.write_values(s.t, run_outputs(self.at_sea).map(|q| q.value(s)))
    }

    /// Appends the row of `values` at time `t` \[s\] (one per column, the time included);
    /// an error once the row would exceed the budget.
    pub fn write_values(&mut self, t: f64, values: impl IntoIterator<Item = f64>) -> Result<(), WriteError> {
        self.rows += 1;
        for (column, v) in values.into_iter().enumerate() {
            let scale = &mut self.scales[column];
            *scale = scale.max(v.abs());
            self.field.clear();
            let _ = write!(self.field, "{}", Decimal::denoised(v, *scale));
            self.bytes += self.field.len() as u64 + 1;
            self.csv.write_field(&self.field).map_err(|e| self.error(e.into()))?;
        }
        if self.rows > self.budget.max_rows || self.bytes > self.budget.max_bytes {
            let spent = if self.rows > self.budget.max_rows {
                format!("{} rows (--max-rows)", self.budget.max_rows)
            } else {
                format!("{} MB (--max-output-mb)", self.budget.max_bytes as f64 / 1e6)
            };
            return Err(self.error(std::io::Error::other(format!(
                "the output budget of {spent} is spent at t = {} s; raise it, or record less often with \
                 --output-interval",
                crate::naming::number(t)
            ))));
        }
        self.csv.write_record(None::<&[u8]>).map_err(|e| self.error(e.into()))
    }

    /// The finished temporary, ready to publish.
    pub fn finish(self) -> Result<Pending, WriteError> {
        let path = self.path;
        let file = self.csv.into_inner().map_err(|e| WriteError { path, source: e.into_error() })?;
        file.finish()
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
