//! `knuckle simulate`: a scenario run streamed to its CSV within the output budget, its
//! figure and summary published together, with a warning and progress for a long run.

use super::{names_a_file, output_directory, parse_overrides, CliError, RunArgs, SolverArgs};

/// Arguments of `knuckle simulate`.
#[derive(clap::Args, Debug, Clone)]
pub struct SimulateArgs {
    /// A built-in scenario (`knuckle scenarios` lists them) or a scenario file (.toml).
    pub scenario: String,
    /// The arm, the overrides and the output directory.
    #[command(flatten)]
    pub run: RunArgs,
    /// Record the CSV at this fixed interval, in seconds (events are recorded too), instead of
    /// at every solver step; overrides the scenario's `output_interval_s`.
    #[arg(long, value_name = "SECONDS")]
    pub output_interval: Option<f64>,
    /// Stop the run with an error before its CSV holds more rows than this.
    #[arg(long, value_name = "ROWS", default_value_t = crate::io::csv::OutputBudget::DEFAULT_MAX_ROWS)]
    pub max_rows: u64,
    /// Stop the run with an error before its CSV holds more megabytes (10^6 bytes) than this.
    #[arg(long, value_name = "MB", default_value_t = crate::io::csv::OutputBudget::DEFAULT_MAX_MB)]
    pub max_output_mb: u64,
    /// The adaptive solver.
    #[command(flatten)]
    pub solver: SolverArgs,
    /// The run's name, the stem of its files (NAME.csv, NAME.svg or .png, NAME.json); default the
    /// scenario's name, followed by 8 hex digits of the overrides' hash when the command
    /// line changes anything, so that runs of other overrides land beside each other.
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// Print the run's manifest (JSON, as NAME.json holds it) to stdout instead of the
    /// summary.
    #[arg(long)]
    pub json: bool,
    /// Write the run's 3-D replay too, NAME.html (as `knuckle replay NAME.csv` does).
    #[arg(long)]
    pub replay: bool,
}

/// Runs `knuckle simulate`: the scenario, its CSV (streamed), figure and manifest in
/// `--out`, published together, and the summary line; with lists of values in `--set`
/// (`L2=1.0,1.1,1.2`), a run per combination and their comparison.
pub fn simulate_command(args: &SimulateArgs) -> Result<String, CliError> {
    let variants = set_variants(&args.run.set)?;
    if args.replay {
        // Refused before anything runs: the page does not draw the platform yet.
        let from_file = names_a_file(&args.scenario, |n| crate::scenario::Scenario::built_in(n).is_some());
        if scenario_of(&args.scenario, from_file)?.sea.is_some() {
            return Err(CliError::BadArgument(format!(
                "--replay: {} runs at sea, and the replay draws the crane on the floor and cannot show the \
                 platform's motion yet (its figure and CSV have the platform's motion)",
                args.scenario
            )));
        }
    }
    if variants.len() > 1 {
        return compare_variants(args, &variants);
    }
    let (mut report, csv) = simulate_one(args)?;
    if args.replay {
        let line = super::replay::write_replay(&csv, &args.run.out, None, &[], super::replay::ReplayFormat::Html)?;
        if !args.json {
            report.push_str(&line);
        }
    }
    Ok(report)
}

/// The overrides of a run of `args` with the `--set` arguments `sets`: the parameter
/// file's (`--params`), then theirs.
fn overrides_of(args: &SimulateArgs, sets: &[String]) -> Result<Vec<(String, f64)>, CliError> {
    let mut overrides = match &args.run.params {
        Some(path) => super::read_parameter_file(path)?.values,
        None => Vec::new(),
    };
    overrides.extend(parse_overrides(sets)?);
    Ok(overrides)
}

/// The most runs one `--set` list makes.
pub const MAX_VARIANTS: usize = 64;

/// The `--set` arguments of each run `sets` asks for: one, or with lists of values
/// (`NAME=A,B,...`) one per combination, the first list slowest.
fn set_variants(sets: &[String]) -> Result<Vec<Vec<String>>, CliError> {
    let mut variants: Vec<Vec<String>> = vec![Vec::new()];
    for s in sets {
        let (name, values) = match s.split_once('=') {
            Some((n, v)) if v.contains(',') => (n.trim(), v.split(',').map(str::trim).collect::<Vec<_>>()),
            _ => {
                variants.iter_mut().for_each(|v| v.push(s.clone()));
                continue;
            }
        };
        if values.iter().any(|v| v.is_empty()) {
            return Err(CliError::BadArgument(format!("--set {s}: an empty value in the list")));
        }
        variants = variants
            .into_iter()
            .flat_map(|v| {
                values.iter().map(move |value| {
                    let mut v = v.clone();
                    v.push(format!("{name}={value}"));
                    v
                })
            })
            .collect();
        if variants.len() > MAX_VARIANTS {
            return Err(CliError::BadArgument(format!(
                "--set lists make more than {MAX_VARIANTS} runs; compare fewer at once (or sweep a study)"
            )));
        }
    }
    Ok(variants)
}

/// A run of `args` for each of `variants` (their `--set` arguments), then their
/// comparison ([`crate::io::compare`]) into the same `--out`.
fn compare_variants(args: &SimulateArgs, variants: &[Vec<String>]) -> Result<String, CliError> {
    // Every variant's overrides are checked before the first runs.
    let from_file = names_a_file(&args.scenario, |n| crate::scenario::Scenario::built_in(n).is_some());
    let scenario = scenario_of(&args.scenario, from_file)?;
    for v in variants {
        let overrides = overrides_of(args, v)?;
        scenario.model(args.run.config.as_deref(), &overrides).map_err(crate::scenario::run::RunError::from)?;
    }
    let (mut report, mut csvs) = (String::new(), Vec::new());
    for (k, v) in variants.iter().enumerate() {
        let mut one = args.clone();
        one.run.set = v.clone();
        one.json = false;
        one.name = args.name.as_ref().map(|n| format!("{n}-{}", k + 1));
        let (text, csv) = simulate_one(&one)?;
        report.push_str(&text);
        if args.replay {
            let format = super::replay::ReplayFormat::Html;
            report.push_str(&super::replay::write_replay(&csv, &args.run.out, None, &[], format)?);
        }
        csvs.push(csv);
    }
    let mut runs: Vec<_> = csvs
        .iter()
        .map(|p| crate::io::compare::read_run(p))
        .collect::<Result<_, _>>()
        .map_err(|e| CliError::BadArgument(e.to_string()))?;
    let command = format!("knuckle simulate {} --set {}", args.scenario, args.run.set.join(" --set "));
    let stem = runs[0].manifest.scenario.name.clone();
    let hashes: String = runs.iter().map(|r| r.sha256.as_str()).collect();
    let name = args
        .name
        .clone()
        .unwrap_or_else(|| format!("{stem}-compare-{}", &crate::io::sha256_hex(hashes.as_bytes())[..8]));
    let (text, table) =
        super::compare::write_comparison(&mut runs, &[], &args.run.out, Some(&name), args.run.format, &command)?;
    if args.json {
        return Ok(text);
    }
    report.push_str(&table);
    Ok(report)
}

/// One run of `knuckle simulate`: its report and its CSV's path.
fn simulate_one(args: &SimulateArgs) -> Result<(String, std::path::PathBuf), CliError> {
    use crate::io::figure::{figure_files, run::FigureSamples};
    use crate::io::manifest::RunManifest;
    use crate::io::{atomic, summary::Summary};
    use crate::scenario::run::{run_streamed_with_wire, RunError, RunOptions};
    use crate::scenario::Scenario;
    let path = std::path::Path::new(&args.scenario);
    let from_file = names_a_file(&args.scenario, |n| Scenario::built_in(n).is_some());
    let mut scenario = scenario_of(&args.scenario, from_file)?;
    scenario.solver = args.solver.over(scenario.solver)?;
    let overrides = overrides_of(args, &args.run.set)?;
    // Every override is validated with the initial pose before anything runs or is written.
    let model = scenario.model(args.run.config.as_deref(), &overrides).map_err(RunError::from)?;
    let budget = crate::io::csv::OutputBudget {
        max_rows: args.max_rows,
        max_bytes: args.max_output_mb.saturating_mul(1_000_000),
    };
    let interval = output_interval(args, &scenario, budget)?;
    let progress = progress_report(&scenario, &model);
    let recorded = recorded_overrides(args, &overrides);
    let name = super::run_name(args.name.as_deref(), &recorded, &scenario.name)?;
    let created = output_directory(&args.run.out)?;
    let csv_path = args.run.out.join(format!("{name}.csv"));
    let figure_paths = args.run.format.paths(&args.run.out, &name);
    let json_path = args.run.out.join(format!("{name}.json"));
    let result = (|| -> Result<(String, std::path::PathBuf), CliError> {
        // Every file's path is checked before the run, not only when each is written.
        for path in &figure_paths {
            atomic::check_target(path).map_err(RunError::from)?;
        }
        atomic::check_target(&json_path).map_err(RunError::from)?;
        let mut tables = RunTables::create(&csv_path, &model, budget).map_err(RunError::from)?;
        let mut figure = FigureSamples::new(&scenario);
        let mut summary = Summary::new(&scenario);
        let options = RunOptions { output_interval: interval, progress };
        // The figure and the summary see every solver instant, the CSV its rows.
        let stats = run_streamed_with_wire(&scenario, &model, options, |s, recorded, shape| {
            if recorded.is_step() {
                figure.add(s);
                summary.add(s);
            }
            if recorded.is_row() {
                summary.row();
            }
            tables.write(s, recorded, shape)
        })
        .map_err(|e| naming_the_parameters(e, &scenario, &overrides))?;
        let wire_path = tables.wire_path.clone();
        let tables = tables.finish().map_err(RunError::from)?;
        let figures =
            figure_files(&figure.into_figure(&scenario, &recorded.text()), &figure_paths).map_err(RunError::from)?;
        let outputs = tables.iter().chain(&figures).map(atomic::Pending::output_file).collect::<Result<Vec<_>, _>>();
        let text = RunManifest::new(
            &name,
            &scenario,
            &model,
            &recorded,
            &stats,
            summary.manifest_figures(),
            outputs.map_err(RunError::from)?,
        )
        .to_json();
        let json = atomic::Pending::with_text(&json_path, &text).map_err(RunError::from)?;
        let written: Vec<String> = std::iter::once(&csv_path)
            .chain(&wire_path)
            .chain(&figure_paths)
            .chain([&json_path])
            .map(|p| p.display().to_string())
            .collect();
        atomic::publish(tables.into_iter().chain(figures).chain([json]).collect()).map_err(RunError::from)?;
        if args.json {
            return Ok((text, csv_path.clone()));
        }
        let report = format!(
            "{}{}\nsolver: {}; {}\nwrote {}\n",
            if from_file { format!("read {}\n", path.display()) } else { String::new() },
            summary.line(stats.wall_seconds),
            stats.tolerances,
            stats.solver,
            crate::naming::and_list(&written),
        );
        Ok((report, csv_path.clone()))
    })();
    if result.is_err() && created {
        // Nothing was published: leave no empty directory behind either.
        let _ = std::fs::remove_dir(&args.run.out);
    }
    result
}

/// A run's tables being streamed: its CSV, and the wire table beside it
/// ([`crate::io::wire_table`]) where the load hangs on the wire, row for row.
struct RunTables {
    csv: crate::io::csv::CsvWriter,
    wire: Option<crate::io::csv::CsvWriter>,
    /// The wire table's path, if the run has one.
    wire_path: Option<std::path::PathBuf>,
}

impl RunTables {
    /// Starts the CSV at `csv_path` and, on the wire, the wire table beside it, each within `budget`.
    fn create(
        csv_path: &std::path::Path,
        model: &crate::sim::crane::CraneModel,
        budget: crate::io::csv::OutputBudget,
    ) -> Result<RunTables, crate::io::atomic::WriteError> {
        use crate::io::{csv::CsvWriter, wire_table};
        let csv = CsvWriter::for_run(csv_path, budget, model.base.is_some())?;
        let wire_path = model.hoist.map(|_| wire_table::path_beside(csv_path));
        let wire = match (&wire_path, model.hoist) {
            (Some(path), Some(h)) => Some(CsvWriter::with_header(path, &wire_table::header(h.wire.elements), budget)?),
            _ => None,
        };
        Ok(RunTables { csv, wire, wire_path })
    }

    /// Takes sample `s`: a row of each table if it is one (`shape`, the wire's, with it).
    fn write(
        &mut self,
        s: &crate::scenario::run::Sample,
        recorded: crate::scenario::run::Recorded,
        shape: Option<&crate::mechanics::wire::WireShape>,
    ) -> Result<(), crate::io::atomic::WriteError> {
        if recorded.is_row() {
            self.csv.write(s)?;
        }
        if let (Some(w), Some(shape)) = (self.wire.as_mut(), shape) {
            w.write_values(s.t, crate::io::wire_table::values(s.t, shape))?;
        }
        Ok(())
    }

    /// The finished temporaries, the CSV first, ready to publish.
    fn finish(self) -> Result<Vec<crate::io::atomic::Pending>, crate::io::atomic::WriteError> {
        std::iter::once(self.csv).chain(self.wire).map(crate::io::csv::CsvWriter::finish).collect()
    }
}

/// The output interval of the run: `--output-interval`, else the scenario's, checked
/// against the rows `budget` allows.
fn output_interval(
    args: &SimulateArgs,
    scenario: &crate::scenario::Scenario,
    budget: crate::io::csv::OutputBudget,
) -> Result<Option<f64>, CliError> {
    let interval = match args.output_interval {
        Some(dt) if !(dt > 0.0 && dt.is_finite()) => {
            return Err(CliError::BadArgument(format!("--output-interval {dt}: must be a positive number of seconds")))
        }
        Some(dt) => Some(dt),
        None => scenario.output_interval,
    };
    if let Some(dt) = interval {
        let what = if args.output_interval.is_some() { "--output-interval" } else { "output_interval_s" };
        check_output_interval(dt, scenario.duration, budget, what)?;
    }
    Ok(interval)
}

/// How the run reports its progress: on a terminal; and a run that may take minutes is
/// said so before it starts, with its progress on lines where stderr is no terminal.
fn progress_report(
    scenario: &crate::scenario::Scenario,
    model: &crate::sim::crane::CraneModel,
) -> crate::scenario::run::ProgressReport {
    use crate::scenario::run::ProgressReport;
    let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut progress = if terminal { ProgressReport::Terminal } else { ProgressReport::Quiet };
    if let Some(wall) = crate::scenario::run::estimated_wall_seconds(scenario, model).filter(|w| *w > 60.0) {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr().lock(),
            "warning: {}: a wire of {} elements over {} s may take about {} of wall time (an estimate \
             from pendulum-release, 6 s: 0.3 s with 20 elements, 16 s with 80, over 10 min with 160); progress \
             follows",
            scenario.name,
            model.get("NWE").unwrap_or(f64::NAN),
            crate::naming::number(scenario.duration),
            duration_text(wall)
        );
        if !terminal {
            progress = ProgressReport::Lines;
        }
    }
    progress
}

/// The scenario `given`: the file it names (`from_file`) or the built-in one.
pub(crate) fn scenario_of(given: &str, from_file: bool) -> Result<crate::scenario::Scenario, CliError> {
    use crate::scenario::{run::RunError, Scenario};
    if from_file {
        return Ok(Scenario::read(std::path::Path::new(given)).map_err(RunError::from)?);
    }
    Scenario::built_in(given).ok_or_else(|| CliError::UnknownScenario {
        name: given.to_string(),
        known: Scenario::list().into_iter().map(|(n, _)| n).collect::<Vec<_>>().join(", "),
    })
}

/// What the command line changed, as the manifest records it and the figure names it.
fn recorded_overrides(args: &SimulateArgs, overrides: &[(String, f64)]) -> crate::io::manifest::Overrides {
    crate::io::manifest::Overrides::new(
        args.run.config.as_deref(),
        overrides,
        args.output_interval,
        &args.solver.words(),
    )
}

/// A run's failure `e`; where the solver or the model failed, with the parameters the
/// scenario's `[parameters]` and `--set` changed, since a value far from its default
/// is the likeliest cause.
fn naming_the_parameters(
    e: crate::scenario::run::RunError,
    scenario: &crate::scenario::Scenario,
    overrides: &[(String, f64)],
) -> CliError {
    use crate::scenario::run::RunError;
    if !matches!(e, RunError::Solver(_) | RunError::Stalled { .. } | RunError::Simulation(_)) {
        return e.into();
    }
    let number = crate::naming::number;
    let set: Vec<String> = scenario
        .parameters
        .iter()
        .map(|(name, value, line)| format!("{name} = {} (line {line})", number(*value)))
        .chain(overrides.iter().map(|(name, value)| format!("{name} = {} (--set)", number(*value))))
        .collect();
    if set.is_empty() {
        e.into()
    } else {
        CliError::Sweep(format!("{e}; the parameters changed from their defaults: {}", set.join(", ")))
    }
}

/// A wall time for a person: `40 s`, `12 min`, `3.5 h`, `2.0 days`.
fn duration_text(seconds: f64) -> String {
    match seconds {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s if s < 172_800.0 => format!("{:.1} h", s / 3600.0),
        s => format!("{:.1} days", s / 86_400.0),
    }
}

/// Whether a run of `duration` recorded every `dt` fits in `budget`'s rows (the rows are
/// interpolated between the solver's steps, so any interval leaves the steps alone).
fn check_output_interval(
    dt: f64,
    duration: f64,
    budget: crate::io::csv::OutputBudget,
    what: &str,
) -> Result<(), CliError> {
    let shown = crate::naming::number;
    let rows = (duration / dt).ceil() + 1.0;
    if rows > budget.max_rows as f64 {
        return Err(CliError::BadArgument(format!(
            "{what} {} over {} s makes {} rows, more than --max-rows {}; raise it or record less often",
            shown(dt),
            shown(duration),
            shown(rows),
            budget.max_rows
        )));
    }
    Ok(())
}
