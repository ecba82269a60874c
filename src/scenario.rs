//! Built-in test scenarios of the thesis (chapter 7) and their runs: initial pose, load,
//! set-point signals and end condition; a run records every observation and writes a
//! CSV whose column names carry their units, atomically (temporary file, then rename).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::Vector3;

use crate::simulator::{Crane, CraneModel, Observation, SetPoints, SimulationError};
use crate::solver::{integrate_adaptive, SolverError, Tolerances};

/// How a scenario's run ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EndCondition {
    /// When link `0` (lower) or `1` (upper) reaches its upper stop, or at the time limit [s].
    UpperStop(usize, f64),
    /// At a fixed time [s].
    Time(f64),
}

/// The set-point signals of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Signal {
    /// Constant set-points from t = 0.
    Step(SetPoints),
    /// Set-points from `start` to `end` [s], zero otherwise.
    Pulse {
        /// The set-points during the pulse.
        set_points: SetPoints,
        /// Start [s].
        start: f64,
        /// End [s].
        end: f64,
    },
}

impl Signal {
    /// The set-points at time `t` [s].
    pub fn at(&self, t: f64) -> SetPoints {
        match *self {
            Signal::Step(s) => s,
            Signal::Pulse { set_points, start, end } => {
                if (start..end).contains(&t) {
                    set_points
                } else {
                    SetPoints::default()
                }
            }
        }
    }
}

/// A test scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    /// Name, as `knuckle simulate` takes it.
    pub name: &'static str,
    /// One line saying what it is.
    pub description: &'static str,
    /// Arm configuration (`long` or `short`).
    pub configuration: &'static str,
    /// Load at the tip [kg].
    pub load: f64,
    /// Initial pose θ1, θ2, θ3 [deg].
    pub initial_pose_deg: [f64; 3],
    /// Set-points.
    pub signal: Signal,
    /// End of the run.
    pub end: EndCondition,
}

const FULL_LOWER: SetPoints = SetPoints { lower: 1.0, upper: 0.0, slew: 0.0 };
const FULL_UPPER: SetPoints = SetPoints { lower: 0.0, upper: 1.0, slew: 0.0 };
const FULL_SLEW: SetPoints = SetPoints { lower: 0.0, upper: 0.0, slew: 1.0 };

/// The built-in scenarios.
pub const SCENARIOS: &[Scenario] = &[
    Scenario {
        name: "lab-test-1",
        description: "section 7.3: short arm, 16 kg, full power on the lower actuator until its upper stop",
        configuration: "short",
        load: 16.0,
        initial_pose_deg: [0.0, 30.2, -90.5],
        signal: Signal::Step(FULL_LOWER),
        end: EndCondition::UpperStop(0, 15.0),
    },
    Scenario {
        name: "lab-test-2",
        description: "section 7.4: short arm, 16 kg, full power on the upper actuator until its upper stop",
        configuration: "short",
        load: 16.0,
        initial_pose_deg: [0.0, 30.2, -90.5],
        signal: Signal::Step(FULL_UPPER),
        end: EndCondition::UpperStop(1, 15.0),
    },
    Scenario {
        name: "lab-test-3",
        description: "section 7.5: short arm, 16 kg, base pulse 0 -> 100 % at 0 s and back to 0 at 2.1 s",
        configuration: "short",
        load: 16.0,
        initial_pose_deg: [0.0, 45.0, -45.0],
        signal: Signal::Pulse { set_points: FULL_SLEW, start: 0.0, end: 2.1 },
        end: EndCondition::Time(5.0),
    },
];

/// A scenario by name.
pub fn scenario(name: &str) -> Option<&'static Scenario> {
    SCENARIOS.iter().find(|s| s.name == name)
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The model could not be built or evaluated.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// The solver stopped.
    #[error(transparent)]
    Solver(#[from] SolverError<SimulationError>),
    /// The output could not be written.
    #[error("cannot write {path}: {source}")]
    Output {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// One recorded instant.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// Time [s].
    pub t: f64,
    /// Everything observed.
    pub observation: Observation,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct Run {
    /// The samples, at the solver's steps.
    pub samples: Vec<Sample>,
    /// Wall time of the integration [s].
    pub wall_seconds: f64,
}

impl Run {
    /// Simulated time [s].
    pub fn simulated_seconds(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t) - self.samples.first().map_or(0.0, |s| s.t)
    }
}

/// Runs `scenario` on `model` (built from the scenario's configuration and load, with
/// any overrides applied by the caller).
pub fn run(scenario: &Scenario, model: &CraneModel) -> Result<Run, RunError> {
    let signal = scenario.signal;
    let q0 = Vector3::from(scenario.initial_pose_deg.map(f64::to_radians));
    let x0 = model.initial_state(q0);
    let mut probe = Crane::new(model, |t| signal.at(t));
    let mut sim = Crane::new(model, |t| signal.at(t));
    let (t_end, stop_link) = match scenario.end {
        EndCondition::UpperStop(link, limit) => (limit, Some(link)),
        EndCondition::Time(t) => (t, None),
    };
    let mut samples = Vec::new();
    let mut failure = None;
    let clock = Instant::now();
    integrate_adaptive(&mut sim, 0.0, x0, t_end, Tolerances { relative: 1e-6, absolute: 1e-9 }, |t, x| {
        match probe.observe(t, x) {
            Ok((observation, _)) => {
                samples.push(Sample { t, observation });
                !stop_link.is_some_and(|l| observation.stops[l].at_upper_stop)
            }
            Err(e) => {
                failure = Some(e);
                false
            }
        }
    })?;
    let wall_seconds = clock.elapsed().as_secs_f64();
    if let Some(e) = failure {
        return Err(e.into());
    }
    Ok(Run { samples, wall_seconds })
}

/// The CSV header: every column carries its unit.
pub const CSV_COLUMNS: &[&str] = &[
    "time_s",
    "theta1_rad",
    "theta2_rad",
    "theta3_rad",
    "theta1_dot_rad_s",
    "theta2_dot_rad_s",
    "theta3_dot_rad_s",
    "theta1_ddot_rad_s2",
    "theta2_ddot_rad_s2",
    "theta3_ddot_rad_s2",
    "lower_actuator_length_m",
    "upper_actuator_length_m",
    "lower_actuator_rate_m_s",
    "upper_actuator_rate_m_s",
    "lower_actuator_force_N",
    "upper_actuator_force_N",
    "lower_thread_force_N",
    "upper_thread_force_N",
    "slew_torque_Nm",
    "lower_motor_voltage_V",
    "upper_motor_voltage_V",
    "slew_motor_voltage_V",
    "lower_motor_current_A",
    "upper_motor_current_A",
    "slew_motor_current_A",
    "lower_motor_speed_rad_s",
    "upper_motor_speed_rad_s",
    "slew_motor_speed_rad_s",
    "lower_set_point_1",
    "upper_set_point_1",
    "slew_set_point_1",
    "lower_stop_low_1",
    "lower_stop_high_1",
    "upper_stop_low_1",
    "upper_stop_high_1",
    "tip_x_m",
    "tip_y_m",
    "tip_z_m",
    "tip_vx_m_s",
    "tip_vy_m_s",
    "tip_vz_m_s",
];

/// Writes the run as CSV to `path`, through a temporary file renamed into place.
pub fn write_csv(run: &Run, path: &Path) -> Result<(), RunError> {
    let tmp = path.with_extension("csv.tmp");
    let wrap = |source| RunError::Output { path: path.to_path_buf(), source };
    let result = (|| -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        writeln!(w, "{}", CSV_COLUMNS.join(","))?;
        for s in &run.samples {
            let o = &s.observation;
            let flag = |b: bool| if b { 1.0 } else { 0.0 };
            let row: Vec<f64> = [s.t]
                .into_iter()
                .chain(o.q.iter().copied())
                .chain(o.q_dot.iter().copied())
                .chain(o.q_ddot.iter().copied())
                .chain(o.link_lengths)
                .chain(o.link_rates)
                .chain(o.link_forces)
                .chain(o.thread_forces)
                .chain([o.slew_torque])
                .chain(o.voltages)
                .chain(o.currents)
                .chain(o.motor_speeds)
                .chain(o.set_points)
                .chain([
                    flag(o.stops[0].at_lower_stop),
                    flag(o.stops[0].at_upper_stop),
                    flag(o.stops[1].at_lower_stop),
                    flag(o.stops[1].at_upper_stop),
                ])
                .chain(o.tip.iter().copied())
                .chain(o.tip_velocity.iter().copied())
                .collect();
            debug_assert_eq!(row.len(), CSV_COLUMNS.len());
            let text: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
            writeln!(w, "{}", text.join(","))?;
        }
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(wrap)
}

/// The one-line summary of a run: simulated and wall time, real-time factor and the
/// scenario's key figures.
pub fn summary(scenario: &Scenario, run: &Run) -> String {
    let simulated = run.simulated_seconds();
    let mut line = format!(
        "{}: simulated {simulated:.3} s in {:.3} s wall ({:.0}x real time), {} steps",
        scenario.name,
        run.wall_seconds,
        simulated / run.wall_seconds.max(1e-12),
        run.samples.len()
    );
    let peak =
        |f: &dyn Fn(&Observation) -> f64| run.samples.iter().map(|s| f(&s.observation).abs()).fold(0.0, f64::max);
    match scenario.end {
        EndCondition::UpperStop(link, _) => {
            if let Some(travel) = travel_time(run, link) {
                line.push_str(&format!("; travel {travel:.3} s"));
            } else {
                line.push_str("; the upper stop was not reached");
            }
            line.push_str(&format!(
                "; peak arm acceleration {:.1} deg/s^2; peak motor current {:.2} A",
                peak(&|o| o.q_ddot[1 + link]).to_degrees(),
                peak(&|o| o.currents[link])
            ));
        }
        EndCondition::Time(_) => {
            let last = run.samples.last().map_or(0.0, |s| s.observation.q[0]);
            line.push_str(&format!(
                "; peak slew rate {:.1} deg/s; final theta1 {:.1} deg; peak slew current {:.2} A",
                peak(&|o| o.q_dot[0]).to_degrees(),
                last.to_degrees(),
                peak(&|o| o.currents[2])
            ));
        }
    }
    line
}

/// Travel time of `link` [s]: from leaving its start length by 0.5 mm to its upper stop.
pub fn travel_time(run: &Run, link: usize) -> Option<f64> {
    let start = run.samples.first()?.observation.link_lengths[link];
    let left = run.samples.iter().find(|s| s.observation.link_lengths[link] >= start + 0.5e-3)?.t;
    let stop = run.samples.iter().find(|s| s.observation.stops[link].at_upper_stop)?.t;
    Some(stop - left)
}
