//! Runs of a [`Scenario`]: a [`Simulation`] advanced to the scenario's end (or its stop
//! switch), each recorded state observed as it is reached and handed to a sink (the
//! CSV streams rows to its file, so memory stays flat however long the run), an
//! optional fixed output interval, a budget that stops a stalled run naming its
//! stiffest state, and the key figures (travel time, RMS tracking error). What a run
//! writes is [`crate::io`]'s.

use std::time::Instant;

use nalgebra::Vector3;

use crate::io::atomic::WriteError;
use crate::mechanics::wire::WireShape;
use crate::scenario::{Scenario, ScenarioError, StopAt};
use crate::sim::crane::{Crane, CraneModel, Observation, SimulationError};
use crate::sim::simulation::{AdvanceError, Simulation};
use crate::sim::solver::{RowGrid, Sampled, SolverError, SolverStatistics, Tolerances};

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
    /// The run stalled: its steps collapsed (see [`crate::sim::solver::Budget`]).
    #[error("{source}; the stiffest state there is {state} (time constant {time_constant:.2e} s)")]
    Stalled {
        /// The solver's report.
        source: AdvanceError,
        /// The stiffest state, `part.state`.
        state: String,
        /// Its time constant \[s\].
        time_constant: f64,
    },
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

/// A finished run, every sample in memory (for the library and the tests; the CLI
/// streams, [`run_streamed`]).
#[derive(Debug, Clone)]
pub struct Run {
    /// The samples: start, every solver step, every breakpoint and event.
    pub samples: Vec<Sample>,
    /// Wall time of the run, integration and observation \[s\].
    pub wall_seconds: f64,
}

impl Run {
    /// Simulated time \[s\].
    pub fn simulated_seconds(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t) - self.samples.first().map_or(0.0, |s| s.t)
    }
}

/// How a run records.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunOptions {
    /// Record at this fixed interval \[s\] (and at every event) instead of at every
    /// solver step.
    pub output_interval: Option<f64>,
    /// Report progress on stderr (simulated time, rate).
    pub progress: ProgressReport,
}

pub use crate::io::progress::ProgressReport;

/// The measured cost of runs on the wire: (elements `NWE`, wall seconds per simulated
/// second) of `pendulum-release` (6 s) on this project's 2-core machine, which took
/// 0.30, 2.5 and 15.7 s with 20, 40 and 80 elements and did not end within 600 s with
/// 160 (more steps, and Newton matrices that grow with the wire). An estimate of the
/// order only, and a lower bound from 160 elements on.
const WIRE_COST: [(f64, f64); 4] = [(20.0, 0.05), (40.0, 0.42), (80.0, 2.6), (160.0, 100.0)];

/// A rough estimate of the wall time of `scenario` on `model` \[s\] where it could be
/// long: a load on a wire of more than 20 elements, interpolated in `WIRE_COST` (pendulum-release measured) on
/// logarithmic scales (beyond 160 elements along its last segment); `None` for the rigid
/// load and short wires, whose runs take well under a second per simulated second.
pub fn estimated_wall_seconds(scenario: &Scenario, model: &CraneModel) -> Option<f64> {
    scenario.hoist.as_ref()?;
    let elements = model.get("NWE")?;
    if elements <= WIRE_COST[0].0 {
        return None;
    }
    let segment = WIRE_COST.windows(2).find(|w| elements <= w[1].0).unwrap_or(&WIRE_COST[2..]);
    let ((n0, c0), (n1, c1)) = (segment[0], segment[1]);
    let exponent = (c1 / c0).ln() / (n1 / n0).ln();
    Some(scenario.duration * c0 * (elements / n0).powf(exponent))
}

/// What a streamed run reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunStats {
    /// Samples handed to the sink.
    pub samples: usize,
    /// Simulated time \[s\].
    pub simulated_seconds: f64,
    /// Wall time \[s\].
    pub wall_seconds: f64,
    /// Solver steps.
    pub steps: u64,
    /// The solver's method and tolerances.
    pub tolerances: Tolerances,
    /// What the solver did.
    pub solver: SolverStatistics,
}

/// The initial state of `scenario` on `model` (from [`Scenario::model`], which has
/// checked the pose): the crane's, then the hoist's if the load hangs on the wire.
pub fn initial_state(scenario: &Scenario, model: &CraneModel) -> Vec<f64> {
    let q = Vector3::from(scenario.initial_pose);
    match &scenario.hoist {
        None => model.initial_state(q).as_slice().to_vec(),
        Some(h) => model.initial_full_state(q, &h.start(model)).expect("the model's pose is checked"),
    }
}

/// Runs `scenario` on `model` (from [`Scenario::model`]), the rows its CSV would hold in
/// memory: at the scenario's `output_interval_s` if it sets one (and at the start and
/// the stop switches' events), else at every solver step.
pub fn run(scenario: &Scenario, model: &CraneModel) -> Result<Run, RunError> {
    let mut samples = Vec::new();
    let options = RunOptions { output_interval: scenario.output_interval, ..RunOptions::default() };
    let stats = run_streamed(scenario, model, options, |s, recorded| {
        if recorded.is_row() {
            samples.push(*s);
        }
        Ok(())
    })?;
    Ok(Run { samples, wall_seconds: stats.wall_seconds })
}

/// What a sample handed to a run's sink is to its outputs. Without an output interval
/// every sample is both; with one the solver's instants feed the summary and the
/// figure (no peak between rows is lost) and the rows the CSV.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Recorded {
    /// A solver instant (the start, a step, a breakpoint or an event) that is also a row.
    StepAndRow,
    /// A solver instant between the rows of an output interval.
    Step,
    /// A row at an output interval's time, from the solver's dense output.
    Row,
}

impl Recorded {
    /// Whether the sample is a row of the CSV.
    pub fn is_row(self) -> bool {
        self != Recorded::Step
    }

    /// Whether the sample is one of the solver's instants.
    pub fn is_step(self) -> bool {
        self != Recorded::Row
    }
}

/// Runs `scenario` on `model`, handing each sample to `sink` as it is made, with what
/// it is ([`Recorded`]): at the start, after every solver step, at every breakpoint and
/// event, and with an `output_interval` at its times besides (interpolated between the
/// steps, which the rows do not change), until the end or the stop switch. A sink's
/// error ends the run.
pub fn run_streamed(
    scenario: &Scenario,
    model: &CraneModel,
    options: RunOptions,
    mut sink: impl FnMut(&Sample, Recorded) -> Result<(), WriteError>,
) -> Result<RunStats, RunError> {
    run_streamed_inner(scenario, model, options, false, |s, recorded, _| sink(s, recorded))
}

/// [`run_streamed`], and with each row the wire's shape (its nodes and elements,
/// [`WireShape`]) where the load hangs on the wire: `None` for the other samples and
/// without a wire. The shape's room is reused from row to row.
pub fn run_streamed_with_wire(
    scenario: &Scenario,
    model: &CraneModel,
    options: RunOptions,
    sink: impl FnMut(&Sample, Recorded, Option<&WireShape>) -> Result<(), WriteError>,
) -> Result<RunStats, RunError> {
    run_streamed_inner(scenario, model, options, true, sink)
}

/// The run of [`run_streamed`], the wire's shape made for the rows if `with_wire`.
fn run_streamed_inner(
    scenario: &Scenario,
    model: &CraneModel,
    options: RunOptions,
    with_wire: bool,
    mut sink: impl FnMut(&Sample, Recorded, Option<&WireShape>) -> Result<(), WriteError>,
) -> Result<RunStats, RunError> {
    let mut sim = scenario.simulation(model)?;
    let mut shape = WireShape::default();
    let stop_at = scenario.stop_at;
    let clock = Instant::now();
    let mut progress = Progress::new(&scenario.name, scenario.duration, options.progress);
    let mut failure: Option<RunError> = None;
    let mut count = 0;
    let mut last_modes = None;
    // Records (t, x) on the crane as it stands; false (and the failure kept) on error.
    let mut record_here = |crane: &mut Crane, t: f64, x: &[f64], recorded: Recorded| -> bool {
        let result = record(crane, t, x).map_err(RunError::from).and_then(|s| {
            let wire = with_wire && recorded.is_row() && crane.wire_shape(&s.observation, x, &mut shape);
            Ok(sink(&s, recorded, wire.then_some(&shape))?)
        });
        count += usize::from(result.is_ok() && recorded.is_row());
        result.map_err(|e| failure = Some(e)).is_ok()
    };
    let result = match options.output_interval {
        None => sim.advance_observed(scenario.duration, |crane, t, x| {
            progress.update(t);
            record_here(crane, t, x, Recorded::StepAndRow) && !stopped(crane, stop_at)
        }),
        Some(dt) => sim.advance_sampled(scenario.duration, &mut RowGrid::new(dt), |crane, t, x, sampled| {
            if sampled == Sampled::Row {
                return record_here(crane, t, x, Recorded::Row);
            }
            progress.update(t);
            // The start and the events (a change of the stop modes) are rows too.
            let modes = crane.discrete_state().modes;
            let recorded = if t == 0.0 || modes != last_modes { Recorded::StepAndRow } else { Recorded::Step };
            last_modes = modes;
            record_here(crane, t, x, recorded) && !stopped(crane, stop_at)
        }),
    }
    .map(|_| ());
    progress.finish();
    if let Some(e) = failure {
        return Err(e);
    }
    match result {
        Ok(()) => {}
        Err(source @ SolverError::Budget { .. }) => return Err(stalled(&mut sim, model, source)),
        Err(e) => return Err(e.into()),
    }
    let wall_seconds = clock.elapsed().as_secs_f64();
    Ok(RunStats {
        samples: count,
        simulated_seconds: sim.time(),
        wall_seconds,
        steps: sim.steps(),
        tolerances: sim.tolerances(),
        solver: sim.statistics(),
    })
}

/// The error of a run that went over its budget: where it stalled, with the stiffest
/// state there and its time constant.
fn stalled(sim: &mut Simulation, model: &CraneModel, source: AdvanceError) -> RunError {
    let (t, x) = (sim.time(), sim.state().to_vec());
    let stiffest = sim.crane_mut().stiffest_state(t, &x);
    let names = model.state_names();
    let (state, time_constant) = match stiffest {
        Some((i, tau)) => (names[i].0.clone(), tau),
        None => ("unknown".into(), f64::NAN),
    };
    RunError::Stalled { source, state, time_constant }
}

/// A run's progress on stderr: simulated time and rate, on a terminal every half second
/// of wall time from two seconds on (a quick run prints nothing), on lines every ten.
struct Progress<'a> {
    name: &'a str,
    duration: f64,
    lines: bool,
    shown: crate::io::progress::Progress,
}

impl<'a> Progress<'a> {
    fn new(name: &'a str, duration: f64, report: ProgressReport) -> Self {
        use crate::io::progress::Cadence;
        let cadence = match report {
            ProgressReport::Lines => Cadence::Every { first: 10.0, every: 10.0 },
            _ => Cadence::Every { first: 2.0, every: 0.5 },
        };
        let shown = crate::io::progress::Progress::new(report, cadence);
        Progress { name, duration, lines: report == ProgressReport::Lines, shown }
    }

    fn update(&mut self, t: f64) {
        let (name, duration, lines) = (self.name, self.duration, self.lines);
        self.shown.update(t, |wall, _| {
            // A slow run's rate and time with the digits that still move.
            let rate = t / wall.max(1e-9);
            let (digits, rate_digits) = (if rate < 1.0 { 4 } else { 1 }, if rate < 10.0 { 3 } else { 0 });
            let tail = if lines { format!(", {wall:.0} s of wall time") } else { String::new() };
            format!("{name}: t = {t:.digits$} s of {duration:.1} s ({rate:.rate_digits$}x real time){tail}")
        });
    }

    fn finish(self) {
        self.shown.finish(None);
    }
}

/// Whether the scenario's stop switch `stop_at` (if it has one) has tripped in the
/// crane's stop modes as they stand: the run ends there.
pub fn stopped(crane: &Crane, stop_at: Option<StopAt>) -> bool {
    let modes = crane.discrete_state().modes;
    stop_at.is_some_and(|s| modes.is_some_and(|m| stop_flag(&m, s)))
}

/// Whether `stop` has tripped in the stop modes `stops`.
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
pub fn record(crane: &mut Crane, t: f64, x: &[f64]) -> Result<Sample, SimulationError> {
    let (observation, tip_acceleration) = crane.observe_with_tip_acceleration(t, x)?;
    Ok(Sample { t, observation, tip_acceleration })
}

/// The RMS tracking error of one position controller over `t ≥ from`, fed sample by
/// sample: each interval weighted by its length (trapezoidal rule over the solver's
/// non-uniform steps). NaN errors (no controller) make it undefined.
#[derive(Debug, Clone, Copy)]
pub struct TrackingError {
    motor: usize,
    from: f64,
    previous: Option<(f64, f64)>,
    sum: f64,
    span: f64,
    undefined: bool,
}

impl TrackingError {
    /// The accumulator of `motor`'s controller from time `from` \[s\].
    pub fn new(motor: usize, from: f64) -> Self {
        TrackingError { motor, from, previous: None, sum: 0.0, span: 0.0, undefined: false }
    }

    /// Takes the next sample.
    pub fn add(&mut self, s: &Sample) {
        let e = s.observation.tracking_errors[self.motor];
        if let Some((ta, ea)) = self.previous {
            if ta >= self.from {
                if !(ea.is_finite() && e.is_finite()) {
                    self.undefined = true;
                }
                let h = s.t - ta;
                self.sum += 0.5 * h * (ea * ea + e * e);
                self.span += h;
            }
        }
        self.previous = Some((s.t, e));
    }

    /// The RMS error so far \[m\].
    pub fn value(&self) -> Option<f64> {
        (!self.undefined && self.span > 0.0).then(|| (self.sum / self.span).sqrt())
    }
}

/// RMS tracking error of `motor`'s position controller over `t ≥ from` \[m\] ([`TrackingError`]).
pub fn rms_tracking_error(run: &Run, motor: usize, from: f64) -> Option<f64> {
    let mut acc = TrackingError::new(motor, from);
    run.samples.iter().for_each(|s| acc.add(s));
    acc.value()
}

/// The travel of the link `stop` names, fed sample by sample: when it leaves its start
/// length by 0.5 mm (interpolated linearly between samples) and when `stop` trips (an
/// event, so a sample).
#[derive(Debug, Clone, Copy)]
pub struct Travel {
    stop: StopAt,
    start: Option<f64>,
    previous: Option<(f64, f64)>,
    /// When it left the start by 0.5 mm \[s\].
    pub left: Option<f64>,
    /// When the stop tripped \[s\], and how far the link had moved then \[m\].
    pub tripped: Option<(f64, f64)>,
}

impl Travel {
    /// The travel towards `stop`.
    pub fn new(stop: StopAt) -> Self {
        Travel { stop, start: None, previous: None, left: None, tripped: None }
    }

    /// Takes the next sample.
    pub fn add(&mut self, s: &Sample) {
        let length = s.observation.link_lengths[self.stop.link];
        let start = *self.start.get_or_insert(length);
        let moved = (length - start).abs();
        if self.left.is_none() && moved >= 0.5e-3 {
            self.left = Some(match self.previous {
                None => s.t,
                Some((ta, ma)) => ta + (0.5e-3 - ma) / (moved - ma) * (s.t - ta),
            });
        }
        if self.tripped.is_none() && stop_reached(&s.observation, self.stop) {
            self.tripped = Some((s.t, moved));
        }
        self.previous = Some((s.t, moved));
    }

    /// The travel time \[s\], if the link moved and the stop tripped.
    pub fn time(&self) -> Option<f64> {
        Some(self.tripped?.0 - self.left?)
    }
}

/// Travel time \[s\] towards `stop` ([`Travel`]).
pub fn travel_time(run: &Run, stop: StopAt) -> Option<f64> {
    let mut acc = Travel::new(stop);
    run.samples.iter().for_each(|s| acc.add(s));
    acc.time()
}
