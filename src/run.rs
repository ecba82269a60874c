//! Runs of a [`Scenario`]: the adaptive integration with its events, the observation of
//! every recorded state, the key figures (travel time, RMS tracking error), the CSV whose
//! column names carry their units and the one-line summary. Files are written
//! atomically: a temporary file, then a rename.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::Vector3;

use crate::scenario::{MotorPlan, Scenario, ScenarioError, StopAt};
use crate::simulator::{Crane, CraneModel, Observation, SimulationError, StateVector};
use crate::solver::{integrate_hybrid, SolverError, Tolerances};

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario does not fit the model.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The model could not be evaluated.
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
    /// Time \[s\].
    pub t: f64,
    /// Everything observed.
    pub observation: Observation,
    /// Tip acceleration [m/s²].
    pub tip_acceleration: Vector3<f64>,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct Run {
    /// The samples: start, every solver step, every breakpoint and event.
    pub samples: Vec<Sample>,
    /// Wall time of the integration \[s\].
    pub wall_seconds: f64,
}

impl Run {
    /// Simulated time \[s\].
    pub fn simulated_seconds(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t) - self.samples.first().map_or(0.0, |s| s.t)
    }
}

/// The initial state of `scenario`.
pub fn initial_state(scenario: &Scenario, model: &CraneModel) -> StateVector {
    model.initial_state(Vector3::from(scenario.initial_pose))
}

/// Runs `scenario` on `model` (from [`Scenario::model`]) with the adaptive solver.
/// The wall time counts the integration; the observations of the recorded states are
/// computed after it.
pub fn run(scenario: &Scenario, model: &CraneModel) -> Result<Run, RunError> {
    let commands = scenario.commands(model)?;
    let mut crane = Crane::new(model, commands);
    let x0 = initial_state(scenario, model);
    let mut states = Vec::new();
    let stop_at = scenario.stop_at;
    let clock = Instant::now();
    integrate_hybrid(
        &mut crane,
        0.0,
        x0,
        scenario.duration,
        Tolerances { relative: 1e-6, absolute: 1e-6 },
        |crane, t, x| {
            let discrete = crane.discrete_state();
            states.push((t, *x, discrete));
            !stop_at.is_some_and(|s| discrete.modes.is_some_and(|m| stop_flag(&m, s)))
        },
    )?;
    let wall_seconds = clock.elapsed().as_secs_f64();
    let mut samples = Vec::with_capacity(states.len());
    for (t, x, discrete) in &states {
        crane.set_discrete_state(*discrete);
        samples.push(record(&mut crane, *t, x)?);
    }
    Ok(Run { samples, wall_seconds })
}

fn stop_flag(stops: &[crate::limit_switches::StopSignals; 2], stop: StopAt) -> bool {
    if stop.upper {
        stops[stop.link].at_upper_stop
    } else {
        stops[stop.link].at_lower_stop
    }
}

/// Whether `stop` has tripped in `o`.
pub fn stop_reached(o: &Observation, stop: StopAt) -> bool {
    stop_flag(&o.stops, stop)
}

/// Observes `(t, x)` on `crane` as one sample.
pub fn record(crane: &mut Crane, t: f64, x: &StateVector) -> Result<Sample, SimulationError> {
    let (observation, tip_acceleration) = crane.observe_with_tip_acceleration(t, x)?;
    Ok(Sample { t, observation, tip_acceleration })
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
    "tip_ax_m_s2",
    "tip_ay_m_s2",
    "tip_az_m_s2",
    "lower_reference_m",
    "upper_reference_m",
    "slew_reference_m",
    "lower_tracking_error_m",
    "upper_tracking_error_m",
    "slew_tracking_error_m",
];

/// The values of one CSV row, in [`CSV_COLUMNS`] order (NaN where a motor has no
/// position controller).
pub fn csv_row(s: &Sample) -> Vec<f64> {
    let o = &s.observation;
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    [s.t]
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
        .chain(s.tip_acceleration.iter().copied())
        .chain(o.references)
        .chain(o.tracking_errors)
        .collect()
}

/// Writes `contents` to `path` through a temporary file in the same directory, renamed
/// into place: a reader never sees a partial file, and a failure leaves none.
pub fn write_atomically(
    path: &Path,
    contents: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), RunError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let result = (|| -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        contents(&mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|source| RunError::Output { path: path.to_path_buf(), source })
}

/// Writes the run as CSV to `path`, atomically.
pub fn write_csv(run: &Run, path: &Path) -> Result<(), RunError> {
    write_atomically(path, |w| {
        writeln!(w, "{}", CSV_COLUMNS.join(","))?;
        for s in &run.samples {
            let row = csv_row(s);
            debug_assert_eq!(row.len(), CSV_COLUMNS.len());
            let text: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
            writeln!(w, "{}", text.join(","))?;
        }
        Ok(())
    })
}

/// RMS tracking error of `motor`'s position controller over `t ≥ from` \[m\], weighting
/// each sample by its step (trapezoidal rule over the solver's non-uniform steps).
pub fn rms_tracking_error(run: &Run, motor: usize, from: f64) -> Option<f64> {
    let mut sum = 0.0;
    let mut span = 0.0;
    for w in run.samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.t < from {
            continue;
        }
        let (ea, eb) = (a.observation.tracking_errors[motor], b.observation.tracking_errors[motor]);
        if !(ea.is_finite() && eb.is_finite()) {
            return None;
        }
        let h = b.t - a.t;
        sum += 0.5 * h * (ea * ea + eb * eb);
        span += h;
    }
    (span > 0.0).then(|| (sum / span).sqrt())
}

/// The one-line summary of a run: simulated and wall time, real-time factor and the
/// scenario's key figures (travel time, RMS tracking error, peaks).
pub fn summary(scenario: &Scenario, run: &Run) -> String {
    let simulated = run.simulated_seconds();
    let mut line = format!(
        "{}: simulated {simulated:.3} s in {:.4} s of integration ({:.0}x real time), {} samples",
        scenario.name,
        run.wall_seconds,
        simulated / run.wall_seconds.max(1e-12),
        run.samples.len()
    );
    let peak = |f: &dyn Fn(&Sample) -> f64| run.samples.iter().map(|s| f(s).abs()).fold(0.0, f64::max);
    if let Some(stop) = scenario.stop_at {
        match travel_time(run, stop) {
            Some(travel) => line.push_str(&format!("; travel {travel:.3} s")),
            None => line.push_str("; the stop was not reached"),
        }
    }
    for (d, plan) in scenario.motors.iter().enumerate() {
        if let MotorPlan::Track { quantity, reference, .. } = plan {
            let from = reference.start() + reference.period();
            if let Some(rms) = rms_tracking_error(run, d, from) {
                line.push_str(&format!(
                    "; RMS {} error after the first period {:.1} mm",
                    quantity.name().replace('_', "-"),
                    rms * 1e3
                ));
            }
        }
    }
    line.push_str(&format!(
        "; peak accelerations lower/upper arm {:.1}/{:.1} deg/s^2; peak slew rate {:.1} deg/s; peak currents {:.2}/{:.2}/{:.2} A",
        peak(&|s| s.observation.q_ddot[1]).to_degrees(),
        peak(&|s| s.observation.q_ddot[2]).to_degrees(),
        peak(&|s| s.observation.q_dot[0]).to_degrees(),
        peak(&|s| s.observation.currents[0]),
        peak(&|s| s.observation.currents[1]),
        peak(&|s| s.observation.currents[2]),
    ));
    line
}

/// Travel time \[s\]: from when the stopping link leaves its start length by 0.5 mm
/// (interpolated linearly between samples) to when `stop` trips (an event, so a sample).
pub fn travel_time(run: &Run, stop: StopAt) -> Option<f64> {
    let link = stop.link;
    let length = |s: &Sample| s.observation.link_lengths[link];
    let start = length(run.samples.first()?);
    let moved = |s: &Sample| (length(s) - start).abs();
    let i = run.samples.iter().position(|s| moved(s) >= 0.5e-3)?;
    let left = match i {
        0 => run.samples[0].t,
        _ => {
            let (a, b) = (&run.samples[i - 1], &run.samples[i]);
            a.t + (0.5e-3 - moved(a)) / (moved(b) - moved(a)) * (b.t - a.t)
        }
    };
    let tripped = run.samples.iter().find(|s| stop_reached(&s.observation, stop))?.t;
    Some(tripped - left)
}
