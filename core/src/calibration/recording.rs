//! A recording to calibrate against: a CSV of time and any subset of the output table's
//! columns ([`crate::io::outputs`]), read with the `csv` crate.
//!
//! The first column is the time, `time_s` (or `time_ms`), from the scenario's start,
//! strictly increasing. Every other column is an output's name as `knuckle simulate`
//! writes it (`theta2_rad`, `lower_motor_current_A`), or its stem with another unit that
//! [`UNITS`] converts to the output's SI unit (`theta2_deg`, `lower_motor_current_mA`,
//! `lower_motor_speed_counts_s`). `counts` are those of the motors' encoder, HEDS 5540
//! with 500 counts per turn (table 5.19), on the shaft whose angle or speed the column
//! names. Lines starting with `#` are comments; an empty cell is a missing value. A
//! column knuckle does not know is left out and named in the report (with the closest
//! known names); a recording with none it knows is refused.

use std::path::{Path, PathBuf};

use super::CalibrationError;
use crate::io::outputs::{run_outputs, unit_suffix, OutputQuantity};

/// The counts per turn of the motors' encoders, HEDS 5540 (table 5.19).
pub const ENCODER_COUNTS_PER_TURN: f64 = 500.0;

/// The units a recording's column may have besides the output's own: (the output's SI
/// unit, the column's unit suffix, the SI value of one of it).
pub const UNITS: [(&str, &str, f64); 15] = [
    ("rad", "deg", std::f64::consts::PI / 180.0),
    ("rad", "rev", std::f64::consts::TAU),
    ("rad", "counts", std::f64::consts::TAU / ENCODER_COUNTS_PER_TURN),
    ("rad/s", "deg_s", std::f64::consts::PI / 180.0),
    ("rad/s", "rpm", std::f64::consts::TAU / 60.0),
    ("rad/s", "counts_s", std::f64::consts::TAU / ENCODER_COUNTS_PER_TURN),
    ("rad/s^2", "deg_s2", std::f64::consts::PI / 180.0),
    ("m", "mm", 1e-3),
    ("m", "cm", 1e-2),
    ("m/s", "mm_s", 1e-3),
    ("A", "mA", 1e-3),
    ("V", "mV", 1e-3),
    ("N", "kN", 1e3),
    ("N m", "kNm", 1e3),
    ("s", "ms", 1e-3),
];

/// One recorded column, in the output's SI unit.
#[derive(Debug, Clone)]
pub struct RecordedColumn {
    /// The output's name (`theta2_rad`).
    pub name: String,
    /// The header as the recording gives it (`theta2_deg`).
    pub header: String,
    /// The SI value of one of the header's unit.
    pub factor: f64,
    /// The values \[SI\], one per time; NaN where the cell is empty.
    pub values: Vec<f64>,
    /// Its place in the output table of the run ([`run_outputs`]).
    pub(crate) quantity: &'static OutputQuantity,
}

/// A recording read from a CSV.
#[derive(Debug, Clone)]
pub struct Recording {
    /// Where it was read from.
    pub path: PathBuf,
    /// The sample times \[s\].
    pub times: Vec<f64>,
    /// The columns knuckle knows.
    pub columns: Vec<RecordedColumn>,
    /// The headers left out, each with why.
    pub ignored: Vec<String>,
}

/// The recordings of `examples/calibration/`, built in by name (as the scenarios are):
/// `--recording lab-test-1` reads the file's copy compiled into the program.
pub const BUILT_IN: [(&str, &str); 2] = [
    ("lab-test-1", include_str!("../../../examples/calibration/lab-test-1.csv")),
    ("lab-test-3", include_str!("../../../examples/calibration/lab-test-3.csv")),
];

impl Recording {
    /// The built-in recording `name` ([`BUILT_IN`]), if there is one.
    pub fn built_in(name: &str, at_sea: bool) -> Option<Result<Recording, CalibrationError>> {
        let (_, text) = BUILT_IN.iter().find(|(n, _)| *n == name)?;
        let path = PathBuf::from(format!("examples/calibration/{name}.csv"));
        Some(Recording::parse(text.as_bytes(), &path, at_sea))
    }

    /// Reads `path`, with the output table of a run at sea (`at_sea`) or not.
    pub fn read(path: &Path, at_sea: bool) -> Result<Recording, CalibrationError> {
        let file = std::fs::File::open(path).map_err(|e| CalibrationError::Recording {
            path: path.to_path_buf(),
            line: 0,
            message: format!("cannot read it: {e}"),
        })?;
        Recording::parse(file, path, at_sea)
    }

    /// Parses the CSV from `input`, named `path` in errors.
    fn parse(input: impl std::io::Read, path: &Path, at_sea: bool) -> Result<Recording, CalibrationError> {
        let bad = |line: u64, message: String| CalibrationError::Recording { path: path.to_path_buf(), line, message };
        let mut reader = csv::ReaderBuilder::new().comment(Some(b'#')).trim(csv::Trim::All).from_reader(input);
        let headers = reader.headers().map_err(|e| bad(1, e.to_string()))?.clone();
        let header_line = headers.position().map_or(1, |p| p.line()).max(1);
        let time_factor = match headers.get(0) {
            Some("time_s") => 1.0,
            Some("time_ms") => 1e-3,
            other => {
                return Err(bad(
                    header_line,
                    format!("the first column is `{}`; it must be the time, time_s or time_ms", other.unwrap_or("")),
                ))
            }
        };
        let mut columns: Vec<(usize, RecordedColumn)> = Vec::new();
        let mut ignored = Vec::new();
        for (i, header) in headers.iter().enumerate().skip(1) {
            match known_column(header, at_sea) {
                Ok(Some((quantity, factor))) => {
                    if columns.iter().any(|(_, c)| c.name == quantity.name) {
                        return Err(bad(
                            header_line,
                            format!("column `{header}`: {} is recorded twice", quantity.name),
                        ));
                    }
                    columns.push((
                        i,
                        RecordedColumn {
                            name: quantity.name.clone(),
                            header: header.to_string(),
                            factor,
                            values: Vec::new(),
                            quantity,
                        },
                    ));
                }
                Ok(None) => {
                    let close = crate::naming::closest(header, run_outputs(at_sea).map(|q| q.name.as_str()));
                    ignored.push(format!("{header} (not an output{})", crate::naming::did_you_mean(&close)));
                }
                Err(message) => return Err(bad(header_line, format!("column `{header}`: {message}"))),
            }
        }
        if columns.is_empty() {
            return Err(bad(
                header_line,
                format!(
                    "no column knuckle knows ({}); name the output table's columns (`knuckle simulate --help`), \
                     for example theta2_rad or lower_motor_current_A",
                    if ignored.is_empty() { "only a time".to_string() } else { ignored.join(", ") }
                ),
            ));
        }
        let mut times: Vec<f64> = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| bad(e.position().map_or(0, |p| p.line()), e.to_string()))?;
            let line = record.position().map_or(0, |p| p.line());
            let cell = |i: usize| -> Result<f64, CalibrationError> {
                let text = record.get(i).unwrap_or("");
                if text.is_empty() && i > 0 {
                    return Ok(f64::NAN);
                }
                text.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(line, format!("`{text}` in column `{}` is not a finite number", &headers[i])))
            };
            let t = cell(0)? * time_factor;
            if t < 0.0 {
                return Err(bad(line, format!("time {t} s is before the scenario's start")));
            }
            if let Some(&previous) = times.last() {
                if t <= previous {
                    return Err(bad(line, format!("time {t} s does not increase (the row before has {previous} s)")));
                }
            }
            times.push(t);
            for (i, c) in &mut columns {
                c.values.push(cell(*i)? * c.factor);
            }
        }
        if times.len() < 2 {
            return Err(bad(header_line, format!("{} rows: a recording needs at least two", times.len())));
        }
        Ok(Recording {
            path: path.to_path_buf(),
            times,
            columns: columns.into_iter().map(|(_, c)| c).collect(),
            ignored,
        })
    }

    /// The column of output `name`, if recorded.
    pub fn column(&self, name: &str) -> Option<&RecordedColumn> {
        self.columns.iter().find(|c| c.name == name)
    }
}

/// The output a header names and the SI value of one of its unit; `None` if it names
/// no output; an error if it names one in a unit knuckle cannot convert.
fn known_column(header: &str, at_sea: bool) -> Result<Option<(&'static OutputQuantity, f64)>, String> {
    if let Some(q) = run_outputs(at_sea).find(|q| q.name == header) {
        return Ok(Some((q, 1.0)));
    }
    // The output whose stem the header starts with, the longest stem first.
    let mut best: Option<(&'static OutputQuantity, &str)> = None;
    for q in run_outputs(at_sea) {
        let stem = q.name.strip_suffix(&format!("_{}", unit_suffix(q.unit))).unwrap_or(&q.name);
        if let Some(unit) = header.strip_prefix(stem).and_then(|r| r.strip_prefix('_')) {
            if best.is_none_or(|(b, _)| stem.len() > b.name.len() - unit_suffix(b.unit).len() - 1) {
                best = Some((q, unit));
            }
        }
    }
    let Some((q, unit)) = best else { return Ok(None) };
    if let Some((_, _, factor)) = UNITS.iter().find(|(si, suffix, _)| *si == q.unit && *suffix == unit) {
        return Ok(Some((q, *factor)));
    }
    let known: Vec<String> = std::iter::once(unit_suffix(q.unit))
        .chain(UNITS.iter().filter(|(si, _, _)| *si == q.unit).map(|(_, s, _)| s.to_string()))
        .collect();
    Err(format!(
        "knuckle cannot convert `{unit}` to {}'s unit {}; the units it reads for it: {}",
        q.name,
        q.unit,
        known.join(", ")
    ))
}
