//! The lab controller program of appendix F as an operator-input mode: raw joystick
//! counts of the analogue inputs (`SpeedInA1`, `SpeedInA2`, `SpeedInB1`) through the
//! program's dead zone and scaling to speed set-points, with its stop logic, so a
//! recorded joystick session (a CSV of counts over time) can drive the model.
//!
//! Appendix F (F.2): outside the dead zone 15400-19000 counts, `Corr = 2·counts − 34405`
//! (A2 first gets +20 counts); `SpeedOutA1 = −Corr_A1`, `SpeedOutA2 = −Corr_A2`,
//! `SpeedOutB1 = Corr_B1`. The analogue output is ±10 V for ±32767 (a 16-bit output
//! module, the full scale of the ESCON's ±10 V speed input), so the normalized
//! set-point is `SpeedOut / 32767`, clamped to [−1, 1]. The stop logic: actuator A1 is
//! stopped (set-point 0) at its lower stop while `SpeedInA1 > 16400`, and at its upper
//! stop while `SpeedInA1 < 18000`; the same for A2.
//!
//! The fourth channel, the winch (`B2` here, the second axis of joystick 2), was not
//! wired in the lab (L2502: "as the winch is not completed yet"), so the program has no
//! code for it. knuckle gives it the base's treatment, `SpeedOutB2 = Corr_B2` (counts
//! above the dead zone pay out), and no stop logic: the winch's own set-point
//! correction keeps the wire out and the reel from emptying.

use std::path::Path;
use std::sync::Arc;

use crate::scenario::signal::Signal;

/// The joystick channels of the lab program, and the winch's fourth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// The lower actuator, `SpeedInA1`.
    A1,
    /// The upper actuator, `SpeedInA2`.
    A2,
    /// The base rotation, `SpeedInB1`.
    B1,
    /// The winch, the fourth channel (not wired in the lab; see the module documentation).
    B2,
}

/// Full scale of the analogue speed output \[counts\].
pub const FULL_SCALE: f64 = 32767.0;

impl Channel {
    /// The normalized speed set-point \[1\] for raw `counts`, appendix F.2.
    pub fn set_point(self, counts: f64) -> f64 {
        let counts = if self == Channel::A2 { counts + 20.0 } else { counts };
        let corrected = if !(15400.0..=19000.0).contains(&counts) { counts * 2.0 - 34405.0 } else { 0.0 };
        let out = if matches!(self, Channel::B1 | Channel::B2) { corrected } else { -corrected };
        (out / FULL_SCALE).clamp(-1.0, 1.0)
    }

    /// The program's stop output for raw `counts` with the actuator's stop inputs
    /// (appendix F.2); always `false` for B1 and B2.
    pub fn stopped(self, counts: f64, at_lower_stop: bool, at_upper_stop: bool) -> bool {
        matches!(self, Channel::A1 | Channel::A2)
            && ((at_lower_stop && counts > 16400.0) || (at_upper_stop && counts < 18000.0))
    }
}

/// A recorded joystick session: raw counts of A1, A2, B1 (and B2, the winch) over time.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Counts of A1, A2, B1 as held signals.
    pub channels: [Signal; 3],
    /// Counts of the winch's channel B2, if the recording has its column.
    pub winch: Option<Signal>,
    /// Time of the last sample \[s\].
    pub end: f64,
}

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A malformed line.
    #[error("{path}:{line}: {message}")]
    Format {
        /// The file.
        path: String,
        /// Line number (1-based).
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// The columns a recording must have, in this order.
pub const RECORDING_COLUMNS: [&str; 4] = ["time_s", "A1_counts", "A2_counts", "B1_counts"];

/// The optional last column: the winch's channel B2.
pub const WINCH_COLUMN: &str = "B2_counts";

/// Reads a recording: a CSV with the header `time_s,A1_counts,A2_counts,B1_counts`
/// (and `,B2_counts` for the winch) and one row per controller cycle, times strictly
/// increasing, counts in [0, 65535].
pub fn read_recording(path: &Path) -> Result<Recording, RecordingError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| RecordingError::Io { path: name.clone(), source })?;
    // A byte-order mark (spreadsheets write one) is not part of the header.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text).to_string();
    parse_recording(&text, &name)
}

/// Parses a recording from `text` (the csv crate: fields trimmed, blank lines
/// skipped); `name` is used in errors, with the line of the row at fault.
pub fn parse_recording(text: &str, name: &str) -> Result<Recording, RecordingError> {
    let err = |line: usize, message: String| RecordingError::Format { path: name.into(), line, message };
    // The line of a record from its byte offset, past the blank lines the csv crate
    // skipped before it (its own line count does not count them).
    let line_of = |p: Option<&csv::Position>| {
        p.map_or(1, |p| {
            let start = (p.byte() as usize).min(text.len());
            let skipped = text[start..].len() - text[start..].trim_start_matches(['\r', '\n']).len();
            crate::naming::line_of(text, start + skipped)
        })
    };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).flexible(true).from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| err(line_of(e.position()), e.to_string()))?.clone();
    let columns: Vec<&str> = header.iter().collect();
    if columns.is_empty() || columns == [""] {
        return Err(err(1, "empty file".into()));
    }
    let with_winch = columns.len() == 5 && columns[4] == WINCH_COLUMN;
    if columns[..columns.len().min(4)] != RECORDING_COLUMNS || !(columns.len() == 4 || with_winch) {
        return Err(err(
            1,
            format!(
                "header must be `{}` (and `,{WINCH_COLUMN}` for the winch), found `{}`",
                RECORDING_COLUMNS.join(","),
                columns.join(",")
            ),
        ));
    }
    let width = columns.len();
    let mut rows: [Vec<(f64, f64)>; 4] = Default::default();
    let mut last = f64::NEG_INFINITY;
    for record in reader.records() {
        let record = record.map_err(|e| err(line_of(e.position()), e.to_string()))?;
        let line = line_of(record.position());
        let values: Result<Vec<f64>, _> = record.iter().map(str::parse::<f64>).collect();
        let values = values.map_err(|_| {
            err(line, format!("`{}` is not {width} numbers", record.iter().collect::<Vec<_>>().join(",")))
        })?;
        if values.len() != width {
            return Err(err(line, format!("expected {width} values, found {}", values.len())));
        }
        let t = values[0];
        if !(t.is_finite() && t > last) {
            return Err(err(line, format!("time {t} s does not increase")));
        }
        last = t;
        for c in 0..width - 1 {
            let v = values[c + 1];
            if !(0.0..=65535.0).contains(&v) {
                return Err(err(line, format!("{} = {v} is outside 0-65535 counts", columns[c + 1])));
            }
            rows[c].push((t, v));
        }
    }
    if rows[0].is_empty() {
        return Err(err(2, "no samples".into()));
    }
    let [a, b, c, w] = rows;
    Ok(Recording {
        channels: [a, b, c].map(|r| Signal::Samples(Arc::from(r))),
        winch: with_winch.then(|| Signal::Samples(Arc::from(w))),
        end: last,
    })
}
