//! `knuckle calibrate`: fits parameters to a recording ([`crate::calibration`]) and
//! writes the fitted parameter file (which `simulate --params` reads), the figure of
//! recorded against simulated before and after, and the result as JSON, published
//! together; a fit that does not converge within its budget writes them too, marked as
//! unconverged, and ends with status 1.

use super::{names_a_file, output_directory, parse_overrides, CliError, SolverArgs};
use crate::calibration::{calibrate, Calibration, CalibrationSetup, Recording};
use crate::io::figure::{Figure, Panel, Series, Style, PALETTE};

/// Arguments of `knuckle calibrate`.
#[derive(clap::Args, Debug, Clone)]
pub struct CalibrateArgs {
    /// The recording: a CSV of `time_s` and any of the output table's columns (`knuckle
    /// simulate --help`), in their units or in deg, counts (500 per turn, table 5.19),
    /// mm, mA, ... (docs/calibration.md); or `lab-test-1`, `lab-test-3`, the built-in
    /// recordings of examples/calibration/.
    #[arg(long, value_name = "CSV")]
    pub recording: std::path::PathBuf,
    /// The scenario that gives the inputs the crane saw: built in (`knuckle scenarios`)
    /// or a .toml file. The run lasts as long as the recording.
    #[arg(long, value_name = "SCENARIO")]
    pub scenario: String,
    /// The parameters to fit (`knuckle parameters`), comma-separated: TS_mu_s,TS_mu_c;
    /// `A=B` fits one value for both (TS_mu_s=TS_mu_c, as tables 6.2 and 6.3 set them).
    #[arg(long, value_name = "NAME[,NAME...]", value_delimiter = ',', required = true)]
    pub fit: Vec<String>,
    /// Weights of recorded columns, comma-separated COLUMN=W (default 1 each; a
    /// column's residuals are divided by its recorded standard deviation first).
    #[arg(long, value_name = "COLUMN=W[,...]", value_delimiter = ',')]
    pub weights: Vec<String>,
    /// A parameter file (as calibrate writes it) whose values are set first: the
    /// fitted ones start from them, the others are held.
    #[arg(long, value_name = "TOML")]
    pub params: Option<std::path::PathBuf>,
    /// Set and hold a parameter (SI units), as `simulate --set`; a fitted one starts there.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Arm configuration (long or short), replacing the scenario's.
    #[arg(long)]
    pub config: Option<String>,
    /// Starting points: the parameters as set, then points spread over a factor of two
    /// either side (for a fit that is not convex).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub starts: usize,
    /// The most runs the fit may take over all starts (the standard errors take two more
    /// per parameter); beyond it the fit ends unconverged with the best point so far.
    #[arg(long, default_value_t = 400, value_name = "RUNS")]
    pub max_runs: usize,
    /// Directory for the outputs (created if missing).
    #[arg(long, default_value = "out")]
    pub out: std::path::PathBuf,
    /// The stem of the files (NAME.toml, NAME.svg or .png, NAME.json); default the
    /// recording's stem followed by `-calibration`.
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// The figure's format: svg, png or both.
    #[arg(long, value_enum, default_value_t = crate::io::figure::Format::Svg)]
    pub format: crate::io::figure::Format,
    /// Print the result as JSON (as NAME.json holds it) instead of the report.
    #[arg(long)]
    pub json: bool,
    /// The adaptive solver of the runs.
    #[command(flatten)]
    pub solver: SolverArgs,
}

/// Runs `knuckle calibrate`.
pub fn calibrate_command(args: &CalibrateArgs) -> Result<String, CliError> {
    use crate::io::atomic;
    let clock = std::time::Instant::now();
    let from_file = names_a_file(&args.scenario, |n| crate::scenario::Scenario::built_in(n).is_some());
    let mut scenario = super::simulate::scenario_of(&args.scenario, from_file)?;
    scenario.solver = args.solver.over(scenario.solver)?;
    let mut fixed = match &args.params {
        Some(path) => super::read_parameter_file(path)?.values,
        None => Vec::new(),
    };
    fixed.extend(parse_overrides(&args.set)?);
    let weights = args
        .weights
        .iter()
        .map(|w| {
            let (name, value) = w
                .split_once('=')
                .ok_or_else(|| CliError::BadArgument(format!("--weights `{w}`: expected COLUMN=WEIGHT")))?;
            let v: f64 = value
                .trim()
                .parse()
                .map_err(|_| CliError::BadArgument(format!("--weights {name}: `{value}` is not a number")))?;
            Ok((name.trim().to_string(), v))
        })
        .collect::<Result<Vec<_>, CliError>>()?;
    if args.starts == 0 || args.max_runs == 0 {
        return Err(CliError::BadArgument("--starts and --max-runs are at least 1".into()));
    }
    let at_sea = scenario.sea.is_some();
    let given = args.recording.to_string_lossy();
    let recording = if names_a_file(&given, |n| Recording::built_in(n, at_sea).is_some()) {
        Recording::read(&args.recording, at_sea)
    } else {
        Recording::built_in(&given, at_sea).unwrap_or_else(|| Recording::read(&args.recording, at_sea))
    }
    .map_err(calibration_error)?;
    let setup = CalibrationSetup {
        scenario: scenario.clone(),
        configuration: args.config.clone(),
        fixed,
        fit: args.fit.iter().map(|s| s.trim().to_string()).collect(),
        weights,
        starts: args.starts,
        max_runs: args.max_runs,
    };
    let stem = args.recording.file_stem().map_or("recording".into(), |s| s.to_string_lossy().to_string());
    let name = super::files_name(args.name.as_deref(), || format!("{stem}-calibration"))?;
    let toml_path = args.out.join(format!("{name}.toml"));
    let json_path = args.out.join(format!("{name}.json"));
    let figure_paths = args.format.paths(&args.out, &name);
    let created = output_directory(&args.out)?;
    let checked_and_fitted = (|| {
        for p in figure_paths.iter().chain([&toml_path, &json_path]) {
            atomic::check_target(p).map_err(crate::scenario::run::RunError::from)?;
        }
        calibrate(&setup, &recording).map_err(calibration_error)
    })();
    let fit = match checked_and_fitted {
        Ok(fit) => fit,
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(&args.out);
            }
            return Err(e);
        }
    };
    let seconds = clock.elapsed().as_secs_f64();
    let recording_text = args.recording.display().to_string();
    let json = result_json(&fit, &recording_text, &args.scenario);
    let header = vec![
        format!("Parameters fitted by `knuckle calibrate` to {recording_text} with scenario {}.", args.scenario),
        format!("Use them with: knuckle simulate {} --params {}", args.scenario, toml_path.display()),
    ];
    let values: Vec<(String, f64, f64)> =
        fit.parameters.iter().flat_map(|p| p.names.iter().map(|n| (n.clone(), p.value, p.standard_error))).collect();
    let toml = crate::io::parameter_file::write(&header, &recording_text, &args.scenario, fit.converged, &values);
    let figure = figure(&fit, &recording, &recording_text, &args.scenario);
    let published = (|| -> Result<(), crate::io::atomic::WriteError> {
        let mut files = crate::io::figure::figure_files(&figure, &figure_paths)?;
        files.push(atomic::Pending::with_text(&toml_path, &toml)?);
        files.push(atomic::Pending::with_text(&json_path, &json)?);
        atomic::publish(files)
    })();
    if let Err(e) = published {
        if created {
            let _ = std::fs::remove_dir(&args.out);
        }
        return Err(crate::scenario::run::RunError::from(e).into());
    }
    let written: Vec<String> =
        figure_paths.iter().chain([&toml_path, &json_path]).map(|p| p.display().to_string()).collect();
    let report = if args.json { json } else { report(&fit, &recording, &args.scenario, seconds, &written, &toml_path) };
    if fit.converged {
        Ok(report)
    } else {
        Err(CliError::NotConverged { report })
    }
}

/// A calibration error as the command line reports it.
fn calibration_error(e: crate::calibration::CalibrationError) -> CliError {
    CliError::BadArgument(e.to_string())
}

/// The result as JSON: `parameters` (value, standard error, unit, start, range),
/// `correlation`, `residual_rms` per column (before, after), `converged`, and how the
/// fit went.
fn result_json(fit: &Calibration, recording: &str, scenario: &str) -> String {
    use serde_json::{json, Map, Value};
    let mut parameters = Map::new();
    let mut correlation = Map::new();
    for (i, p) in fit.parameters.iter().enumerate() {
        parameters.insert(
            p.name.clone(),
            json!({"value": p.value, "standard_error": p.standard_error, "unit": p.unit, "start": p.start, "range": p.range}),
        );
        let row: Map<String, Value> =
            fit.parameters.iter().enumerate().map(|(j, q)| (q.name.clone(), json!(fit.correlation[(i, j)]))).collect();
        correlation.insert(p.name.clone(), Value::Object(row));
    }
    let residual_rms: Map<String, Value> =
        fit.residual_rms.iter().map(|c| (c.name.clone(), json!({"before": c.before, "after": c.after}))).collect();
    let starts: Vec<Value> = fit
        .starts
        .iter()
        .map(|s| json!({"start": s.start, "end": s.end, "sum_of_squares": s.sum_of_squares, "termination": s.termination, "converged": s.converged}))
        .collect();
    let value = json!({
        "recording": recording,
        "scenario": scenario,
        "parameters": parameters,
        "correlation": correlation,
        "residual_rms": residual_rms,
        "converged": fit.converged,
        "termination": fit.termination,
        "warnings": fit.warnings,
        "runs": fit.runs,
        "starts": starts,
    });
    serde_json::to_string_pretty(&value).expect("a JSON value") + "\n"
}

/// `v` to `digits` significant digits, for a person (the files keep every digit).
fn significant(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return crate::naming::number(v);
    }
    let exponent = v.abs().log10().floor() as i32;
    if (-4..6).contains(&exponent) {
        let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.*e}", digits - 1)
    }
}

/// The report for a person.
fn report(
    fit: &Calibration,
    recording: &Recording,
    scenario: &str,
    seconds: f64,
    written: &[String],
    toml_path: &std::path::Path,
) -> String {
    let number = crate::naming::number;
    let mut out = format!(
        "read {}: {} rows of {}{}\n",
        recording.path.display(),
        recording.times.len(),
        recording.columns.iter().map(|c| c.header.as_str()).collect::<Vec<_>>().join(", "),
        if recording.ignored.is_empty() {
            String::new()
        } else {
            format!("; left out: {}", recording.ignored.join(", "))
        }
    );
    out.push_str(&format!(
        "calibrate {scenario}: {} start{}, {} runs in {:.2} s: {}\n",
        fit.starts.len(),
        if fit.starts.len() == 1 { "" } else { "s" },
        fit.runs,
        seconds,
        fit.termination
    ));
    let width = fit.parameters.iter().map(|p| p.name.len()).max().unwrap_or(0);
    for p in &fit.parameters {
        let unit = if p.unit == "1" { String::new() } else { format!(" {}", p.unit) };
        out.push_str(&format!(
            "  {:<width$} = {} ± {}{unit} (standard error; from {})\n",
            p.name,
            significant(p.value, 5),
            significant(p.standard_error, 2),
            number(p.start)
        ));
    }
    if fit.parameters.len() > 1 {
        out.push_str("correlation:\n");
        out.push_str(&format!("  {:<width$}", ""));
        for p in &fit.parameters {
            out.push_str(&format!(" {:>10}", p.name));
        }
        out.push('\n');
        for (i, p) in fit.parameters.iter().enumerate() {
            out.push_str(&format!("  {:<width$}", p.name));
            for j in 0..fit.parameters.len() {
                out.push_str(&format!(" {:>10.4}", fit.correlation[(i, j)]));
            }
            out.push('\n');
        }
    }
    let cw = fit.residual_rms.iter().map(|c| c.name.len()).max().unwrap_or(0).max(12);
    out.push_str(&format!("  {:<cw$} {:>12} {:>12}\n", "residual RMS", "before", "after"));
    for c in &fit.residual_rms {
        out.push_str(&format!("  {:<cw$} {:>12} {:>12}\n", c.name, significant(c.before, 4), significant(c.after, 4)));
    }
    for w in &fit.warnings {
        out.push_str(&format!("warning: {w}\n"));
    }
    out.push_str(&format!("wrote {}\n", crate::naming::and_list(written)));
    out.push_str(&format!("use it: knuckle simulate {scenario} --params {}\n", toml_path.display()));
    out
}

/// Recorded against simulated, before and after the fit: a panel per column.
fn figure(fit: &Calibration, recording: &Recording, recording_text: &str, scenario: &str) -> Figure {
    let panels = recording
        .columns
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let (label, factor) = crate::io::outputs::display_label(&c.name);
            let points = |values: &[f64]| -> Vec<(f64, f64)> {
                recording.times.iter().zip(values).map(|(t, v)| (*t, v * factor)).collect()
            };
            let rms = &fit.residual_rms[j];
            Panel::curves(
                c.name.clone(),
                "time [s]",
                &label,
                vec![
                    Series::new("recorded", points(&c.values), Style::Markers, PALETTE[0]),
                    Series::new(
                        format!("before (RMS {})", significant(rms.before * factor, 3)),
                        points(&fit.before[j]),
                        Style::Dashed,
                        PALETTE[1],
                    ),
                    Series::new(
                        format!("after (RMS {})", significant(rms.after * factor, 3)),
                        points(&fit.after[j]),
                        Style::Line,
                        PALETTE[2],
                    ),
                ],
            )
        })
        .collect();
    let fitted: Vec<String> = fit
        .parameters
        .iter()
        .map(|p| format!("{} = {} ± {}", p.name, significant(p.value, 5), significant(p.standard_error, 2)))
        .collect();
    Figure {
        title: format!("calibration of {scenario} to {recording_text}"),
        subtitle: vec![
            fitted.join(", "),
            if fit.converged { fit.termination.clone() } else { format!("UNCONVERGED: {}", fit.termination) },
        ],
        panels,
    }
}
