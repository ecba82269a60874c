//! One FMU instance in safe Rust: the FMI 2 co-simulation state machine (instantiated →
//! initialization → stepping → terminated, and reset), parameters and inputs by value
//! reference, the simulation built at the end of initialization, `doStep` as one
//! [`Simulation::advance_to`], outputs observed lazily at the communication point, and
//! saved states. The C functions of the `knuckle-fmu` crate are a thin layer over this;
//! every message the importer should see is queued in [`Instance::messages`].//!
//! Files: this one holds the instance and its state machine, `parameters.rs` the
//! parameters as set and the model built from them, `stepping.rs` the steps, the
//! outputs and the saved states.

mod parameters;
mod stepping;

use parameters::Parameters;

use nalgebra::Vector3;

use crate::control::compensation::CompensationMode;
use crate::fmi::state::{SavedState, StateError};
use crate::fmi::variables::{start, variable, variables, Causality, RigidValue, Role, Start, Type};
use crate::io::outputs::outputs;
use crate::scenario::run::{record, Sample};
use crate::scenario::signal::Signal;
use crate::scenario::SolverSettings;
use crate::sea::mru::MotionSample;
use crate::sim::base::{base_load, BaseLoad};
use crate::sim::crane::{CraneModel, ExternalBase, MotorCommand};
use crate::sim::hoist::{HoistCommand, HoistStart};
use crate::sim::parameters::{DriveValues, DRIVE_PARAMETERS};
use crate::sim::simulation::{Simulation, HOIST_TOLERANCES, TOLERANCES};
use crate::sim::solver::Tolerances;
use crate::sim::topology::Motor;
use crate::spec::Configuration;

/// Severity of a message to the importer (FMI 2 status).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// `fmi2OK`.
    Ok,
    /// `fmi2Warning`.
    Warning,
    /// `fmi2Discard`.
    Discard,
    /// `fmi2Error`.
    Error,
    /// `fmi2Fatal`.
    Fatal,
}

/// A refused call: its status and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    /// `Error` (the instance may go on after a reset) or `Discard`.
    pub status: Status,
    /// Why, for the log.
    pub message: String,
}

/// What a call returns: the status of a call that went through (OK or Warning), or why
/// it was refused.
pub type Outcome = Result<Status, Refusal>;

fn refuse(message: impl Into<String>) -> Refusal {
    Refusal { status: Status::Error, message: message.into() }
}

/// Where an instance is in the FMI 2 co-simulation state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// After `fmi2Instantiate` or `fmi2Reset`: parameters may be set.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Stepping.
    Stepping,
    /// After `fmi2Terminate`.
    Terminated,
    /// A step failed: only reset, free, and getting values are allowed.
    Failed,
}

/// The importer's inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// `craneSetPoint1`, by [`Motor::index`].
    pub set_point1: [f64; 3],
    /// `craneSetPoint2`, by [`Motor::index`].
    pub set_point2: [f64; 3],
    /// `winchSetPoint`.
    pub winch: f64,
    /// `tipForce` \[N\].
    pub tip_force: [f64; 3],
    /// `vesselPosition`, `vesselVelocity`, `vesselAcceleration` \[m, rad; per s; per s²\].
    pub vessel: [[f64; 6]; 3],
    /// `mruPosition`, `mruVelocity`, `mruAcceleration` \[m; per s; per s²\].
    pub mru: [[f64; 3]; 3],
}

impl Inputs {
    /// Every input at its start value, 0.
    pub const ZERO: Inputs = Inputs {
        set_point1: [0.0; 3],
        set_point2: [0.0; 3],
        winch: 0.0,
        tip_force: [0.0; 3],
        vessel: [[0.0; 6]; 3],
        mru: [[0.0; 3]; 3],
    };

    /// The motion reference unit's sample of the `mru*` inputs, with the attitude and
    /// its rates from `vesselPosition` and `vesselVelocity`.
    pub(crate) fn mru_sample(&self) -> MotionSample {
        let [position, velocity, acceleration] = self.mru.map(Vector3::from);
        let angles = |d: usize| Vector3::new(self.vessel[d][3], self.vessel[d][4], self.vessel[d][5]);
        MotionSample { position, velocity, acceleration, attitude: angles(0), attitude_rate: angles(1) }
    }

    /// The vessel's motion at `t0` as the base's ([`ExternalBase`]).
    pub(crate) fn base_motion(&self, t0: f64) -> ExternalBase {
        ExternalBase { t0, motion: self.vessel.map(nalgebra::Vector6::from) }
    }

    /// The set-point the speed controller of motor `m` gets: the two channels summed and
    /// clamped to −1..1.
    pub fn set_point(&self, m: usize) -> f64 {
        (self.set_point1[m] + self.set_point2[m]).clamp(-1.0, 1.0)
    }

    /// The motors' commands: the set-points, or the arms' compensation.
    pub(crate) fn commands(&self, compensation: CompensationMode) -> [MotorCommand; 3] {
        std::array::from_fn(|m| {
            if compensation.arms() {
                MotorCommand::Compensation
            } else {
                MotorCommand::constant(self.set_point(m))
            }
        })
    }

    /// The hoist's command: the set-point, or the winch's compensation holding the load
    /// at `load_origin` \[m\].
    pub(crate) fn hoist_command(&self, compensation: CompensationMode, load_origin: f64) -> HoistCommand {
        if compensation.winch() {
            use crate::control::compensation::{load_hold, HEAVE_GAINS};
            let position = load_hold(HEAVE_GAINS, load_origin);
            return HoistCommand { position: Some(position), compensation: true, ..HoistCommand::hold() };
        }
        HoistCommand {
            set_point: Signal::Step { value: self.winch.clamp(-1.0, 1.0), start: 0.0 },
            ..HoistCommand::hold()
        }
    }
}
/// What is observed at the communication point, each part when first asked for.
#[derive(Debug, Clone)]
struct Observed {
    sample: Sample,
    /// Whether `sample.tip_acceleration` is evaluated (it costs a second kinematics).
    tip_acceleration: bool,
    base: Option<BaseLoad>,
}

/// A running simulation with the inputs it runs with.
struct Running {
    model: CraneModel,
    /// What compensates the vessel's motion, and the load's height it holds \[m\].
    compensation: parameters::Compensation,
    load_origin: f64,
    simulation: Simulation,
    /// The inputs the simulation's commands were last set from.
    applied: Inputs,
    observed: Option<Observed>,
    /// Room for the state and its derivative when observing (no allocation per step).
    scratch: [Vec<f64>; 2],
}

/// What an output needs evaluated beyond the state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Need {
    /// The observation of the state (every output).
    Observation,
    /// And the tip's acceleration (`tip_a*`).
    TipAcceleration,
    /// And the base load (`craneForce`, `craneMoment`).
    BaseLoad,
}

/// One FMU instance.
pub struct Instance {
    /// The importer's name for it.
    pub name: String,
    configuration: Configuration,
    phase: Phase,
    parameters: Parameters,
    inputs: Inputs,
    start_time: f64,
    stop_time: Option<f64>,
    running: Option<Running>,
    /// Messages for the importer's logger, oldest first: the C layer drains them.
    pub messages: Vec<(Status, String)>,
}

/// The time tolerance of `doStep`'s contiguity check \[s\]: a communication point may
/// differ from the time reached by rounding of the importer's sums.
fn time_tolerance(t: f64) -> f64 {
    1e-9 * t.abs().max(1.0)
}

impl Instance {
    /// A new instance whose parameters start at `configuration`'s values (the
    /// configuration of the `modelDescription.xml` it was built with).
    pub fn new(name: &str, configuration: Configuration) -> Instance {
        Instance {
            name: name.into(),
            configuration,
            phase: Phase::Instantiated,
            parameters: Parameters::start(configuration),
            inputs: Inputs::ZERO,
            start_time: 0.0,
            stop_time: None,
            running: None,
            messages: Vec::new(),
        }
    }

    /// Where it is in the state machine.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The communication point reached \[s\].
    pub fn time(&self) -> f64 {
        self.running.as_ref().map_or(self.start_time, |r| r.simulation.time())
    }

    /// The simulation, once initialized.
    pub fn simulation(&self) -> Option<&Simulation> {
        self.running.as_ref().map(|r| &r.simulation)
    }

    /// Refuses `call` (named only when refused: no formatting on the way through) outside
    /// the `allowed` phases.
    fn expect(&self, allowed: &[Phase], call: impl std::fmt::Display) -> Result<(), Refusal> {
        let now = match self.phase {
            _ if allowed.contains(&self.phase) => return Ok(()),
            Phase::Instantiated => "before initialization (fmi2EnterInitializationMode)",
            Phase::Initialization => "in initialization mode (fmi2ExitInitializationMode first)",
            Phase::Stepping => "after initialization",
            Phase::Terminated => "after fmi2Terminate",
            Phase::Failed => "after a failed step (fmi2Reset to start again)",
        };
        Err(refuse(format!("{call} is not allowed {now}")))
    }

    /// Refuses setting parameter `name` after initialization.
    fn expect_parameter_settable(&self, name: &str) -> Result<(), Refusal> {
        self.expect(&[Phase::Instantiated, Phase::Initialization], format_args!("setting parameter `{name}`"))
            .map_err(|r| refuse(format!("{}: parameters are fixed after initialization", r.message)))
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Outcome {
        self.expect(&[Phase::Instantiated], "fmi2SetupExperiment")?;
        if !start_time.is_finite() {
            return Err(refuse(format!("fmi2SetupExperiment: start time {start_time} is not finite")));
        }
        self.start_time = start_time;
        self.stop_time = stop_time;
        Ok(Status::Ok)
    }

    /// The tolerance of `fmi2SetupExperiment`: the solver's relative tolerance, unless
    /// the parameter `relativeTolerance` was set.
    pub fn default_tolerance(&mut self, tolerance: f64) -> Outcome {
        self.expect(&[Phase::Instantiated], "fmi2SetupExperiment")?;
        let vr = crate::fmi::variables::by_name("relativeTolerance").expect("in the table").value_reference;
        if !self.parameters.set[vr as usize] {
            let tolerance = SolverSettings::relative(tolerance, "fmi2SetupExperiment: tolerance").map_err(refuse)?;
            self.parameters.tolerances[0] = tolerance;
        }
        Ok(Status::Ok)
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Outcome {
        self.expect(&[Phase::Instantiated], "fmi2EnterInitializationMode")?;
        self.phase = Phase::Initialization;
        Ok(Status::Ok)
    }

    /// `fmi2ExitInitializationMode`: builds the model and the simulation, from rest at
    /// the initial pose (with the wire hanging at rest, as `knuckle simulate` starts).
    pub fn exit_initialization(&mut self) -> Outcome {
        self.expect(&[Phase::Initialization], "fmi2ExitInitializationMode")?;
        self.build()?;
        self.phase = Phase::Stepping;
        Ok(Status::Ok)
    }

    fn build(&mut self) -> Result<(), Refusal> {
        if self.running.is_some() {
            return Ok(());
        }
        let base_motion = self.inputs.base_motion(self.start_time);
        let (model, tolerances, hoist, compensation) = self.parameters.model(&base_motion).map_err(refuse)?;
        let q0 = Vector3::from(self.parameters.initial_pose);
        let x0 = match (&hoist, &model.base) {
            (None, None) => model.initial_state(q0).as_slice().to_vec(),
            (h, _) => model
                .initial_full_state(q0, h.as_ref().unwrap_or(&HoistStart::NONE))
                .map_err(|e| refuse(e.to_string()))?,
        };
        let mode = compensation.mode;
        let load_origin = model.hoist.map_or(f64::NAN, |h| h.load_height(&x0[crate::sim::STATE_DIM..]));
        let mut crane = crate::sim::Crane::new(&model, self.inputs.commands(mode));
        crane.external_base = base_motion;
        crane.hoist_command = self.inputs.hoist_command(mode, load_origin);
        crane.tip_force = Vector3::from(self.inputs.tip_force);
        if compensation.mru_inputs {
            crane.external_mru = Some(self.inputs.mru_sample());
        }
        if mode.arms() {
            let axes = mode.default_arm_axes();
            crane
                .compensate_arms(axes, crate::control::compensation::ARM_GAIN, self.start_time, &x0)
                .map_err(|e| refuse(format!("compensationMode = \"{}\": {e}", mode.name())))?;
        }
        let simulation = Simulation::from_state(crane, self.start_time, &x0, tolerances);
        let scratch = [vec![0.0; x0.len()], vec![0.0; x0.len()]];
        self.running = Some(Running {
            model,
            compensation,
            load_origin,
            simulation,
            applied: self.inputs,
            observed: None,
            scratch,
        });
        Ok(())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Outcome {
        self.expect(&[Phase::Stepping, Phase::Failed], "fmi2Terminate")?;
        self.phase = Phase::Terminated;
        Ok(Status::Ok)
    }

    /// `fmi2Reset`: back to the state after instantiation, every variable at its start.
    pub fn reset(&mut self) -> Outcome {
        *self =
            Instance { messages: std::mem::take(&mut self.messages), ..Instance::new(&self.name, self.configuration) };
        Ok(Status::Ok)
    }

    /// `fmi2SetReal` of one value.
    pub fn set_real(&mut self, vr: u32, value: f64) -> Outcome {
        let v = variable(vr)
            .filter(|v| v.kind == Type::Real)
            .ok_or_else(|| refuse(format!("no Real variable with value reference {vr}")))?;
        match v.causality {
            Causality::Output => Err(refuse(format!("`{}` is an output: it cannot be set", v.name))),
            Causality::Parameter => {
                self.expect_parameter_settable(&v.name)?;
                if !value.is_finite() {
                    return Err(refuse(format!("`{}` = {value}: not a finite number", v.name)));
                }
                self.parameters.set_real(v.role, value);
                self.parameters.set[vr as usize] = true;
                self.running = None;
                Ok(Status::Ok)
            }
            Causality::Input => {
                self.expect(
                    &[Phase::Instantiated, Phase::Initialization, Phase::Stepping],
                    format_args!("setting `{}`", v.name),
                )?;
                if !value.is_finite() {
                    return Err(refuse(format!("`{}` = {value}: not a finite number", v.name)));
                }
                let mut status = Status::Ok;
                let mut clamp = |x: f64| {
                    if x.abs() > 1.0 {
                        status = Status::Warning;
                        self.messages.push((
                            Status::Warning,
                            format!("`{}` = {x} is outside [-1, 1]: clamped to {}", v.name, x.clamp(-1.0, 1.0)),
                        ));
                    }
                    x.clamp(-1.0, 1.0)
                };
                match v.role {
                    Role::SetPoint1(m) => self.inputs.set_point1[m] = clamp(value),
                    Role::SetPoint2(m) => self.inputs.set_point2[m] = clamp(value),
                    Role::WinchSetPoint => self.inputs.winch = clamp(value),
                    Role::TipForce(i) => self.inputs.tip_force[i] = value,
                    Role::VesselMotion(d, i) => self.inputs.vessel[d][i] = value,
                    Role::MruMotion(d, i) => self.inputs.mru[d][i] = value,
                    _ => unreachable!("an input"),
                }
                Ok(status)
            }
        }
    }

    /// `fmi2SetString` of one value.
    pub fn set_string(&mut self, vr: u32, value: &str) -> Outcome {
        let v = variable(vr)
            .filter(|v| v.kind == Type::String)
            .ok_or_else(|| refuse(format!("no String variable with value reference {vr}")))?;
        self.expect_parameter_settable(&v.name)?;
        self.parameters.set_string(v.role, value.to_string());
        self.running = None;
        Ok(Status::Ok)
    }

    /// `fmi2GetString` of one value.
    pub fn get_string(&self, vr: u32) -> Result<String, Refusal> {
        let v = variable(vr)
            .filter(|v| v.kind == Type::String)
            .ok_or_else(|| refuse(format!("no String variable with value reference {vr}")))?;
        Ok(match v.role {
            Role::Configuration => self.parameters.configuration.clone(),
            Role::LoadKind => self.parameters.load_kind.clone(),
            Role::BaseMotion => self.parameters.base_motion.clone(),
            Role::CompensationMode => self.parameters.compensation.clone(),
            Role::MruSource => self.parameters.mru_source.clone(),
            _ => unreachable!("a string parameter"),
        })
    }

    /// Puts inputs that changed into the simulation (a new solver segment from the time
    /// reached; unchanged inputs keep the running one).
    fn apply_inputs(&mut self) -> Result<(), Refusal> {
        let inputs = self.inputs;
        let Some(r) = self.running.as_mut() else { return Ok(()) };
        let failed = |e: crate::sim::simulation::AdvanceError| refuse(format!("applying the inputs failed: {e}"));
        let mode = r.compensation.mode;
        for m in Motor::ALL {
            let i = m.index();
            if r.applied.set_point(i) != inputs.set_point(i) && !mode.arms() {
                r.simulation.set_command(m, MotorCommand::constant(inputs.set_point(i))).map_err(failed)?;
            }
        }
        if r.applied.winch != inputs.winch && !mode.winch() {
            r.simulation.set_hoist_command(inputs.hoist_command(mode, r.load_origin)).map_err(failed)?;
        }
        let mru_changed = r.applied.mru != inputs.mru || r.applied.vessel != inputs.vessel;
        if r.compensation.mru_inputs && mru_changed {
            r.simulation.set_mru(Some(inputs.mru_sample())).map_err(failed)?;
        }
        if r.applied.tip_force != inputs.tip_force {
            r.simulation.set_tip_force(Vector3::from(inputs.tip_force)).map_err(failed)?;
        }
        if r.applied.vessel != inputs.vessel && r.model.base.is_some() {
            let t = r.simulation.time();
            r.simulation.set_base_motion(inputs.base_motion(t)).map_err(failed)?;
        }
        if r.applied != inputs {
            r.observed = None;
        }
        r.applied = inputs;
        Ok(())
    }
}
