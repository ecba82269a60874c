//! Runs compared side by side (`knuckle compare`, `simulate --set NAME=A,B,...`): each
//! run's CSV read back with the manifest beside it (the manifest must list the CSV with
//! its SHA-256, so a CSV changed after its run is refused), each labelled by its
//! overrides; the chosen columns overlaid in a figure, a panel per column and a curve per
//! run, and the manifests' summary figures in a table side by side with each run's
//! difference from the first.

use std::path::{Path, PathBuf};

use crate::io::figure::decimate::MinMax;
use crate::io::figure::{Figure, Panel, Series, Style, PALETTE};
use crate::io::manifest::RunManifest;

/// Why runs cannot be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A file could not be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The CSV has no manifest beside it, or one that is not a run's.
    #[error("{path}: {why} (a CSV of `knuckle simulate` has its manifest NAME.json beside it)")]
    Manifest {
        /// The manifest's path.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// The manifest does not list this CSV as it is.
    #[error("{csv}: does not match its manifest {manifest}: {why}")]
    Mismatch {
        /// The CSV.
        csv: PathBuf,
        /// The manifest.
        manifest: PathBuf,
        /// What differs.
        why: String,
    },
    /// A CSV that cannot be read as a run's.
    #[error("{path}, line {line}: {why}")]
    Csv {
        /// The CSV.
        path: PathBuf,
        /// The 1-based line.
        line: u64,
        /// What is wrong.
        why: String,
    },
    /// The runs share no column to overlay, or a column asked for is not in all.
    #[error("{0}")]
    Columns(String),
}

/// A CSV read back: its header and its numeric columns in header order.
pub type Table = (Vec<String>, Vec<Vec<f64>>);

/// One run read back.
#[derive(Debug, Clone)]
pub struct ComparedRun {
    /// Its CSV.
    pub csv: PathBuf,
    /// Its manifest.
    pub manifest: RunManifest,
    /// Its legend: the overrides (or the run's name where it has none).
    pub label: String,
    /// The CSV's header.
    pub header: Vec<String>,
    /// The CSV's columns, in header order.
    pub columns: Vec<Vec<f64>>,
    /// The CSV's SHA-256.
    pub sha256: String,
}

impl ComparedRun {
    /// The column `name`, if the run has it.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.header.iter().position(|h| h == name).map(|i| self.columns[i].as_slice())
    }
}

/// Reads the run of `csv` and its manifest (`csv` with `.json`), checking that the
/// manifest lists the CSV with its size and SHA-256.
pub fn read_run(csv: &Path) -> Result<ComparedRun, CompareError> {
    let read = |path: &Path| std::fs::read(path).map_err(|source| CompareError::Read { path: path.into(), source });
    if csv.to_string_lossy().ends_with(".wire.csv") {
        return Err(CompareError::Csv {
            path: csv.into(),
            line: 1,
            why: "a run's wire table, not its CSV: give the run's NAME.csv (the wire table is read beside it)".into(),
        });
    }
    let bytes = read(csv)?;
    let manifest_path = csv.with_extension("json");
    let text = std::fs::read_to_string(&manifest_path).map_err(|e| CompareError::Manifest {
        path: manifest_path.clone(),
        why: if e.kind() == std::io::ErrorKind::NotFound { "no manifest".into() } else { e.to_string() },
    })?;
    let manifest: RunManifest = serde_json::from_str(&text).map_err(|e| CompareError::Manifest {
        path: manifest_path.clone(),
        why: format!("not a run's manifest: {e}"),
    })?;
    let sha256 = crate::io::sha256_hex(&bytes);
    check_listed(&manifest, &manifest_path, csv, &bytes, &sha256)?;
    let (header, columns) = parse_csv(csv, &bytes)?;
    let label = if manifest.overrides.is_empty() { manifest.run.clone() } else { manifest.overrides.text() };
    Ok(ComparedRun { csv: csv.into(), manifest, label, header, columns, sha256 })
}

/// Checks that `manifest` (at `manifest_path`) lists `path` with the size of `bytes` and
/// their SHA-256 `sha256`.
fn check_listed(
    manifest: &RunManifest,
    manifest_path: &Path,
    path: &Path,
    bytes: &[u8],
    sha256: &str,
) -> Result<(), CompareError> {
    let file = path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default();
    let mismatch = |why: String| CompareError::Mismatch { csv: path.into(), manifest: manifest_path.into(), why };
    let listed =
        manifest.outputs.iter().find(|o| o.file == file).ok_or_else(|| mismatch(format!("it lists no {file}")))?;
    if listed.sha256 != sha256 || listed.bytes != bytes.len() as u64 {
        return Err(mismatch(format!(
            "the file has {} bytes and SHA-256 {}, the manifest lists {} bytes and {}",
            bytes.len(),
            &sha256[..12],
            listed.bytes,
            &listed.sha256[..listed.sha256.len().min(12)]
        )));
    }
    Ok(())
}

/// Another table of `run` at `path` beside its CSV (the wire's,
/// [`crate::io::wire_table`]): `None` if the manifest does not list it; else read, checked
/// against the manifest's size and SHA-256 like the CSV, and parsed (header and columns).
pub fn read_listed_table(run: &ComparedRun, path: &Path) -> Result<Option<Table>, CompareError> {
    let file = path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default();
    if !run.manifest.outputs.iter().any(|o| o.file == file) {
        return Ok(None);
    }
    let bytes = std::fs::read(path).map_err(|source| CompareError::Read { path: path.into(), source })?;
    let sha256 = crate::io::sha256_hex(&bytes);
    check_listed(&run.manifest, &run.csv.with_extension("json"), path, &bytes, &sha256)?;
    parse_csv(path, &bytes).map(Some)
}

/// The header and the numeric columns of a run's CSV.
fn parse_csv(path: &Path, bytes: &[u8]) -> Result<Table, CompareError> {
    let mut reader = csv::ReaderBuilder::new().from_reader(bytes);
    let failed = |line: u64, why: String| CompareError::Csv { path: path.into(), line, why };
    let header: Vec<String> =
        reader.headers().map_err(|e| failed(1, e.to_string()))?.iter().map(str::to_string).collect();
    if header.first().map(String::as_str) != Some("time_s") {
        return Err(failed(1, "the first column is not time_s: not a run's CSV".into()));
    }
    let mut columns = vec![Vec::new(); header.len()];
    for (i, record) in reader.records().enumerate() {
        let line = i as u64 + 2;
        let record = record.map_err(|e| failed(line, e.to_string()))?;
        for (k, field) in record.iter().enumerate() {
            let v: f64 =
                field.parse().map_err(|_| failed(line, format!("`{field}` in {} is not a number", header[k])))?;
            columns[k].push(v);
        }
    }
    Ok((header, columns))
}

/// Gives runs with equal labels their run names in front, so that every legend differs.
pub fn distinct_labels(runs: &mut [ComparedRun]) {
    let labels: Vec<String> = runs.iter().map(|r| r.label.clone()).collect();
    for r in runs.iter_mut() {
        if labels.iter().filter(|l| **l == r.label).count() > 1 && r.label != r.manifest.run {
            r.label = format!("{}: {}", r.manifest.run, r.label);
        }
    }
}

/// The columns a comparison draws by default, where every run has them and one of them
/// has a finite value.
const DEFAULT_COLUMNS: [&str; 11] = [
    "theta1_rad",
    "theta2_rad",
    "theta3_rad",
    "tip_y_m",
    "tip_z_m",
    "lower_actuator_force_N",
    "upper_actuator_force_N",
    "lower_motor_current_A",
    "slew_motor_current_A",
    "load_z_m",
    "wire_tension_N",
];

/// The columns to overlay: `requested` (each in every run), or the default ones the
/// runs share; an error where the runs share none.
pub fn choose_columns(runs: &[ComparedRun], requested: &[String]) -> Result<Vec<String>, CompareError> {
    let common: Vec<&String> =
        runs[0].header.iter().skip(1).filter(|h| runs.iter().all(|r| r.header.contains(h))).collect();
    if common.is_empty() {
        let files: Vec<String> = runs.iter().map(|r| r.csv.display().to_string()).collect();
        return Err(CompareError::Columns(format!(
            "{} share no column besides time_s: nothing to compare",
            crate::naming::and_list(&files)
        )));
    }
    if !requested.is_empty() {
        for name in requested {
            if let Some(r) = runs.iter().find(|r| !r.header.contains(name)) {
                let known: Vec<&str> = common.iter().map(|s| s.as_str()).collect();
                return Err(CompareError::Columns(format!(
                    "--columns {name}: not a column of {}{}",
                    r.csv.display(),
                    crate::naming::did_you_mean(&crate::naming::closest(name, known))
                )));
            }
        }
        return Ok(requested.to_vec());
    }
    let finite = |c: &str| runs.iter().any(|r| r.column(c).is_some_and(|v| v.iter().any(|x| x.is_finite())));
    let chosen: Vec<String> =
        DEFAULT_COLUMNS.iter().filter(|c| common.iter().any(|h| h == *c) && finite(c)).map(|c| c.to_string()).collect();
    if chosen.is_empty() {
        Ok(common.into_iter().filter(|c| finite(c)).take(8).cloned().collect())
    } else {
        Ok(chosen)
    }
}

/// A column's display: title (its description in the output table), axis label and the
/// factor from its SI unit ([`crate::io::outputs::display_label`]).
fn display(column: &str) -> (String, String, f64) {
    let title = crate::io::outputs::outputs()
        .iter()
        .find(|q| q.name == column)
        .map_or_else(|| column.to_string(), |q| q.description.clone());
    let (label, scale) = crate::io::outputs::display_label(column);
    (title, label, scale)
}

/// The figure overlaying `columns` of `runs`: a panel per column, a curve per run, each
/// min-max decimated in time.
pub fn figure(runs: &[ComparedRun], columns: &[String], command: &str) -> Figure {
    let end = runs.iter().filter_map(|r| r.columns[0].last().copied()).fold(0.0, f64::max);
    let width = if end > 0.0 { end / crate::io::figure::run::FIGURE_BINS as f64 } else { 1.0 };
    let panels = columns
        .iter()
        .map(|c| {
            let (title, y_label, scale) = display(c);
            let series = runs
                .iter()
                .enumerate()
                .map(|(k, r)| {
                    let mut d = MinMax::new(width);
                    if let Some(values) = r.column(c) {
                        for (&t, &v) in r.columns[0].iter().zip(values) {
                            d.add(t, [v * scale]);
                        }
                    }
                    let points = d.finish().into_iter().map(|(t, [v])| (t, v)).collect();
                    Series::new(r.label.clone(), points, Style::Line, PALETTE[k % PALETTE.len()])
                })
                .collect();
            Panel::curves(title, "time [s]", &y_label, series)
        })
        .collect();
    let names: Vec<String> = runs.iter().map(|r| r.manifest.run.clone()).collect();
    Figure {
        title: format!("{} runs compared: {}", runs.len(), crate::naming::and_list(&names)),
        subtitle: vec![command.to_string()],
        panels,
    }
}

/// The summary figures every run has, in the first run's order: name, unit, and each
/// run's value.
pub fn shared_figures(runs: &[ComparedRun]) -> Vec<(String, String, Vec<f64>)> {
    runs[0]
        .manifest
        .summary
        .iter()
        .filter_map(|f| {
            let values: Option<Vec<f64>> =
                runs.iter().map(|r| r.manifest.summary.iter().find(|g| g.name == f.name).map(|g| g.value)).collect();
            values.map(|v| (f.name.clone(), f.unit.clone(), v))
        })
        .collect()
}

/// The table of the summary figures as CSV: `figure,unit`, each run's value, and each
/// later run's difference from the first (`LABEL - FIRST`).
pub fn table_csv(runs: &[ComparedRun]) -> String {
    let mut out = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["figure".to_string(), "unit".to_string()];
    header.extend(runs.iter().map(|r| r.label.clone()));
    header.extend(runs.iter().skip(1).map(|r| format!("{} - {}", r.label, runs[0].label)));
    let _ = out.write_record(&header);
    for (name, unit, values) in shared_figures(runs) {
        let mut row = vec![name, unit];
        row.extend(values.iter().map(|v| knuckle_naming::Decimal::new(*v).to_string()));
        row.extend(values.iter().skip(1).map(|v| knuckle_naming::Decimal::new(v - values[0]).to_string()));
        let _ = out.write_record(&row);
    }
    String::from_utf8(out.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// The table of the summary figures as text, for the terminal: the figures down, the
/// runs across, then the differences from the first.
pub fn table_text(runs: &[ComparedRun]) -> String {
    let shown = |v: f64| match v.abs() {
        0.0 => "0".to_string(),
        a if (1e-3..1e6).contains(&a) => format!("{v:.6}").trim_end_matches('0').trim_end_matches('.').to_string(),
        _ => format!("{v:.4e}"),
    };
    let mut rows = vec![{
        let mut h = vec!["figure [unit]".to_string()];
        h.extend(runs.iter().map(|r| r.label.clone()));
        h.extend(runs.iter().skip(1).map(|r| format!("Δ {}", r.label)));
        h
    }];
    for (name, unit, values) in shared_figures(runs) {
        let mut row = vec![format!("{name} [{unit}]")];
        row.extend(values.iter().map(|v| shown(*v)));
        row.extend(values.iter().skip(1).map(|v| shown(v - values[0])));
        rows.push(row);
    }
    let widths: Vec<usize> =
        (0..rows[0].len()).map(|k| rows.iter().map(|r| r[k].chars().count()).max().unwrap_or(0)).collect();
    let mut text = String::new();
    for row in rows {
        let cells: Vec<String> = row.iter().zip(&widths).map(|(c, w)| format!("{c:<w$}")).collect();
        text.push_str(cells.join("  ").trim_end());
        text.push('\n');
    }
    text
}
