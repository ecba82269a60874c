//! A run's manifest, `NAME.json` beside its CSV and figure and published with them: what
//! produced the files (knuckle's version, the spec and the scenario file with their
//! SHA-256, the configuration), every option the command line changed, the solver's
//! settings and statistics, the summary's figures with their units, each output file
//! with its SHA-256, and the wall time. `simulate --json` prints the same document. SI
//! units throughout; the names are the output table's and the parameters' own.

use serde::{Deserialize, Serialize};

/// The frames and orders every output follows, as a manifest states them.
pub const CONVENTIONS: &str = "docs/conventions.md: SI units; world frame z up, origin on the slew axis in the \
     slewing ring's plane, the arm along +y at theta1 = 0, theta1 anticlockwise seen from above, theta2 raising the \
     lower arm, theta3 relative to it; motors lower, upper, slew; actuators lower, upper";

/// The manifest of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunManifest {
    /// The version of knuckle that ran it.
    pub knuckle: String,
    /// The frames and orders the files follow ([`CONVENTIONS`]).
    pub conventions: String,
    /// The run's name: the stem of its files.
    pub run: String,
    /// The kinematics spec.
    pub spec: FileRef,
    /// The scenario (`file` is `built-in` for a built-in one).
    pub scenario: FileRef,
    /// The arm configuration it ran.
    pub configuration: String,
    /// What the command line changed, in its own words.
    pub overrides: Overrides,
    /// The solver's settings and counts.
    pub solver: SolverRecord,
    /// The summary's figures.
    pub summary: Vec<Figure>,
    /// The files written beside the manifest.
    pub outputs: Vec<OutputFile>,
    /// Wall time of the run \[s\].
    pub wall_seconds: f64,
    /// The crane at sea: its vessel, database, spec, base and sea (absent on the floor).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sea: Option<SeaRecord>,
}

/// What a run at sea was run on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeaRecord {
    /// The crane-at-sea spec (`knuckle_boom_at_sea`).
    pub spec: FileRef,
    /// The vessel file.
    pub vessel: FileRef,
    /// Its hydrodynamic database (`file` as the vessel file names it).
    pub database: FileRef,
    /// How the base moved: `floating`, `prescribed`, `raos` or `inputs`.
    pub base: String,
    /// The sea state, as its parameters (`calm`; `regular H 0.05 m, T 2.8 s, 90 deg`; ...).
    pub waves: String,
}

impl SeaRecord {
    /// The record of `model`'s base, if it has one.
    pub fn of(model: &crate::sim::CraneModel) -> Option<SeaRecord> {
        use crate::sea::waves::Waves;
        use crate::sim::crane::BaseMotion;
        let base = model.base.as_ref()?;
        let v = &base.platform.vessel;
        let info = crate::spec::at_sea().info;
        let n = crate::naming::number;
        Some(SeaRecord {
            spec: FileRef { name: info.name.into(), file: info.file.into(), sha256: info.sha256.into() },
            vessel: FileRef { name: "vessel".into(), file: v.file.clone(), sha256: v.sha256.clone() },
            database: FileRef {
                name: "database".into(),
                file: v.database_file.0.clone(),
                sha256: v.database_file.1.clone(),
            },
            base: match base.motion {
                BaseMotion::Floating => "floating",
                BaseMotion::Prescribed(_) => "prescribed",
                BaseMotion::Response => "raos",
                BaseMotion::External => "inputs",
            }
            .into(),
            waves: match &base.platform.waves {
                Waves::Calm => "calm".into(),
                Waves::Regular { height, period, heading } => {
                    format!("regular H {} m, T {} s, {} deg", n(*height), n(*period), n(heading.to_degrees()))
                }
                Waves::Jonswap { hs, tp, gamma, heading, components, seed } => format!(
                    "jonswap Hs {} m, Tp {} s, gamma {}, {} deg, {components} components, seed {seed}",
                    n(*hs),
                    n(*tp),
                    n(*gamma),
                    n(heading.to_degrees())
                ),
            },
        })
    }
}

/// A file that went into a run, by name, path and content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileRef {
    /// Its name (the spec's module name, the scenario's name).
    pub name: String,
    /// Where it was read from.
    pub file: String,
    /// The SHA-256 of its text, in hex.
    pub sha256: String,
}

/// The options of the command line that change a run. Empty when it ran as its file says.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Overrides {
    /// `--config`.
    pub config: Option<String>,
    /// `--set`, in command-line order.
    pub set: Vec<ParameterValue>,
    /// `--output-interval` \[s\].
    pub output_interval_s: Option<f64>,
    /// `--method`, `--rtol`, `--atol`, `--atol-rates`, as given.
    pub solver: Vec<String>,
}

impl Overrides {
    /// The overrides `--config config`, `--set` `set` (each with its parameter's unit),
    /// `--output-interval output_interval_s` and the solver's options `solver` (as words,
    /// option and value: `--rtol`, `1e-7`).
    pub fn new(config: Option<&str>, set: &[(String, f64)], output_interval_s: Option<f64>, solver: &[String]) -> Self {
        let unit = |name: &str| crate::sim::parameters::parameter_unit(name).unwrap_or("");
        Overrides {
            config: config.map(str::to_string),
            set: set
                .iter()
                .map(|(name, value)| ParameterValue { name: name.clone(), value: *value, unit: unit(name).into() })
                .collect(),
            output_interval_s,
            solver: solver.chunks(2).map(|w| w.join(" ")).collect(),
        }
    }

    /// Whether nothing was overridden.
    pub fn is_empty(&self) -> bool {
        self.config.is_none() && self.set.is_empty() && self.output_interval_s.is_none() && self.solver.is_empty()
    }

    /// The overrides as one line of `NAME = VALUE UNIT` items, as the figure's title
    /// block shows them (empty when there are none).
    pub fn text(&self) -> String {
        let number = crate::naming::number;
        let mut items: Vec<String> = self.config.iter().map(|c| format!("configuration {c}")).collect();
        items.extend(self.set.iter().map(|p| assignment(&p.name, p.value, &p.unit)));
        items.extend(self.output_interval_s.map(|dt| format!("output interval {} s", number(dt))));
        items.extend(self.solver.iter().cloned());
        items.join(", ")
    }

    /// The run name for `stem` with these overrides: `stem` itself without any, else
    /// `stem-` and the first 8 hex digits of the SHA-256 of the overrides' JSON, so that
    /// runs of other overrides land beside each other and the same overrides on the same
    /// name.
    pub fn run_name(&self, stem: &str) -> String {
        if self.is_empty() {
            return stem.into();
        }
        let text = serde_json::to_string(self).expect("JSON of strings and numbers");
        format!("{stem}-{}", &crate::io::sha256_hex(text.as_bytes())[..8])
    }
}

/// `NAME = VALUE UNIT`, as titles and legends show a parameter's value (no unit where it
/// is `1` or empty).
pub fn assignment(name: &str, value: f64, unit: &str) -> String {
    let v = crate::naming::number(value);
    match unit {
        "" | "1" => format!("{name} = {v}"),
        unit => format!("{name} = {v} {unit}"),
    }
}

/// A parameter's value with its unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterValue {
    /// Its name (appendix E.1's).
    pub name: String,
    /// Its value \[SI\].
    pub value: f64,
    /// Its unit.
    pub unit: String,
}

/// The solver's settings and what it did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverRecord {
    /// The implicit method.
    pub method: String,
    /// Relative tolerance.
    pub relative_tolerance: f64,
    /// Absolute tolerance of the positions and angles (and of every state without
    /// `absolute_tolerance_rates`).
    pub absolute_tolerance: f64,
    /// Absolute tolerance of the other states.
    pub absolute_tolerance_rates: Option<f64>,
    /// Accepted steps.
    pub steps: u64,
    /// Steps the error test rejected.
    pub rejected_steps: u64,
    /// Segments (starts of the method).
    pub segments: u64,
    /// Right-hand sides, those of the Jacobians included.
    pub right_hand_sides: u64,
    /// Of them, the Jacobians'.
    pub jacobian_evaluations: u64,
    /// Factorizations of the Newton matrix.
    pub factorizations: u64,
    /// Newton iterations.
    pub newton_iterations: u64,
    /// Newton solves that did not converge.
    pub newton_failures: u64,
}

impl SolverRecord {
    /// The record of a run with `tolerances` and statistics `s`.
    pub fn new(tolerances: &crate::sim::solver::Tolerances, s: &crate::sim::solver::SolverStatistics) -> SolverRecord {
        SolverRecord {
            method: tolerances.method.name().into(),
            relative_tolerance: tolerances.relative,
            absolute_tolerance: tolerances.absolute,
            absolute_tolerance_rates: tolerances.absolute_rates,
            steps: s.steps,
            rejected_steps: s.rejected_steps,
            segments: s.segments,
            right_hand_sides: s.right_hand_sides,
            jacobian_evaluations: s.jacobian_evaluations,
            factorizations: s.factorizations,
            newton_iterations: s.newton_iterations,
            newton_failures: s.newton_failures,
        }
    }
}

/// One of the summary's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// What it is (`travel_time`, `peak_lower_motor_current`, ...).
    pub name: String,
    /// Its value \[SI\].
    pub value: f64,
    /// Its unit.
    pub unit: String,
}

/// A file of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutputFile {
    /// Its name, beside the manifest.
    pub file: String,
    /// Its size \[bytes\].
    pub bytes: u64,
    /// The SHA-256 of its content, in hex.
    pub sha256: String,
}

impl RunManifest {
    /// The manifest of the run `name` of `scenario` on `model` with the command line's
    /// `recorded` overrides: its statistics `stats`, its summary's figures `summary` and
    /// its files `outputs`.
    pub fn new(
        name: &str,
        scenario: &crate::scenario::Scenario,
        model: &crate::sim::CraneModel,
        recorded: &Overrides,
        stats: &crate::scenario::run::RunStats,
        summary: Vec<Figure>,
        outputs: Vec<OutputFile>,
    ) -> RunManifest {
        RunManifest {
            knuckle: env!("CARGO_PKG_VERSION").into(),
            conventions: CONVENTIONS.into(),
            run: name.into(),
            spec: spec_ref(),
            scenario: FileRef {
                name: scenario.name.clone(),
                file: scenario.file.clone(),
                sha256: scenario.sha256.clone(),
            },
            configuration: model.configuration.name().into(),
            overrides: recorded.clone(),
            solver: SolverRecord::new(&stats.tolerances, &stats.solver),
            summary,
            outputs,
            wall_seconds: stats.wall_seconds,
            sea: SeaRecord::of(model),
        }
    }

    /// The manifest as pretty JSON with a final newline (the file's and `--json`'s text).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("JSON of strings and numbers") + "\n"
    }
}

/// The manifest of a whole sweep, `NAME.json` beside its CSV and figure (a shard's is
/// [`crate::study::merge::ShardManifest`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepManifest {
    /// The version of knuckle that ran it.
    pub knuckle: String,
    /// The frames and orders the files follow ([`CONVENTIONS`]).
    pub conventions: String,
    /// The study's name: the stem of its files.
    pub run: String,
    /// The kinematics spec.
    pub spec: FileRef,
    /// The study file (`studies/NAME.toml` for a built-in one).
    pub study: FileRef,
    /// The configurations it swept.
    pub configurations: Vec<String>,
    /// What the command line changed.
    pub overrides: Overrides,
    /// Points computed.
    pub points: usize,
    /// Points that failed.
    pub failed_points: usize,
    /// Points outside the actuators' strokes.
    pub points_outside_the_strokes: usize,
    /// A scenario study's solver: its runs' tolerances and their counts summed over the
    /// points (absent for a static study, which solves no equations of motion in time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverRecord>,
    /// The summary's figures: the peak actuator forces of each curve, the highest tip.
    pub summary: Vec<Figure>,
    /// The files written beside the manifest.
    pub outputs: Vec<OutputFile>,
    /// Wall time of the sweep \[s\].
    pub wall_seconds: f64,
}

impl SweepManifest {
    /// The manifest as pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("JSON of strings and numbers") + "\n"
    }
}

/// The crane spec as a manifest names it.
pub fn spec_ref() -> FileRef {
    let info = crate::spec::crane().info;
    FileRef { name: info.name.into(), file: info.file.into(), sha256: info.sha256.into() }
}
