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

use std::path::Path;
use std::sync::Arc;

use crate::scenario::signal::Signal;

/// The three joystick channels of the lab program.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// The lower actuator, `SpeedInA1`.
    A1,
    /// The upper actuator, `SpeedInA2`.
    A2,
    /// The base rotation, `SpeedInB1`.
    B1,
}

/// Full scale of the analogue speed output \[counts\].
pub const FULL_SCALE: f64 = 32767.0;

impl Channel {
    /// The normalized speed set-point \[1\] for raw `counts`, appendix F.2.
    pub fn set_point(self, counts: f64) -> f64 {
        let counts = if self == Channel::A2 { counts + 20.0 } else { counts };
        let corrected = if !(15400.0..=19000.0).contains(&counts) { counts * 2.0 - 34405.0 } else { 0.0 };
        let out = if self == Channel::B1 { corrected } else { -corrected };
        (out / FULL_SCALE).clamp(-1.0, 1.0)
    }

    /// The program's stop output for raw `counts` with the actuator's stop inputs
    /// (appendix F.2); always `false` for B1.
    pub fn stopped(self, counts: f64, at_lower_stop: bool, at_upper_stop: bool) -> bool {
        self != Channel::B1 && ((at_lower_stop && counts > 16400.0) || (at_upper_stop && counts < 18000.0))
    }
}

/// A recorded joystick session: raw counts of A1, A2, B1 over time.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Counts of each channel as a held signal.
    pub channels: [Signal; 3],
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

/// Reads a recording: a CSV with the header `time_s,A1_counts,A2_counts,B1_counts` and
/// one row per controller cycle, times strictly increasing, counts in [0, 65535].
pub fn read_recording(path: &Path) -> Result<Recording, RecordingError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| RecordingError::Io { path: name.clone(), source })?;
    // A byte-order mark (spreadsheets write one) is not part of the header.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text).to_string();
    parse_recording(&text, &name)
}

/// Parses a recording from `text`; `name` is used in errors.
pub fn parse_recording(text: &str, name: &str) -> Result<Recording, RecordingError> {
    let err = |line: usize, message: String| RecordingError::Format { path: name.into(), line, message };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| err(1, "empty file".into()))?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    if columns != RECORDING_COLUMNS {
        return Err(err(1, format!("header must be `{}`, found `{header}`", RECORDING_COLUMNS.join(","))));
    }
    let mut rows: [Vec<(f64, f64)>; 3] = Default::default();
    let mut last = f64::NEG_INFINITY;
    for (i, l) in lines {
        let values: Result<Vec<f64>, _> = l.split(',').map(|v| v.trim().parse::<f64>()).collect();
        let values = values.map_err(|_| err(i + 1, format!("`{l}` is not four numbers")))?;
        if values.len() != 4 {
            return Err(err(i + 1, format!("expected 4 values, found {}", values.len())));
        }
        let t = values[0];
        if !(t.is_finite() && t > last) {
            return Err(err(i + 1, format!("time {t} s does not increase")));
        }
        last = t;
        for c in 0..3 {
            let v = values[c + 1];
            if !(0.0..=65535.0).contains(&v) {
                return Err(err(i + 1, format!("{} = {v} is outside 0-65535 counts", RECORDING_COLUMNS[c + 1])));
            }
            rows[c].push((t, v));
        }
    }
    if rows[0].is_empty() {
        return Err(err(2, "no samples".into()));
    }
    let [a, b, c] = rows;
    Ok(Recording { channels: [a, b, c].map(|r| Signal::Samples(Arc::from(r))), end: last })
}
