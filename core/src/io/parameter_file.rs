//! Parameter files: the `--set`-compatible TOML that `knuckle calibrate` writes and
//! `knuckle simulate --params`, `sweep --params` and `calibrate --params` read. A
//! `[parameters]` table of `NAME = value` in SI units (the names of `knuckle
//! parameters`), as a scenario file's, and an optional
//! `[calibration]` table saying where the values came from (`recording`, `scenario`,
//! `converged`); nothing else.
//!
//! ```toml
//! [calibration]
//! recording = "examples/calibration/lab-test-1.csv"
//! scenario = "lab-test-1"
//! converged = true
//!
//! [parameters]
//! TS_mu_s = 0.002995  # standard error 1.1e-5
//! TS_mu_c = 0.002991  # standard error 1.4e-5
//! ```

use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

/// A parameter file read.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterFile {
    /// The values, in the file's order.
    pub values: Vec<(String, f64)>,
    /// Each value's line in the file, as `values`.
    pub lines: Vec<usize>,
    /// `[calibration] converged`, if the file says.
    pub converged: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    parameters: Option<std::collections::BTreeMap<String, Spanned<toml::Value>>>,
    calibration: Option<Calibration>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Calibration {
    #[allow(dead_code)]
    recording: Option<String>,
    #[allow(dead_code)]
    scenario: Option<String>,
    converged: Option<bool>,
}

/// Why a parameter file cannot be used: `path:line: message`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}:{line}: {message}")]
pub struct ParameterFileError {
    /// The file.
    pub path: String,
    /// Its line (1 for the file as a whole).
    pub line: usize,
    /// Why.
    pub message: String,
}

/// Reads the parameter file at `path`: every name a parameter and every value a number
/// inside its range.
pub fn read(path: &Path) -> Result<ParameterFile, ParameterFileError> {
    let shown = path.display().to_string();
    let fail = |line: usize, message: String| ParameterFileError { path: shown.clone(), line, message };
    let text = std::fs::read_to_string(path).map_err(|e| fail(1, format!("cannot read it: {e}")))?;
    let lines = crate::naming::line_of;
    let file: File = toml::from_str(&text).map_err(|e| {
        let line = e.span().map_or(1, |s| lines(&text, s.start));
        fail(line, e.message().to_string())
    })?;
    let Some(table) = file.parameters else {
        return Err(fail(1, "no [parameters] table".into()));
    };
    let (mut values, mut value_lines) = (Vec::new(), Vec::new());
    // In the file's order.
    let mut entries: Vec<_> = table.iter().collect();
    entries.sort_by_key(|(_, v)| v.span().start);
    for (name, value) in entries {
        let line = lines(&text, value.span().start);
        let Some(range) = crate::sim::parameters::parameter_range(name) else {
            let close = crate::naming::closest(name, crate::sim::crane::parameter_names());
            return Err(fail(line, format!("unknown parameter `{name}`{}", crate::naming::did_you_mean(&close))));
        };
        let v = match value.get_ref() {
            toml::Value::Float(v) => *v,
            toml::Value::Integer(v) => *v as f64,
            other => return Err(fail(line, format!("{name} = {other}: a parameter's value is a number"))),
        };
        if !(v.is_finite() && v >= range[0] && v <= range[1]) {
            return Err(fail(
                line,
                format!(
                    "{name} = {}: outside its range {}",
                    crate::naming::number(v),
                    crate::kinematics::range_text(range)
                ),
            ));
        }
        values.push((name.clone(), v));
        value_lines.push(line);
    }
    Ok(ParameterFile { values, lines: value_lines, converged: file.calibration.and_then(|c| c.converged) })
}

/// A parameter file's text: `values` (name, value, standard error), with `header` as
/// comment lines and the `[calibration]` table of `recording`, `scenario` and
/// `converged`.
pub fn write(
    header: &[String],
    recording: &str,
    scenario: &str,
    converged: bool,
    values: &[(String, f64, f64)],
) -> String {
    let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut text: String = header.iter().map(|h| format!("# {h}\n")).collect();
    text.push_str(&format!(
        "\n[calibration]\nrecording = {}\nscenario = {}\nconverged = {converged}\n\n[parameters]\n",
        quoted(recording),
        quoted(scenario)
    ));
    for (name, value, error) in values {
        // The shortest text that reads back as the same f64.
        let v = if value.fract() == 0.0 && value.abs() < 1e15 { format!("{value:.1}") } else { format!("{value:e}") };
        text.push_str(&format!("{name} = {v}  # standard error {}\n", crate::naming::number(*error)));
    }
    text
}
