//! Runs of a [`Scenario`]: one advance of a [`Simulation`] to the scenario's end (or
//! its stop switch), the observation of every recorded state, and the key figures
//! (travel time, RMS tracking error). What a run writes is [`crate::io`]'s.

use std::time::Instant;

use nalgebra::Vector3;

use crate::io::atomic::WriteError;
use crate::scenario::{Scenario, ScenarioError, StopAt};
use crate::sim::crane::{Crane, CraneModel, Observation, SimulationError};
use crate::sim::layout::StateVector;
use crate::sim::simulation::{AdvanceError, Simulation};

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario does not fit the model.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The model could not be evaluated.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// The solver stopped: the right-hand side failed, the state diverged or the
    /// solver gave up.
    #[error(transparent)]
    Solver(#[from] AdvanceError),
    /// The output could not be written.
    #[error(transparent)]
    Output(#[from] WriteError),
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
    let mut sim = Simulation::new(model.clone(), commands, Vector3::from(scenario.initial_pose));
    let mut states = Vec::new();
    let stop_at = scenario.stop_at;
    let clock = Instant::now();
    sim.advance_observed(scenario.duration, |crane, t, x| {
        let discrete = crane.discrete_state();
        states.push((t, *x, discrete));
        !stop_at.is_some_and(|s| discrete.modes.is_some_and(|m| stop_flag(&m, s)))
    })?;
    let wall_seconds = clock.elapsed().as_secs_f64();
    let mut crane = sim.crane_mut();
    let mut samples = Vec::with_capacity(states.len());
    for (t, x, discrete) in &states {
        crane.set_discrete_state(*discrete);
        samples.push(record(&mut crane, *t, x)?);
    }
    Ok(Run { samples, wall_seconds })
}

fn stop_flag(stops: &[crate::control::limit_switches::StopSignals; 2], stop: StopAt) -> bool {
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
