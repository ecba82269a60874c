//! The command-line front end: argument types, parsing of poses and parameter
//! overrides, the text and JSON reports and readable errors. Degrees appear only here,
//! labelled.

use nalgebra::{SMatrix, SVector};
use serde_json::json;

use crate::kinematics::{Kinematics, KinematicsError, SpecInfo};
use crate::naming::{closest, did_you_mean};

/// Arguments of `knuckle kinematics`.
#[derive(clap::Args, Debug, Clone)]
#[command(group(clap::ArgGroup::new("pose").required(true).args(["q_deg", "q"])))]
pub struct KinematicsArgs {
    /// Spec, by file stem in kinematics-spec/.
    #[arg(long, default_value = "knuckle_boom")]
    pub spec: String,
    /// Configuration of the spec (knuckle_boom: long or short).
    #[arg(long, default_value = "long")]
    pub config: String,
    /// Pose in degrees, comma-separated, for example 0,45,-57.
    #[arg(long, value_name = "DEG,DEG,...", allow_hyphen_values = true)]
    pub q_deg: Option<String>,
    /// Pose in radians, comma-separated.
    #[arg(long, value_name = "RAD,RAD,...", allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Override a parameter (SI units), for example --set L1=3.0; repeatable.
    /// Routes the evaluation through the parametric module.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Print JSON (SI units, radians, matrices as arrays of rows) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Errors of the command line.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// No such spec.
    #[error("unknown spec `{name}`; known specs: {known}")]
    UnknownSpec {
        /// Given name.
        name: String,
        /// Known names.
        known: String,
    },
    /// No such configuration.
    #[error("spec `{spec}` has no configuration `{name}`; known: {known}")]
    UnknownConfiguration {
        /// Spec.
        spec: String,
        /// Given name.
        name: String,
        /// Known names.
        known: String,
    },
    /// An override names an unknown parameter.
    #[error("unknown parameter `{name}` in --set{}", did_you_mean(.suggestions))]
    UnknownParameter {
        /// Given name.
        name: String,
        /// Closest known names.
        suggestions: Vec<String>,
    },
    /// A malformed argument.
    #[error("{0}")]
    BadArgument(String),
    /// The pose cannot be evaluated.
    #[error("cannot evaluate the pose: {0}")]
    Kinematics(#[from] KinematicsError),
    /// No such scenario.
    #[error("unknown scenario `{name}`; built in: {known}")]
    UnknownScenario {
        /// Given name.
        name: String,
        /// Known names.
        known: String,
    },
    /// The run failed.
    #[error("{0}")]
    Run(#[from] crate::scenario::run::RunError),
    /// The overrides make B indefinite.
    #[error("the mass matrix is not positive definite at this pose with these parameters")]
    NotPositiveDefinite,
    /// A study file that cannot be used.
    #[error("{0}")]
    Study(#[from] crate::study::StudyError),
    /// No such study.
    #[error("unknown study `{name}`; built in: {known}")]
    UnknownStudy {
        /// Given name.
        name: String,
        /// Known names.
        known: String,
    },
    /// A sweep that cannot run or be written.
    #[error("{0}")]
    Sweep(String),
    /// The FMU could not be built.
    #[error(transparent)]
    Fmu(#[from] crate::fmi::archive::ArchiveError),
}

fn parse_list(text: &str, what: &str, n: usize) -> Result<Vec<f64>, CliError> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|v| v.trim().parse::<f64>()).collect();
    let values = values
        .map_err(|_| CliError::BadArgument(format!("{what}: `{text}` is not a comma-separated list of numbers")))?;
    if values.len() != n {
        return Err(CliError::BadArgument(format!("{what}: expected {n} values, got {}", values.len())));
    }
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(CliError::BadArgument(format!("{what}: {v} is not finite")));
    }
    Ok(values)
}

/// The error for a configuration `name` that `spec` does not have, listing its own.
fn unknown_configuration(spec: &SpecInfo, name: &str) -> CliError {
    CliError::UnknownConfiguration {
        spec: spec.name.into(),
        name: name.into(),
        known: spec.configurations.iter().map(|c| c.name).collect::<Vec<_>>().join(", "),
    }
}

/// Parameter values of `config` with the `--set` overrides applied.
pub fn parameter_values(spec: &SpecInfo, config: &str, sets: &[String]) -> Result<Vec<f64>, CliError> {
    let cfg = spec.configuration(config).ok_or_else(|| unknown_configuration(spec, config))?;
    let mut values = cfg.values.to_vec();
    for (name, v) in parse_overrides(sets)? {
        let i = spec.parameter_index(&name).ok_or_else(|| CliError::UnknownParameter {
            suggestions: closest(&name, spec.parameters.iter().map(|p| p.name)),
            name,
        })?;
        values[i] = v;
    }
    // The same check of the spec's parameters `simulate` makes.
    spec.check_values(&values)
        .map_err(|e| CliError::BadArgument(format!("--set {}={}: {e}", e.name, crate::naming::number(e.value))))?;
    Ok(values)
}

/// Signature of a folded evaluation.
pub type Folded<const N: usize, const L: usize, const P: usize> =
    fn(&SVector<f64, N>, &mut Kinematics<N, L, P>) -> Result<(), KinematicsError>;

/// Signature of a parametric evaluation over a parameter slice.
pub type ParametricFn<'a, const N: usize, const L: usize, const P: usize> =
    &'a dyn Fn(&SVector<f64, N>, &[f64], &mut Kinematics<N, L, P>) -> Result<(), KinematicsError>;

fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    (0..R).map(|i| (0..C).map(|j| m[(i, j)]).collect()).collect()
}

fn text_matrix<const R: usize, const C: usize>(out: &mut String, title: &str, m: &SMatrix<f64, R, C>) {
    out.push_str(title);
    out.push('\n');
    for i in 0..R {
        out.push_str("  ");
        for j in 0..C {
            out.push_str(&format!("{:>15.6e}", m[(i, j)]));
        }
        out.push('\n');
    }
}

/// Whether every value of a fused evaluation is finite: no `inf` or `NaN` is ever
/// printed as a result.
fn all_finite<const N: usize, const L: usize, const P: usize>(k: &Kinematics<N, L, P>) -> bool {
    let finite = |s: &[f64]| s.iter().all(|v| v.is_finite());
    finite(k.mass_matrix.as_slice())
        && k.dmass_dq.iter().all(|m| finite(m.as_slice()))
        && finite(k.gravity.as_slice())
        && k.potential_energy.is_finite()
        && finite(k.link_lengths.as_slice())
        && finite(k.link_length_gradients.as_slice())
        && k.link_length_hessians.iter().all(|m| finite(m.as_slice()))
        && k.point_positions.iter().all(|p| finite(p.as_slice()))
        && k.point_jacobians.iter().all(|j| finite(j.as_slice()))
}

/// Evaluates and reports one pose of one spec.
pub fn report<const N: usize, const L: usize, const P: usize>(
    spec: &SpecInfo,
    folded: fn(&str) -> Option<Folded<N, L, P>>,
    parametric: ParametricFn<N, L, P>,
    args: &KinematicsArgs,
) -> Result<String, CliError> {
    let values = parameter_values(spec, &args.config, &args.set)?;
    let q: Vec<f64> = match (&args.q_deg, &args.q) {
        (Some(d), _) => parse_list(d, "--q-deg", N)?.iter().map(|v| v.to_radians()).collect(),
        (None, Some(r)) => parse_list(r, "--q", N)?,
        (None, None) => return Err(CliError::BadArgument("give the pose with --q-deg or --q".into())),
    };
    let q = SVector::<f64, N>::from_column_slice(&q);
    let mut k = Kinematics::<N, L, P>::default();
    let variant = if args.set.is_empty() {
        let f = folded(&args.config).expect("configuration checked above");
        f(&q, &mut k)?;
        "folded"
    } else {
        parametric(&q, &values, &mut k)?;
        "parametric"
    };
    k.check_links(spec.links)?;
    if !all_finite(&k) {
        return Err(CliError::BadArgument(
            "the kinematics are not finite at this pose with these parameters (a link or a parameter degenerates)"
                .into(),
        ));
    }
    if k.mass_matrix.cholesky().is_none() {
        return Err(CliError::NotPositiveDefinite);
    }
    let tip = spec.point_index("tip");
    if args.json {
        let mut v = json!({
            "spec": spec.name,
            "configuration": args.config,
            "variant": variant,
            "coordinates": spec.coordinates,
            "q": q.as_slice(),
            "mass_matrix": rows(&k.mass_matrix),
            "dmass_dq": k.dmass_dq.iter().map(rows).collect::<Vec<_>>(),
            "gravity": k.gravity.as_slice(),
            "potential_energy": k.potential_energy,
            "links": spec.links,
            "link_lengths": k.link_lengths.as_slice(),
            "link_length_gradients": rows(&k.link_length_gradients),
        });
        if let Some(t) = tip {
            v["tip"] = json!(k.point_positions[t].as_slice());
            v["tip_jacobian"] = json!(rows(&k.point_jacobians[t]));
        }
        return Ok(serde_json::to_string_pretty(&v).expect("JSON of numbers") + "\n");
    }
    let mut out = String::new();
    out.push_str(&format!(
        "knuckle kinematics: spec {}, configuration {}, {} variant{}\n",
        spec.name,
        args.config,
        variant,
        if args.set.is_empty() { String::new() } else { format!(" ({})", args.set.join(", ")) }
    ));
    out.push_str("pose:\n");
    for (i, name) in spec.coordinates.iter().enumerate() {
        out.push_str(&format!("  {name:<8} = {:>10.4} deg = {:>10.6} rad\n", q[i].to_degrees(), q[i]));
    }
    out.push('\n');
    text_matrix(&mut out, "mass matrix B(q) [kg m^2]:", &k.mass_matrix);
    for (i, name) in spec.coordinates.iter().enumerate() {
        text_matrix(&mut out, &format!("dB/d{name} [kg m^2/rad] (index [k={i}][i][j]):"), &k.dmass_dq[i]);
    }
    out.push_str("gravity force tau_g = -dV/dq [N m]:\n");
    for (i, name) in spec.coordinates.iter().enumerate() {
        out.push_str(&format!("  {name:<8} {:>15.6e}\n", k.gravity[i]));
    }
    out.push_str(&format!("potential energy V [J]: {:.6e}\n", k.potential_energy));
    out.push_str("link lengths [m] and gradients dl/dq [m/rad]:\n");
    for (j, name) in spec.links.iter().enumerate() {
        out.push_str(&format!("  {name:<16} {:>10.6}   [", k.link_lengths[j]));
        for i in 0..N {
            out.push_str(&format!("{:>13.6e}", k.link_length_gradients[(j, i)]));
        }
        out.push_str(" ]\n");
    }
    if let Some(t) = tip {
        let p = &k.point_positions[t];
        out.push_str(&format!("tip position [m]: x {:.6}  y {:.6}  z {:.6}\n", p.x, p.y, p.z));
        text_matrix(&mut out, "tip Jacobian d(tip)/dq [m/rad]:", &k.point_jacobians[t]);
    }
    Ok(out)
}

macro_rules! report_spec {
    ($m:ident, $args:expr) => {{
        use crate::specs::$m as m;
        report::<{ m::NQ }, { m::NL }, { m::NP }>(
            &m::SPEC,
            m::folded,
            &|q, v, out| {
                let v: &[f64; m::NPARAM] = v.try_into().expect("one value per parameter");
                m::parametric::evaluate(q, v, out)
            },
            $args,
        )
    }};
}

/// Runs `knuckle kinematics` and returns its report.
pub fn kinematics_command(args: &KinematicsArgs) -> Result<String, CliError> {
    macro_rules! call {
        ($m:ident) => {
            report_spec!($m, args)
        };
    }
    crate::specs::with_spec!(args.spec.as_str(), call).unwrap_or_else(|| {
        Err(CliError::UnknownSpec { name: args.spec.clone(), known: crate::specs::NAMES.join(", ") })
    })
}

/// Arguments of `knuckle simulate`.
#[derive(clap::Args, Debug, Clone)]
pub struct SimulateArgs {
    /// A built-in scenario (`knuckle scenarios` lists them) or a scenario file (.toml).
    pub scenario: String,
    /// Arm configuration, overriding the scenario's (long or short).
    #[arg(long)]
    pub config: Option<String>,
    /// Override any spec, drive or controller parameter (SI units), for example
    /// --set LAGR=30; repeatable; applied after the scenario's `[parameters]`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Directory for the CSV and the SVG plot (created if missing).
    #[arg(long, default_value = "out")]
    pub out: std::path::PathBuf,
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
}

/// The adaptive solver's options of `simulate` and of scenario studies' `sweep`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SolverArgs {
    /// The adaptive solver's implicit method, bdf or esdirk34; overrides the scenario's
    /// `[solver] method` (default: bdf with the load rigid, esdirk34 on the wire).
    #[arg(long, value_name = "METHOD")]
    pub method: Option<String>,
    /// Relative tolerance of the adaptive solver, in [1e-12, 1); overrides
    /// `[solver] relative_tolerance` (default: 1e-6 with the load rigid, 1e-8 on the wire).
    #[arg(long, value_name = "RTOL")]
    pub rtol: Option<f64>,
    /// Absolute tolerance on the positions and angles, in m and rad; overrides
    /// `[solver] absolute_tolerance` (default 1e-6). With the load on the wire the other
    /// states' tolerance follows it (10 times it) unless --atol-rates is given.
    #[arg(long, value_name = "ATOL")]
    pub atol: Option<f64>,
    /// Absolute tolerance on the other states (velocities, momenta, currents, controller
    /// states), in their SI units; overrides `[solver] absolute_tolerance_rates` (default:
    /// --atol with the load rigid, 1e-5 on the wire).
    #[arg(long, value_name = "ATOL")]
    pub atol_rates: Option<f64>,
}

impl SolverArgs {
    /// Whether any option is given.
    fn any(&self) -> bool {
        self.method.is_some() || self.rtol.is_some() || self.atol.is_some() || self.atol_rates.is_some()
    }

    /// `settings` (a scenario's `[solver]`) with these options put over it.
    fn over(&self, mut settings: crate::scenario::SolverSettings) -> Result<crate::scenario::SolverSettings, CliError> {
        use crate::scenario::SolverSettings;
        if let Some(m) = &self.method {
            settings.method = Some(SolverSettings::method_named(m, "--method").map_err(CliError::BadArgument)?);
        }
        if let Some(v) = self.rtol {
            settings.relative_tolerance = Some(SolverSettings::relative(v, "--rtol").map_err(CliError::BadArgument)?);
        }
        if let Some(v) = self.atol {
            settings.absolute_tolerance = Some(SolverSettings::absolute(v, "--atol").map_err(CliError::BadArgument)?);
        }
        if let Some(v) = self.atol_rates {
            settings.absolute_tolerance_rates =
                Some(SolverSettings::absolute(v, "--atol-rates").map_err(CliError::BadArgument)?);
        }
        Ok(settings)
    }

    /// The options as a command line's words, for a batch script and a shard's manifest.
    pub fn words(&self) -> Vec<String> {
        let mut w = Vec::new();
        if let Some(m) = &self.method {
            w.extend(["--method".to_string(), m.clone()]);
        }
        for (name, v) in [("--rtol", self.rtol), ("--atol", self.atol), ("--atol-rates", self.atol_rates)] {
            if let Some(v) = v {
                w.extend([name.to_string(), format!("{v:e}")]);
            }
        }
        w
    }
}

/// Lists the built-in scenarios, a line each.
pub fn scenarios_command() -> String {
    crate::scenario::Scenario::list().iter().map(|(name, description)| format!("{name:<18} {description}\n")).collect()
}

/// Parses `--set NAME=VALUE` arguments into (name, value) pairs.
pub fn parse_overrides(sets: &[String]) -> Result<Vec<(String, f64)>, CliError> {
    sets.iter()
        .map(|s| {
            let (name, value) =
                s.split_once('=').ok_or_else(|| CliError::BadArgument(format!("--set `{s}`: expected NAME=VALUE")))?;
            let v: f64 = value
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| CliError::BadArgument(format!("--set {name}: `{value}` is not a finite number")))?;
            Ok((name.trim().to_string(), v))
        })
        .collect()
}

/// Whether the argument `given` names a file rather than a built-in scenario or study:
/// it ends in `.toml` or has a `/`, or it is no built-in name (`built_in`) and a file
/// of that name exists. A built-in name without `.toml` and `/` is the built-in, even
/// where a file or directory of that name exists (`./NAME` reads the file).
fn names_a_file(given: &str, built_in: impl Fn(&str) -> bool) -> bool {
    given.ends_with(".toml") || given.contains('/') || (!built_in(given) && std::path::Path::new(given).is_file())
}

/// Runs `knuckle simulate`: the scenario, its CSV (streamed) and plot in `--out`,
/// published together, and the summary line.
pub fn simulate_command(args: &SimulateArgs) -> Result<String, CliError> {
    use crate::io::{atomic, csv::CsvWriter, summary::Summary, svg};
    use crate::scenario::run::{run_streamed, ProgressReport, RunError, RunOptions};
    use crate::scenario::Scenario;
    let path = std::path::Path::new(&args.scenario);
    let from_file = names_a_file(&args.scenario, |n| Scenario::built_in(n).is_some());
    let scenario = if from_file {
        Scenario::read(path).map_err(RunError::from)?
    } else {
        Scenario::built_in(&args.scenario).ok_or_else(|| CliError::UnknownScenario {
            name: args.scenario.clone(),
            known: crate::scenario::Scenario::list().into_iter().map(|(n, _)| n).collect::<Vec<_>>().join(", "),
        })?
    };
    let mut scenario = scenario;
    scenario.solver = args.solver.over(scenario.solver)?;
    let overrides = parse_overrides(&args.set)?;
    // Every override is validated with the initial pose before anything runs or is written.
    let model = scenario.model(args.config.as_deref(), &overrides).map_err(RunError::from)?;
    let interval = match args.output_interval {
        Some(dt) if !(dt > 0.0 && dt.is_finite()) => {
            return Err(CliError::BadArgument(format!("--output-interval {dt}: must be a positive number of seconds")))
        }
        Some(dt) => Some(dt),
        None => scenario.output_interval,
    };
    let budget = crate::io::csv::OutputBudget {
        max_rows: args.max_rows,
        max_bytes: args.max_output_mb.saturating_mul(1_000_000),
    };
    if let Some(dt) = interval {
        let what = if args.output_interval.is_some() { "--output-interval" } else { "output_interval_s" };
        check_output_interval(dt, scenario.duration, budget, what)?;
    }
    // A run that may take minutes is said so before it starts, and shows its progress.
    let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut progress = if terminal { ProgressReport::Terminal } else { ProgressReport::Quiet };
    if let Some(wall) = crate::scenario::run::estimated_wall_seconds(&scenario, &model).filter(|w| *w > 60.0) {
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
    let created = output_directory(&args.out)?;
    let csv_path = args.out.join(format!("{}.csv", scenario.name));
    let svg_path = args.out.join(format!("{}.svg", scenario.name));
    let result = (|| -> Result<String, CliError> {
        // Both files' paths are checked before the run, not only when each is written.
        atomic::check_target(&svg_path).map_err(RunError::from)?;
        let mut csv = CsvWriter::with_budget(&csv_path, budget).map_err(RunError::from)?;
        let mut figure = svg::FigureSamples::new(scenario.duration);
        let mut summary = Summary::new(&scenario);
        let options = RunOptions { output_interval: interval, progress };
        let stats = run_streamed(&scenario, &model, options, |s| {
            figure.add(s);
            summary.add(s);
            csv.write(s)
        })
        .map_err(|e| naming_the_parameters(e, &scenario, &overrides))?;
        let csv = csv.finish().map_err(RunError::from)?;
        let svg = svg::svg_file(&scenario, &figure.into_run(stats.wall_seconds), &svg_path).map_err(RunError::from)?;
        atomic::publish(vec![csv, svg]).map_err(RunError::from)?;
        Ok(format!(
            "{}{}\nsolver: {}; {}\nwrote {} and {}\n",
            if from_file { format!("read {}\n", path.display()) } else { String::new() },
            summary.line(stats.wall_seconds),
            stats.tolerances,
            stats.solver,
            csv_path.display(),
            svg_path.display()
        ))
    })();
    if result.is_err() && created {
        // Nothing was published: leave no empty directory behind either.
        let _ = std::fs::remove_dir(&args.out);
    }
    result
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

/// Whether a run of `duration` recorded every `dt` fits: `dt` no shorter than the
/// solver's smallest useful mean step (each output time is a step's end, so a shorter
/// interval stalls the run), and no more rows than `budget` allows.
fn check_output_interval(
    dt: f64,
    duration: f64,
    budget: crate::io::csv::OutputBudget,
    what: &str,
) -> Result<(), CliError> {
    let shown = crate::naming::number;
    let min = crate::sim::solver::Budget::default().min_mean_step;
    if dt < min {
        return Err(CliError::BadArgument(format!(
            "{what} {}: shorter than the solver's smallest useful step, {} s (every output time ends a step)",
            shown(dt),
            shown(min)
        )));
    }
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

/// Makes sure `out` is a directory to write into; whether it was created here.
fn output_directory(out: &std::path::Path) -> Result<bool, CliError> {
    let fail = |message: String| CliError::BadArgument(format!("--out {}: {message}", out.display()));
    match std::fs::metadata(out) {
        Ok(m) if m.is_dir() => Ok(false),
        Ok(_) => Err(fail("exists and is not a directory".into())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            std::fs::create_dir_all(out).map_err(|e| fail(format!("cannot create the directory: {e}")))?;
            Ok(true)
        }
        Err(e) => Err(fail(e.to_string())),
    }
}

/// Arguments of `knuckle parameters`.
#[derive(clap::Args, Debug, Clone)]
pub struct ParametersArgs {
    /// Configuration whose spec values to show (long or short).
    #[arg(long, default_value = "long")]
    pub config: String,
}

/// Lists every parameter a simulation takes, by the name `--set` and scenario files use:
/// the spec's (appendix E.1) with the configuration's values, then the drive and
/// controller table, each with its unit, admissible range and meaning.
pub fn parameters_command(args: &ParametersArgs) -> Result<String, CliError> {
    use crate::specs::knuckle_boom;
    let spec = &knuckle_boom::SPEC;
    let cfg = spec.configuration(&args.config).ok_or_else(|| unknown_configuration(spec, &args.config))?;
    let mut out = format!("spec parameters (knuckle_boom, configuration {}):\n", args.config);
    let range = crate::kinematics::range_text;
    for (p, v) in spec.parameters.iter().zip(cfg.values) {
        out.push_str(&format!(
            "  {:<12} {:>14} {:<9} {:<18} {}\n",
            p.name,
            format!("{v}"),
            p.unit,
            range(p.range),
            p.description
        ));
    }
    out.push_str("drive and controller parameters:\n");
    for p in &crate::sim::parameters::DRIVE_PARAMETERS {
        out.push_str(&format!(
            "  {:<12} {:>14} {:<9} {:<18} {}\n",
            p.name,
            format!("{}", p.default),
            p.unit,
            range(p.range),
            p.description
        ));
    }
    Ok(out)
}

/// Arguments of `knuckle sweep`.
#[derive(clap::Args, Debug, Clone)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `merge OUT SHARD_DIR...`: join the shards of a sweep.
    #[command(subcommand)]
    pub merge: Option<SweepCommand>,
    /// A built-in study (`knuckle studies` lists them) or a study file (.toml).
    #[arg(required = true)]
    pub study: Option<String>,
    /// Arm configuration, replacing the study's (long or short).
    #[arg(long)]
    pub config: Option<String>,
    /// Override a spec parameter (SI units), for example --set h=0.5; repeatable;
    /// applied after the study's `[parameters]` (a varied parameter keeps its values).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Directory for the CSV (created if missing).
    #[arg(long, default_value = "out")]
    pub out: std::path::PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Compute only the K-th of N equal parts of the points (1-based K), into
    /// NAME.shard-K-of-N.csv; `knuckle sweep merge` joins them.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// No progress report on standard error.
    #[arg(long)]
    pub quiet: bool,
    /// Write a Slurm batch script instead of sweeping: a job array of `--shards` tasks,
    /// each running its shard, and a merge job that waits for them all and writes
    /// OUT/NAME.csv. Submit it with `sbatch FILE`.
    #[arg(long, value_name = "FILE", conflicts_with = "shard")]
    pub emit_sbatch: Option<std::path::PathBuf>,
    /// Number of shards (array tasks) of `--emit-sbatch`, at most the study's points.
    #[arg(long, value_name = "N", default_value_t = 4, requires = "emit_sbatch")]
    pub shards: usize,
    /// Refuse a study of more points than this, before anything is made (its CSV and
    /// figures are held in memory: about 300 bytes a point).
    #[arg(long, value_name = "N", default_value_t = crate::study::DEFAULT_MAX_POINTS)]
    pub max_points: usize,
    /// The adaptive solver of a scenario study's runs.
    #[command(flatten)]
    pub solver: SolverArgs,
}

/// The subcommands of `knuckle sweep`.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum SweepCommand {
    /// Join the shard files of one sweep (NAME.shard-K-of-N.csv, every K) found in
    /// the SHARD_DIRs into OUT/NAME.csv, the file a single run writes.
    Merge {
        /// Directory for the merged CSV (created if missing).
        out: std::path::PathBuf,
        /// Directories holding the shards.
        #[arg(required = true)]
        shard_dirs: Vec<std::path::PathBuf>,
    },
}

/// Lists the built-in studies, a line each.
pub fn studies_command() -> String {
    crate::study::Study::list().iter().map(|(name, description)| format!("{name:<14} {description}\n")).collect()
}

/// Parses `K/N` of `--shard`.
fn parse_shard(text: &str) -> Result<(usize, usize), CliError> {
    let bad = || CliError::BadArgument(format!("--shard {text}: expected K/N with 1 <= K <= N, for example 2/4"));
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Runs `knuckle sweep`: the study's points (or a shard of them) into `--out`, and the
/// summary line; or `knuckle sweep merge`.
pub fn sweep_command(args: &SweepArgs) -> Result<String, CliError> {
    use crate::study::sweep::{merge, sweep, Progress, SweepOptions};
    use crate::study::Study;
    if let Some(SweepCommand::Merge { out, shard_dirs }) = &args.merge {
        let (name, csv) = merge(shard_dirs).map_err(CliError::Sweep)?;
        let created = output_directory(out)?;
        let path = out.join(format!("{name}.csv"));
        if let Err(e) = crate::io::atomic::check_target(&path) {
            if created {
                let _ = std::fs::remove_dir(out);
            }
            return Err(CliError::Sweep(e.to_string()));
        }
        let written = crate::io::atomic::write_atomically(&path, |w| w.write_all(csv.as_bytes()));
        if written.is_err() && created {
            let _ = std::fs::remove_dir(out);
        }
        written.map_err(|e| CliError::Sweep(e.to_string()))?;
        let rows = csv.lines().count().saturating_sub(1);
        return Ok(format!("merged {} shard directories: {rows} points\nwrote {}\n", shard_dirs.len(), path.display()));
    }
    let given = args.study.as_deref().expect("clap requires a study without a subcommand");
    let path = std::path::Path::new(given);
    let mut study = if names_a_file(given, |n| Study::built_in(n).is_some()) {
        Study::read_limited(path, args.max_points)?
    } else {
        Study::built_in(given).ok_or_else(|| CliError::UnknownStudy {
            name: given.into(),
            known: Study::list().into_iter().map(|(n, _)| n).collect::<Vec<_>>().join(", "),
        })?
    };
    if let Some(c) = &args.config {
        let configuration = crate::specs::knuckle_boom::Configuration::from_name(c)
            .ok_or_else(|| unknown_configuration(&crate::specs::knuckle_boom::SPEC, c))?;
        study.configurations = vec![configuration];
    }
    if study.point_count() > args.max_points {
        return Err(CliError::BadArgument(format!(
            "{}: {} points, more than --max-points {}",
            study.name,
            study.point_count(),
            args.max_points
        )));
    }
    let overrides = study_overrides(&mut study, &args.set)?;
    if args.solver.any() {
        let Some(scenario) = study.scenario.as_mut() else {
            return Err(CliError::BadArgument(format!(
                "--method, --rtol, --atol and --atol-rates set the solver of a scenario study's runs; {} is a static study",
                study.name
            )));
        };
        scenario.solver = args.solver.over(scenario.solver)?;
    }
    // Every point admissible with the overrides and the solver's options, before
    // anything runs or is written.
    study.check(&overrides).map_err(CliError::Sweep)?;
    if let Some(file) = &args.emit_sbatch {
        return emit_sbatch(args, given, &study, file);
    }
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if let Some((k, n)) = shard {
        if n > study.point_count() {
            return Err(CliError::BadArgument(format!(
                "--shard {k}/{n}: more shards than the study's {} points",
                study.point_count()
            )));
        }
    }
    let progress = if args.quiet {
        Progress::Quiet
    } else if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        Progress::Bar
    } else {
        Progress::Lines
    };
    let created = output_directory(&args.out)?;
    let targets = crate::study::sweep::output_paths(&study, &args.out, shard);
    if let Err(e) = targets.iter().try_for_each(|p| crate::io::atomic::check_target(p)) {
        if created {
            let _ = std::fs::remove_dir(&args.out);
        }
        return Err(CliError::Sweep(e.to_string()));
    }
    let result = match sweep(&study, &overrides, SweepOptions { threads: args.threads, shard, progress }) {
        Ok(r) => r,
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(&args.out);
            }
            return Err(CliError::Sweep(e.to_string()));
        }
    };
    let written = crate::study::sweep::write_outputs(&study, &result, &args.out, shard, &sweep_words(args, &overrides));
    if written.is_err() && created {
        let _ = std::fs::remove_dir(&args.out);
    }
    let paths = written.map_err(|e| CliError::Sweep(e.to_string()))?;
    let wrote = paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" and ");
    Ok(format!("{}\nwrote {wrote}\n", result.summary(&study)))
}

/// The `--set` overrides of a sweep of `study`, checked: a spec parameter (or, for a
/// scenario study, a drive parameter); `m0` sets the study's load (`load_kg`) and its
/// scenario's; a varied parameter is refused (the study gives its values). Nothing is
/// ignored.
fn study_overrides(study: &mut crate::study::Study, sets: &[String]) -> Result<Vec<(String, f64)>, CliError> {
    use crate::study::StudyKind;
    let spec = &crate::specs::knuckle_boom::SPEC;
    let mut overrides = Vec::new();
    for (name, value) in parse_overrides(sets)? {
        let drive = crate::sim::parameters::drive_parameter_index(&name).is_some();
        if spec.parameter_index(&name).is_none() && !drive {
            let known = crate::sim::crane::parameter_names();
            return Err(CliError::UnknownParameter { suggestions: closest(&name, known), name });
        }
        if drive && study.kind == StudyKind::Static {
            return Err(CliError::BadArgument(format!(
                "--set {name}: a drive parameter does not enter the static study {}",
                study.name
            )));
        }
        if let Some(v) = study.vary.iter().find(|v| v.parameter == name || v.tied.contains(&name)) {
            return Err(CliError::BadArgument(format!(
                "--set {name}: {} varies it (with [[vary]] parameter = \"{}\"); it cannot also be fixed",
                study.name, v.parameter
            )));
        }
        if name == "m0" {
            if value < 0.0 {
                return Err(CliError::BadArgument(format!(
                    "--set m0={}: the load must be ≥ 0 kg",
                    crate::naming::number(value)
                )));
            }
            study.load = value;
            if let Some(scenario) = study.scenario.as_mut() {
                scenario.load = value;
            }
            continue;
        }
        overrides.push((name, value));
    }
    Ok(overrides)
}

/// The options of a sweep that change its points, as words: the shards' manifests
/// carry them, and `sweep merge` joins only shards made with the same.
fn sweep_words(args: &SweepArgs, overrides: &[(String, f64)]) -> Vec<String> {
    let mut words = Vec::new();
    if let Some(c) = &args.config {
        words.extend(["--config".to_string(), c.clone()]);
    }
    for (name, value) in parse_overrides(&args.set).unwrap_or_default() {
        if name == "m0" || overrides.iter().any(|(n, _)| *n == name) {
            words.extend(["--set".to_string(), format!("{name}={value:e}")]);
        }
    }
    words.extend(args.solver.words());
    words
}

/// `s` if it can stand in an `#SBATCH` line, which Slurm reads without the shell's
/// quoting: letters, digits and `/ . _ - + , = @ :` only (no white space, quote, `$`,
/// `%`, which Slurm expands in file names, or control character).
fn sbatch_word<'a>(s: &'a str, what: &str) -> Result<&'a str, CliError> {
    let safe = |c: char| c.is_ascii_alphanumeric() || "/._-+,=@:".contains(c);
    if s.is_empty() || !s.chars().all(safe) {
        return Err(CliError::BadArgument(format!(
            "--emit-sbatch: {what} {s:?} has a character an #SBATCH line cannot carry (only letters, digits and \
             / . _ - + , = @ : are allowed there)"
        )));
    }
    Ok(s)
}

/// `s` quoted as one word of a shell command (the shlex crate); a control character
/// (a newline would start a new line of the script) is refused.
fn shell_word(s: &str, what: &str) -> Result<String, CliError> {
    let bad = || CliError::BadArgument(format!("--emit-sbatch: {what} {s:?} has a control character"));
    if s.chars().any(char::is_control) {
        return Err(bad());
    }
    shlex::try_quote(s).map(|q| q.into_owned()).map_err(|_| bad())
}

/// Writes the Slurm script of `knuckle sweep --emit-sbatch`: the study `given` (a
/// built-in name, or its file made absolute) with the same `--config`, `--set`,
/// solver options and `--max-points`, in `--shards` array tasks into `OUT/shards/`,
/// and a merge job (submitted by task 1, dependent on the whole array) into
/// `OUT/NAME.csv`. Every word of a shell line is quoted ([`shell_word`]); what an
/// `#SBATCH` line carries is checked ([`sbatch_word`]). Creates `OUT/slurm/` for the
/// jobs' logs (Slurm does not create an output file's directory), and removes what it
/// created if the script cannot be written.
fn emit_sbatch(
    args: &SweepArgs,
    given: &str,
    study: &crate::study::Study,
    file: &std::path::Path,
) -> Result<String, CliError> {
    let n = args.shards;
    let points = study.point_count();
    if n == 0 || n > points {
        return Err(CliError::BadArgument(format!(
            "--shards {n}: must be 1 to the study's {points} points (Slurm's MaxArraySize, 1001 by default, may \
             bound it further)"
        )));
    }
    let absolute = |p: &std::path::Path| -> Result<std::path::PathBuf, CliError> {
        std::path::absolute(p).map_err(|e| CliError::BadArgument(format!("{}: {e}", p.display())))
    };
    let knuckle = std::env::current_exe().map_err(|e| CliError::Sweep(format!("cannot find this program: {e}")))?;
    let path = std::path::Path::new(given);
    let study_arg = if names_a_file(given, |n| crate::study::Study::built_in(n).is_some()) {
        absolute(path)?.display().to_string()
    } else {
        given.to_string()
    };
    let out = absolute(&args.out)?;
    let logs = out.join("slurm");
    let mut options = Vec::new();
    if let Some(c) = &args.config {
        options.extend(["--config".to_string(), c.clone()]);
    }
    for s in &args.set {
        options.extend(["--set".to_string(), s.clone()]);
    }
    options.extend(args.solver.words());
    options.extend(["--max-points".to_string(), args.max_points.to_string()]);
    let name = sbatch_word(&study.name, "the study's name")?;
    let (out_text, logs_text) = (out.display().to_string(), logs.display().to_string());
    let logs_word = sbatch_word(&logs_text, "the log directory (--out)")?;
    let q_knuckle = shell_word(&knuckle.display().to_string(), "the program's path")?;
    let q_out = shell_word(&out_text, "--out")?;
    let q_shards = shell_word(&format!("{out_text}/shards"), "--out")?;
    let q_logs = shell_word(logs_word, "--out")?;
    let q_study = shell_word(&study_arg, "the study")?;
    let q_file = shell_word(&file.display().to_string(), "the script's path")?;
    let q_options: String =
        options.iter().map(|o| shell_word(o, "an option").map(|w| format!(" {w}"))).collect::<Result<_, _>>()?;
    // The merge job's command: a string that `sbatch --wrap` hands to sh, quoted again.
    let wrap = shell_word(&format!("{q_knuckle} sweep merge {q_out} {q_shards}"), "the merge command")?;
    let script = format!(
        r#"#!/bin/bash
# knuckle sweep {name} on Slurm, written by `knuckle sweep --emit-sbatch`:
# {points} points in {n} shards as a job array; task 1 submits the merge job, which runs
# once every shard has succeeded and writes {name}.csv into the output directory.
# Submit with: sbatch {q_file}
#SBATCH --job-name=knuckle-{name}
#SBATCH --array=1-{n}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --output={logs_word}/shard-%a.out
set -euo pipefail
if [ "$SLURM_ARRAY_TASK_ID" = 1 ]; then
    sbatch --parsable --job-name=knuckle-{name}-merge --dependency="afterok:$SLURM_ARRAY_JOB_ID" \
        --output={q_logs}/merge.out --wrap {wrap} > {q_logs}/merge.jobid
fi
{q_knuckle} sweep {q_study}{q_options} --shard "$SLURM_ARRAY_TASK_ID/{n}" \
    --out {q_shards} --threads "${{SLURM_CPUS_PER_TASK:-1}}" --quiet
"#,
    );
    crate::io::atomic::check_target(file).map_err(|e| CliError::Sweep(e.to_string()))?;
    let created = create_directories(&logs)?;
    let written = crate::io::atomic::write_atomically(file, |w| w.write_all(script.as_bytes()));
    if let Err(e) = written {
        for dir in created.iter().rev() {
            let _ = std::fs::remove_dir(dir);
        }
        return Err(CliError::Sweep(e.to_string()));
    }
    Ok(format!(
        "{name}: {points} points in {n} shards; submit with `sbatch {q_file}`; the merged CSV will be {}\nwrote {}\n",
        out.join(format!("{name}.csv")).display(),
        file.display()
    ))
}

/// Creates `dir` and its missing parents; returns those it created, outermost first,
/// so that a failure later can remove them again.
fn create_directories(dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>, CliError> {
    let missing: Vec<std::path::PathBuf> =
        dir.ancestors().take_while(|d| !d.as_os_str().is_empty() && !d.exists()).map(|d| d.to_path_buf()).collect();
    std::fs::create_dir_all(dir).map_err(|e| CliError::BadArgument(format!("--out {}: {e}", dir.display())))?;
    Ok(missing.into_iter().rev().collect())
}

/// Arguments of `knuckle fmu`.
#[derive(clap::Args, Debug, Clone)]
pub struct FmuArgs {
    /// Configuration the parameters start at (long or short); `configuration` stays a
    /// parameter of the FMU.
    #[arg(long, default_value = "short")]
    pub config: String,
    /// The archive to write.
    #[arg(long, default_value = "knuckle.fmu")]
    pub out: std::path::PathBuf,
    /// The FMU library (default: libknuckle_fmu.so beside this executable, from
    /// `cargo build --release -p knuckle-fmu`).
    #[arg(long)]
    pub library: Option<std::path::PathBuf>,
}

/// `knuckle fmu`: writes the FMI 2.0 co-simulation archive.
pub fn fmu_command(args: &FmuArgs) -> Result<String, CliError> {
    let spec = &crate::specs::knuckle_boom::SPEC;
    let configuration = crate::specs::knuckle_boom::Configuration::from_name(&args.config)
        .ok_or_else(|| unknown_configuration(spec, &args.config))?;
    // The archive's path is checked before the library is read and zipped.
    crate::io::atomic::check_target(&args.out).map_err(|e| CliError::Fmu(e.into()))?;
    let library = args.library.clone().unwrap_or_else(crate::fmi::archive::default_library);
    let size = crate::fmi::archive::write_fmu(configuration, &library, &args.out)?;
    let variables = crate::fmi::variables::variables();
    let count = |c: crate::fmi::variables::Causality| variables.iter().filter(|v| v.causality == c).count();
    use crate::fmi::variables::Causality::*;
    Ok(format!(
        "wrote {} ({:.1} MB): FMI 2.0 co-simulation, model identifier `{}`, GUID {}, parameters at `{}`; {} parameters, \
         {} inputs, {} outputs\n",
        args.out.display(),
        size as f64 / 1e6,
        crate::fmi::MODEL_IDENTIFIER,
        crate::fmi::guid(configuration),
        configuration.name(),
        count(Parameter),
        count(Input),
        count(Output)
    ))
}
