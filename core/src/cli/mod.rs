//! The command-line front end: one file per subcommand ([`kinematics`], [`simulate`],
//! [`sweep`] with [`slurm`], [`fmu`], [`calibrate`], [`listings`]), and here what they share: the error
//! type, `--set` parsing, the solver's options, the output directory and whether an
//! argument names a file or a built-in. Degrees appear only at this interface, labelled.

pub mod calibrate;
pub mod compare;
pub mod fmu;
pub mod kinematics;
pub mod listings;
pub mod replay;
pub mod simulate;
pub mod slurm;
pub mod sweep;

pub use calibrate::{calibrate_command, CalibrateArgs};
pub use compare::{compare_command, CompareArgs};
pub use fmu::{fmu_command, FmuArgs};
pub use kinematics::{kinematics_command, parameter_values, report, KinematicsArgs};
pub use listings::{parameters_command, scenarios_command, studies_command, ParametersArgs};
pub use replay::{replay_command, ReplayArgs};
pub use simulate::{simulate_command, SimulateArgs};
pub use sweep::{sweep_command, SweepArgs, SweepCommand};

use crate::kinematics::{KinematicsError, SpecInfo};
use crate::naming::did_you_mean;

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
    /// A fit that did not converge within its budget: its report (its files are
    /// written, marked as unconverged); the command ends with status 1.
    #[error("the fit did not converge; its files are written and marked as unconverged")]
    NotConverged {
        /// What the command prints.
        report: String,
    },
}

/// The error for a configuration `name` that `spec` does not have, listing its own.
pub(crate) fn unknown_configuration(spec: &SpecInfo, name: &str) -> CliError {
    CliError::UnknownConfiguration {
        spec: spec.name.into(),
        name: name.into(),
        known: spec.configurations.iter().map(|c| c.name).collect::<Vec<_>>().join(", "),
    }
}

/// The options `simulate` and `sweep` share: the arm, the parameter overrides and the
/// output directory.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Arm configuration (long or short), replacing the scenario's or the study's.
    #[arg(long)]
    pub config: Option<String>,
    /// Override a parameter (SI units, appendix E.1 names), for example --set LAGR=30;
    /// repeatable; applied after the file's `[parameters]`. `simulate` takes a list
    /// (--set L2=1.0,1.1,1.2): a run per value (per combination of several lists) and
    /// their comparison. A study refuses a parameter it varies, and a static study a
    /// drive parameter; `m0` sets a study's load.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// A parameter file (`knuckle calibrate` writes one): its `[parameters]` are set
    /// after the scenario's or the study's and before `--set`, and checked as `--set`'s.
    #[arg(long, value_name = "TOML")]
    pub params: Option<std::path::PathBuf>,
    /// Directory for the outputs: CSV, figure, shard manifest (created if missing).
    #[arg(long, default_value = "out")]
    pub out: std::path::PathBuf,
    /// The figure's format: svg, png (300 dpi, 160 mm wide, an A4 page's text column) or
    /// both.
    #[arg(long, value_enum, default_value_t = crate::io::figure::Format::Svg)]
    pub format: crate::io::figure::Format,
}

/// The parameter file `path` of `--params`, read and checked; a warning on standard
/// error if the calibration that wrote it did not converge.
pub fn read_parameter_file(path: &std::path::Path) -> Result<crate::io::parameter_file::ParameterFile, CliError> {
    let file = crate::io::parameter_file::read(path).map_err(|e| CliError::BadArgument(format!("--params {e}")))?;
    if file.converged == Some(false) {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr().lock(),
            "warning: {}: the calibration that wrote it did not converge",
            path.display()
        );
    }
    Ok(file)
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
    pub(crate) fn any(&self) -> bool {
        self.method.is_some() || self.rtol.is_some() || self.atol.is_some() || self.atol_rates.is_some()
    }

    /// `settings` (a scenario's `[solver]`) with these options put over it.
    pub(crate) fn over(
        &self,
        mut settings: crate::scenario::SolverSettings,
    ) -> Result<crate::scenario::SolverSettings, CliError> {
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

/// The run's name, the stem of its files: `--name` (`given`, checked as a file stem), or
/// `stem` with the hash of the `recorded` overrides when there are any.
pub fn run_name(
    given: Option<&str>,
    recorded: &crate::io::manifest::Overrides,
    stem: &str,
) -> Result<String, CliError> {
    files_name(given, || recorded.run_name(stem))
}

/// The stem of a command's files: `--name` (`given`, checked as a file stem), or
/// `default`'s.
pub(crate) fn files_name(given: Option<&str>, default: impl FnOnce() -> String) -> Result<String, CliError> {
    match given {
        Some(n) => {
            crate::scenario::check_name(n).map_err(|why| CliError::BadArgument(format!("--name: {why}")))?;
            Ok(n.to_string())
        }
        None => Ok(default()),
    }
}

/// Parses `--set NAME=VALUE` arguments into (name, value) pairs.
pub fn parse_overrides(sets: &[String]) -> Result<Vec<(String, f64)>, CliError> {
    sets.iter()
        .map(|s| {
            let (name, value) =
                s.split_once('=').ok_or_else(|| CliError::BadArgument(format!("--set `{s}`: expected NAME=VALUE")))?;
            if value.contains(',') {
                return Err(CliError::BadArgument(format!(
                    "--set {s}: a list of values is for `simulate`, which runs and compares each; a study \
                     varies a parameter with [[vary]]"
                )));
            }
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
pub(crate) fn names_a_file(given: &str, built_in: impl Fn(&str) -> bool) -> bool {
    given.ends_with(".toml") || given.contains('/') || (!built_in(given) && std::path::Path::new(given).is_file())
}

/// Makes sure `out` is a directory to write into; whether it was created here.
pub(crate) fn output_directory(out: &std::path::Path) -> Result<bool, CliError> {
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
