//! `knuckle compare`: runs of `simulate` overlaid in one figure, with their summary
//! figures side by side ([`crate::io::compare`]), written as NAME.csv (the table),
//! NAME.svg or .png and NAME.json (what was compared), published together.

use std::path::{Path, PathBuf};

use super::{output_directory, CliError};
use crate::io::compare::{choose_columns, distinct_labels, figure, read_run, table_csv, table_text, ComparedRun};
use crate::io::figure::Format;

/// Arguments of `knuckle compare`.
#[derive(clap::Args, Debug, Clone)]
pub struct CompareArgs {
    /// Two or more CSVs of `knuckle simulate`, each with its manifest NAME.json beside it.
    #[arg(required = true, num_args = 2.., value_name = "RUN.csv")]
    pub runs: Vec<PathBuf>,
    /// The columns to overlay, comma-separated (default: the joint angles, the tip's
    /// height and reach, the actuator forces, the lower and slew currents, and on the wire
    /// the load's height and the tension, those the runs share).
    #[arg(long, value_delimiter = ',', value_name = "COLUMN,...")]
    pub columns: Vec<String>,
    /// Directory for the comparison's files (created if missing).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// The comparison's name, the stem of its files; default `compare-` and 8 hex digits
    /// of the compared CSVs' hashes.
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// The figure's format: svg, png (300 dpi) or both.
    #[arg(long, value_enum, default_value_t = Format::Svg)]
    pub format: Format,
    /// Print the comparison's manifest (JSON) to stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// What a comparison records in NAME.json: the runs compared (each CSV with its
/// SHA-256, its run name and overrides), the columns drawn and the files written.
#[derive(Debug, Clone, serde::Serialize)]
struct CompareManifest {
    knuckle: String,
    compared: Vec<ComparedFile>,
    columns: Vec<String>,
    outputs: Vec<crate::io::manifest::OutputFile>,
}

#[derive(Debug, Clone, serde::Serialize)]
struct ComparedFile {
    file: String,
    sha256: String,
    run: String,
    label: String,
    overrides: crate::io::manifest::Overrides,
}

/// Runs `knuckle compare`.
pub fn compare_command(args: &CompareArgs) -> Result<String, CliError> {
    let mut runs = args.runs.iter().map(|p| read_run(p)).collect::<Result<Vec<_>, _>>().map_err(compare_error)?;
    let command =
        format!("knuckle compare {}", args.runs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" "));
    let (text, report) =
        write_comparison(&mut runs, &args.columns, &args.out, args.name.as_deref(), args.format, &command)?;
    Ok(if args.json { text } else { report })
}

/// The error of a comparison.
fn compare_error(e: crate::io::compare::CompareError) -> CliError {
    CliError::BadArgument(e.to_string())
}

/// Compares `runs` into `out` (NAME.csv, the figure in `format`, NAME.json), published
/// together; returns the manifest's text and the terminal's report (the table and the
/// files written).
pub(crate) fn write_comparison(
    runs: &mut [ComparedRun],
    columns: &[String],
    out: &Path,
    name: Option<&str>,
    format: Format,
    command: &str,
) -> Result<(String, String), CliError> {
    use crate::io::atomic::{check_target, publish, Pending};
    distinct_labels(runs);
    let columns = choose_columns(runs, columns).map_err(compare_error)?;
    let name = super::files_name(name, || {
        let hashes: String = runs.iter().map(|r| r.sha256.as_str()).collect();
        format!("compare-{}", &crate::io::sha256_hex(hashes.as_bytes())[..8])
    })?;
    let table_path = out.join(format!("{name}.csv"));
    let figure_paths = format.paths(out, &name);
    let json_path = out.join(format!("{name}.json"));
    let ours: Vec<&PathBuf> = std::iter::once(&table_path).chain(&figure_paths).chain([&json_path]).collect();
    for r in runs.iter() {
        let canonical = |p: &Path| std::fs::canonicalize(p).ok();
        if ours.iter().any(|p| canonical(p).is_some_and(|p| Some(p) == canonical(&r.csv))) {
            return Err(CliError::BadArgument(format!(
                "{}: the comparison would overwrite this input; give another --name or --out",
                r.csv.display()
            )));
        }
    }
    let created = output_directory(out)?;
    let result = (|| -> Result<(String, String), CliError> {
        let write = |e: crate::io::atomic::WriteError| CliError::Sweep(e.to_string());
        for p in &ours {
            check_target(p).map_err(write)?;
        }
        let mut files = vec![Pending::with_text(&table_path, &table_csv(runs)).map_err(write)?];
        files.extend(crate::io::figure::figure_files(&figure(runs, &columns, command), &figure_paths).map_err(write)?);
        let outputs = files.iter().map(Pending::output_file).collect::<Result<Vec<_>, _>>().map_err(write)?;
        let manifest = CompareManifest {
            knuckle: env!("CARGO_PKG_VERSION").into(),
            compared: runs
                .iter()
                .map(|r| ComparedFile {
                    file: r.csv.display().to_string(),
                    sha256: r.sha256.clone(),
                    run: r.manifest.run.clone(),
                    label: r.label.clone(),
                    overrides: r.manifest.overrides.clone(),
                })
                .collect(),
            columns: columns.clone(),
            outputs,
        };
        let text = serde_json::to_string_pretty(&manifest).expect("a manifest is JSON") + "\n";
        files.push(Pending::with_text(&json_path, &text).map_err(write)?);
        publish(files).map_err(write)?;
        let written: Vec<String> = ours.iter().map(|p| p.display().to_string()).collect();
        let report = format!("{}wrote {}\n", table_text(runs), crate::naming::and_list(&written));
        Ok((text, report))
    })();
    if result.is_err() && created {
        let _ = std::fs::remove_dir(out);
    }
    result
}
