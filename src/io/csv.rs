//! The CSV of a run: the header and every row from the output table
//! ([`crate::io::outputs`]), values in Rust's shortest round-trip exponent form.

use std::path::Path;

use crate::io::atomic::{write_atomically, WriteError};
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

/// Writes the run as CSV to `path`, atomically.
pub fn write_csv(run: &Run, path: &Path) -> Result<(), WriteError> {
    write_atomically(path, |w| {
        writeln!(w, "{}", header().join(","))?;
        let mut line = String::new();
        for s in &run.samples {
            line.clear();
            for (i, q) in outputs().iter().enumerate() {
                if i > 0 {
                    line.push(',');
                }
                line.push_str(&format!("{:e}", q.value(s)));
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    })
}
