//! One FMU instance in safe Rust: the FMI 2 co-simulation state machine (instantiated →
//! initialization → stepping → terminated, and reset), parameters and inputs by value
//! reference, the simulation built at the end of initialization, `doStep` as one
//! [`Simulation::advance_to`], outputs observed lazily at the communication point, and
//! saved states. The C functions of the `knuckle-fmu` crate are a thin layer over this;
//! every message the importer should see is queued in [`Instance::messages`].

use nalgebra::Vector3;

use crate::fmi::state::{SavedState, StateError};
use crate::fmi::variables::{start, variable, variables, Causality, RigidValue, Role, Start, Type};
use crate::io::outputs::outputs;
use crate::scenario::run::{record, Sample};
use crate::scenario::signal::Signal;
use crate::scenario::SolverSettings;
use crate::sim::base::{base_load, BaseLoad};
use crate::sim::crane::{CraneModel, MotorCommand};
use crate::sim::hoist::{HoistCommand, HoistStart};
use crate::sim::parameters::{DriveValues, DRIVE_PARAMETERS};
use crate::sim::simulation::{Simulation, HOIST_TOLERANCES, TOLERANCES};
use crate::sim::solver::Tolerances;
use crate::sim::topology::Motor;
use crate::specs::knuckle_boom::{self, Configuration};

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
}

impl Inputs {
    /// Every input at its start value, 0.
    pub const ZERO: Inputs = Inputs { set_point1: [0.0; 3], set_point2: [0.0; 3], winch: 0.0, tip_force: [0.0; 3] };

    /// The set-point the speed controller of motor `m` gets: the two channels summed and
    /// clamped to −1..1.
    pub fn set_point(&self, m: usize) -> f64 {
        (self.set_point1[m] + self.set_point2[m]).clamp(-1.0, 1.0)
    }

    pub(crate) fn commands(&self) -> [MotorCommand; 3] {
        std::array::from_fn(|m| MotorCommand::constant(self.set_point(m)))
    }

    pub(crate) fn hoist_command(&self) -> HoistCommand {
        HoistCommand {
            set_point: Signal::Step { value: self.winch.clamp(-1.0, 1.0), start: 0.0 },
            ..HoistCommand::hold()
        }
    }
}

/// The parameters as set (start values until the importer sets them).
#[derive(Debug, Clone, PartialEq)]
struct Parameters {
    configuration: String,
    load_kind: String,
    initial_pose: [f64; 3],
    offset: [f64; 3],
    tolerances: [f64; 2],
    spec: [f64; knuckle_boom::NPARAM],
    drive: [f64; DRIVE_PARAMETERS.len()],
    /// Which spec and drive parameters the importer set (the others follow the
    /// configuration).
    set: Vec<bool>,
}

impl Parameters {
    fn start(configuration: Configuration) -> Parameters {
        let mut p = Parameters {
            configuration: String::new(),
            load_kind: String::new(),
            initial_pose: [0.0; 3],
            offset: [0.0; 3],
            tolerances: [0.0; 2],
            spec: [0.0; knuckle_boom::NPARAM],
            drive: [0.0; DRIVE_PARAMETERS.len()],
            set: vec![false; variables().len()],
        };
        for v in variables().iter().filter(|v| v.causality == Causality::Parameter) {
            match start(v, configuration) {
                Start::Real(r) => p.set_real(v.role, r),
                Start::String(s) => p.set_string(v.role, s),
                _ => {}
            }
        }
        p
    }

    fn set_real(&mut self, role: Role, value: f64) {
        match role {
            Role::InitialAngle(i) => self.initial_pose[i] = value,
            Role::InitialOffset(i) => self.offset[i] = value,
            Role::RelativeTolerance => self.tolerances[0] = value,
            Role::AbsoluteTolerance => self.tolerances[1] = value,
            Role::SpecParameter(i) => self.spec[i] = value,
            Role::DriveParameter(i) => self.drive[i] = value,
            _ => unreachable!("not a real parameter"),
        }
    }

    fn set_string(&mut self, role: Role, value: String) {
        match role {
            Role::Configuration => self.configuration = value,
            Role::LoadKind => self.load_kind = value,
            _ => unreachable!("not a string parameter"),
        }
    }

    fn real(&self, role: Role) -> f64 {
        match role {
            Role::InitialAngle(i) => self.initial_pose[i],
            Role::InitialOffset(i) => self.offset[i],
            Role::RelativeTolerance => self.tolerances[0],
            Role::AbsoluteTolerance => self.tolerances[1],
            Role::SpecParameter(i) => self.spec[i],
            Role::DriveParameter(i) => self.drive[i],
            _ => unreachable!("not a real parameter"),
        }
    }

    /// The model, its tolerances and its hoist start: the configuration's values where
    /// the importer set none, validated once.
    fn model(&self) -> Result<(CraneModel, Tolerances, Option<HoistStart>), String> {
        let configuration = Configuration::from_name(&self.configuration).ok_or_else(|| {
            format!("configuration = \"{}\": no such configuration (known: long, short)", self.configuration)
        })?;
        let wire = match self.load_kind.as_str() {
            "rigid" => false,
            "wire" => true,
            other => return Err(format!("loadKind = \"{other}\": the load is \"rigid\" or \"wire\"")),
        };
        let mut spec: [f64; knuckle_boom::NPARAM] =
            configuration.info().values.try_into().expect("one value per parameter");
        let mut drive = DriveValues::defaults();
        for v in variables() {
            if !self.set[v.value_reference as usize] {
                continue;
            }
            match v.role {
                Role::SpecParameter(i) => spec[i] = self.spec[i],
                Role::DriveParameter(i) => drive.0[i] = self.drive[i],
                _ => {}
            }
        }
        let mut model = CraneModel::from_parameters(configuration, spec, drive);
        model.validate().map_err(|e| e.to_string())?;
        if wire {
            model = model.with_wire().map_err(|e| e.to_string())?;
        }
        let q = Vector3::from(self.initial_pose);
        model.check_pose(q).map_err(|e| {
            format!(
                "initial pose (input_theta1_init, input_theta2_init, input_theta3_init) = ({:.4}, {:.4}, {:.4}) rad: {e}",
                q[0], q[1], q[2]
            )
        })?;
        let default = if wire { HOIST_TOLERANCES } else { TOLERANCES };
        // 0 is knuckle's default; any other value is checked as a scenario file's
        // `[solver]` table checks it.
        let given = |value: f64| (value != 0.0).then_some(value);
        let relative = given(self.tolerances[0]).map(|v| SolverSettings::relative(v, "relativeTolerance"));
        let absolute = given(self.tolerances[1]).map(|v| SolverSettings::absolute(v, "absoluteTolerance"));
        // The default's ratio of the rates' tolerance to the positions' is kept.
        let tolerances = SolverSettings {
            relative_tolerance: relative.transpose()?,
            absolute_tolerance: absolute.transpose()?,
            ..SolverSettings::default()
        }
        .resolve(default);
        let hoist = wire.then(|| HoistStart {
            wire_length: model.get("wire_init").expect("a drive parameter"),
            wire_on_reel: model.get("WireOnReel").expect("a drive parameter"),
            offset: Vector3::from(self.offset),
        });
        Ok((model, tolerances, hoist))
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
        let (model, tolerances, hoist) = self.parameters.model().map_err(refuse)?;
        let q0 = Vector3::from(self.parameters.initial_pose);
        let x0 = match &hoist {
            None => model.initial_state(q0).as_slice().to_vec(),
            Some(h) => model.initial_full_state(q0, h).map_err(|e| refuse(e.to_string()))?,
        };
        let mut crane = crate::sim::Crane::new(&model, self.inputs.commands());
        crane.hoist_command = self.inputs.hoist_command();
        crane.tip_force = Vector3::from(self.inputs.tip_force);
        let simulation = Simulation::from_state(crane, self.start_time, &x0, tolerances);
        let scratch = [vec![0.0; x0.len()], vec![0.0; x0.len()]];
        self.running = Some(Running { model, simulation, applied: self.inputs, observed: None, scratch });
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
            _ => unreachable!("a string parameter"),
        })
    }

    /// Puts inputs that changed into the simulation (a new solver segment from the time
    /// reached; unchanged inputs keep the running one).
    fn apply_inputs(&mut self) -> Result<(), Refusal> {
        let inputs = self.inputs;
        let Some(r) = self.running.as_mut() else { return Ok(()) };
        let failed = |e: crate::sim::simulation::AdvanceError| refuse(format!("applying the inputs failed: {e}"));
        for m in Motor::ALL {
            let i = m.index();
            if r.applied.set_point(i) != inputs.set_point(i) {
                r.simulation.set_command(m, MotorCommand::constant(inputs.set_point(i))).map_err(failed)?;
            }
        }
        if r.applied.winch != inputs.winch {
            r.simulation.set_hoist_command(inputs.hoist_command()).map_err(failed)?;
        }
        if r.applied.tip_force != inputs.tip_force {
            r.simulation.set_tip_force(Vector3::from(inputs.tip_force)).map_err(failed)?;
        }
        if r.applied != inputs {
            r.observed = None;
        }
        r.applied = inputs;
        Ok(())
    }

    /// `fmi2DoStep` from `current` \[s\] over `h` \[s\].
    pub fn do_step(&mut self, current: f64, h: f64) -> Outcome {
        self.expect(&[Phase::Stepping], "fmi2DoStep")?;
        if h.is_nan() || h <= 0.0 || !h.is_finite() {
            return Err(refuse(format!("fmi2DoStep at t = {current} s: the step {h} s is not positive")));
        }
        let reached = self.time();
        if let Some(stop) = self.stop_time.filter(|&stop| current + h > stop + time_tolerance(stop)) {
            return Err(refuse(format!(
                "fmi2DoStep from t = {current} s by {h} s goes beyond the stop time {stop} s given to fmi2SetupExperiment"
            )));
        }
        if (current - reached).abs() > time_tolerance(reached) {
            return Err(refuse(format!(
                "fmi2DoStep at t = {current} s, but the FMU is at t = {reached} s: communication points must be contiguous \
                 (use fmi2SetFMUstate to go back)"
            )));
        }
        self.apply_inputs()?;
        let r = self.running.as_mut().expect("stepping has a simulation");
        r.observed = None;
        let target = current + h;
        let failure = match r.simulation.advance_beyond(target) {
            Err(e) => Some(format!(
                "the step from t = {current} s to {target} s failed at t = {} s: {e}",
                r.simulation.time()
            )),
            Ok(()) if r.simulation.state().iter().any(|v| !v.is_finite()) => {
                Some(format!("the state diverged in the step to t = {target} s"))
            }
            Ok(()) => None,
        };
        match failure {
            Some(message) => {
                self.phase = Phase::Failed;
                Err(refuse(message))
            }
            None => Ok(Status::Ok),
        }
    }

    fn observed(&mut self, need: Need) -> Result<&Observed, Refusal> {
        if self.running.is_none() {
            if self.phase == Phase::Initialization {
                // Initial unknowns: the simulation as it will start.
                self.build()?;
            } else {
                return Err(refuse(format!("outputs are not available in phase {:?}", self.phase)));
            }
        }
        self.apply_inputs()?;
        let r = self.running.as_mut().expect("built above");
        let t = r.simulation.time();
        let cannot = |e: crate::sim::crane::SimulationError| {
            refuse(format!("the outputs at t = {t} s cannot be evaluated: {e}"))
        };
        let [x, dx] = &mut r.scratch;
        let tip_acceleration =
            need == Need::TipAcceleration && !r.observed.as_ref().is_some_and(|o| o.tip_acceleration);
        if r.observed.is_none() || tip_acceleration {
            x.copy_from_slice(r.simulation.state());
        }
        if r.observed.is_none() {
            let observation = r.simulation.crane_mut().observe_full(t, x, dx).map_err(cannot)?;
            let sample = Sample { t, observation, tip_acceleration: Vector3::repeat(f64::NAN) };
            r.observed = Some(Observed { sample, tip_acceleration: false, base: None });
        }
        let tip_force = Vector3::from(r.applied.tip_force);
        let o = r.observed.as_mut().expect("observed above");
        if tip_acceleration {
            o.sample = record(&mut r.simulation.crane_mut(), t, x).map_err(cannot)?;
            o.tip_acceleration = true;
        }
        if need == Need::BaseLoad && o.base.is_none() {
            o.base = Some(
                base_load(&r.model, &o.sample.observation, tip_force)
                    .map_err(|e| refuse(format!("the base load cannot be evaluated: {e}")))?,
            );
        }
        Ok(o)
    }

    /// `fmi2GetReal` of one value.
    pub fn get_real(&mut self, vr: u32) -> Result<f64, Refusal> {
        let v = variable(vr)
            .filter(|v| v.kind == Type::Real)
            .ok_or_else(|| refuse(format!("no Real variable with value reference {vr}")))?;
        match v.causality {
            Causality::Parameter => Ok(self.parameters.real(v.role)),
            Causality::Input => Ok(match v.role {
                Role::SetPoint1(m) => self.inputs.set_point1[m],
                Role::SetPoint2(m) => self.inputs.set_point2[m],
                Role::WinchSetPoint => self.inputs.winch,
                Role::TipForce(i) => self.inputs.tip_force[i],
                _ => unreachable!("an input"),
            }),
            Causality::Output if matches!(v.role, Role::Coordinate(_)) => {
                // A state component: no observation needed.
                let Role::Coordinate(i) = v.role else { unreachable!("matched above") };
                match &self.running {
                    Some(r) => Ok(r.simulation.state()[i]),
                    None => Ok(self.observed(Need::Observation)?.sample.observation.q[i]),
                }
            }
            Causality::Output => {
                let need = match v.role {
                    Role::CraneForce(_) | Role::CraneMoment(_) => Need::BaseLoad,
                    _ if v.needs_tip_acceleration => Need::TipAcceleration,
                    _ => Need::Observation,
                };
                let o = self.observed(need)?;
                let s = &o.sample;
                Ok(match v.role {
                    Role::Column(c) => match (&s.observation.hoist, v.rigid) {
                        (Some(_), _) => outputs()[c].value(s),
                        (None, RigidValue::TipPosition(i)) => s.observation.tip[i],
                        (None, RigidValue::TipVelocity(i)) => s.observation.tip_velocity[i],
                        // The hoist's quantities without a hoist.
                        (None, RigidValue::Own) => {
                            let value = outputs()[c].value(s);
                            if value.is_nan() {
                                0.0
                            } else {
                                value
                            }
                        }
                    },
                    Role::LoadPosition(i) => s.observation.hoist.map_or(s.observation.tip[i], |h| h.load_position[i]),
                    Role::CraneForce(i) => o.base.expect("asked for").force[i],
                    Role::CraneMoment(i) => o.base.expect("asked for").moment[i],
                    _ => unreachable!("a real output"),
                })
            }
        }
    }

    /// `fmi2GetBoolean` of one value.
    pub fn get_boolean(&mut self, vr: u32) -> Result<bool, Refusal> {
        let v = variable(vr)
            .filter(|v| v.kind == Type::Boolean)
            .ok_or_else(|| refuse(format!("no Boolean variable with value reference {vr}")))?;
        let Role::Stop(j, upper) = v.role else { unreachable!("the only booleans are stop flags") };
        // The stop switches are discrete modes of the simulation: read them from there
        // once it runs (no observation needed).
        let modes = self.running.as_ref().and_then(|r| r.simulation.crane().discrete_state().modes);
        let stops = match modes {
            Some(m) => m[j],
            None => self.observed(Need::Observation)?.sample.observation.stops[j],
        };
        Ok(if upper { stops.at_upper_stop } else { stops.at_lower_stop })
    }

    /// `fmi2GetFMUstate`: everything a continuation depends on. The running solver
    /// starts a fresh segment here, so that it and a run restored from the state go on
    /// identically.
    pub fn save(&mut self) -> Result<SavedState, Refusal> {
        self.apply_inputs()?;
        let phase = self.phase;
        let inputs = self.inputs;
        let Some(r) = self.running.as_mut() else {
            return Err(refuse(format!("fmi2GetFMUstate: no simulation yet in phase {phase:?} (initialize first)")));
        };
        let snapshot = r.simulation.save().map_err(|e| refuse(format!("fmi2GetFMUstate failed: {e}")))?;
        Ok(SavedState::new(&r.model, &snapshot, inputs))
    }

    /// `fmi2SetFMUstate`: back to a state from [`Instance::save`] of an instance of the
    /// same parameters.
    pub fn restore(&mut self, state: &SavedState) -> Outcome {
        self.expect(&[Phase::Stepping, Phase::Failed, Phase::Terminated], "fmi2SetFMUstate")?;
        let r = self.running.as_mut().expect("stepping has a simulation");
        let snapshot = state.snapshot(&r.model).map_err(|e: StateError| refuse(format!("fmi2SetFMUstate: {e}")))?;
        r.simulation.restore(&snapshot);
        r.applied = state.inputs;
        r.observed = None;
        self.inputs = state.inputs;
        self.phase = Phase::Stepping;
        Ok(Status::Ok)
    }
}
