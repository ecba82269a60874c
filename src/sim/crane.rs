//! The crane assembled from its parts: a constant [`CraneModel`] (a `knuckle_boom`
//! configuration, its spec parameters with overrides, the drive and controller table and
//! the parts built from them, validated once) and the right-hand side [`Crane`], which
//! composes the parts through the generalized coordinates as the thesis's bond graph
//! composes its submodels (fig. 4.18): the mechanics ([`crate::mechanics`]) take the
//! port forces of the screw drives ([`crate::drives::actuator`]) and the slew torque
//! ([`crate::drives::slew_drive`]); the motors are run by their speed controllers
//! ([`crate::control::speed`]) with the stop signals of the limit switches
//! ([`crate::control::limit_switches`]). Which motor drives what is the topology table
//! ([`crate::sim::topology`]); where each part's states sit is the layout
//! ([`crate::sim::layout`]), computed from [`PARTS`].
//!
//! The stop switches are discrete modes of the right-hand side: between events they are
//! constant, and the crane's [`Hybrid::events`](crate::sim::integrator::Hybrid::events) gives the signed distances whose zeros
//! switch them, so the solver locates each switching instant instead of stepping
//! across it. Time discontinuities (set-point edges, the start-up hold, reference
//! starts, joystick samples) are listed by its [`Hybrid::next_breakpoint`](crate::sim::integrator::Hybrid::next_breakpoint).

use nalgebra::{Cholesky, Const, SMatrix, SVector, Vector3};

use crate::control::joystick::Channel;
use crate::control::limit_switches::{stop_signals, StopSignals};
use crate::control::position::{PositionController, PositionInputs};
use crate::control::speed::{corrected_set_point, SpeedController, SpeedControllerParameters, SpeedInputs};
use crate::drives::actuator::{
    thread_forces_held, ScrewActuator, ScrewInputs, ThreadForceError, THREAD_GRIP_TIME, THREAD_STICK_HYSTERESIS,
};
use crate::drives::motor::DcMotor;
use crate::drives::slew_drive::{SlewDrive, SlewInputs};
use crate::kinematics::{check_value, KinematicsError, ParameterError};
use crate::mechanics::{momentum_rate, Efforts};
use crate::scenario::signal::Signal;
use crate::sim::hoist::{HoistCommand, HoistInputs, HoistModel, HoistObservation, HoistStart};
use crate::sim::integrator::{DynHybrid, DynSystem};
use crate::sim::jacobian::JacobianStructure;
use crate::sim::layout::{dimension, layout, slot, state_names, CraneState, PartId, Slot, StateVector};
use crate::sim::parameters::{drive_parameter_index, DriveValues, Group, DRIVE_PARAMETERS};
use crate::sim::parts::Part;
use crate::sim::topology::{DriveConnection, Motor, ScrewConnection, TOPOLOGY};
use crate::specs::knuckle_boom::{self, param, Configuration};

/// The parts the crane is assembled from, in the order of their slices of the state:
/// adding a part is its file plus a line here.
pub const PARTS: [PartId; 10] = [
    PartId::Mechanics,
    PartId::Drive(Motor::Lower),
    PartId::Drive(Motor::Upper),
    PartId::Drive(Motor::Slew),
    PartId::SpeedController(Motor::Lower),
    PartId::SpeedController(Motor::Upper),
    PartId::SpeedController(Motor::Slew),
    PartId::PositionController(Motor::Lower),
    PartId::PositionController(Motor::Upper),
    PartId::PositionController(Motor::Slew),
];

/// Each part's slice of the state, from [`PARTS`] and the parts' state sizes.
pub const LAYOUT: [Slot; PARTS.len()] = layout(PARTS);

/// Dimension of the crane's state vector.
pub const STATE_DIM: usize = dimension(&LAYOUT);

const _: () = {
    // The topology's position-controller flags and the assembled parts agree.
    let mut i = 0;
    while i < TOPOLOGY.len() {
        let m = TOPOLOGY[i].motor;
        assert!(TOPOLOGY[i].position_controller == crate::sim::layout::find(PartId::PositionController(m)).is_some());
        i += 1;
    }
};

/// The slots the right-hand side writes, per motor.
const DRIVE_SLOTS: [Slot; 3] =
    [slot(PartId::Drive(Motor::Lower)), slot(PartId::Drive(Motor::Upper)), slot(PartId::Drive(Motor::Slew))];
const SPEED_SLOTS: [Slot; 3] = [
    slot(PartId::SpeedController(Motor::Lower)),
    slot(PartId::SpeedController(Motor::Upper)),
    slot(PartId::SpeedController(Motor::Slew)),
];
const POSITION_SLOTS: [Option<Slot>; 3] = [
    crate::sim::layout::find(PartId::PositionController(Motor::Lower)),
    crate::sim::layout::find(PartId::PositionController(Motor::Upper)),
    crate::sim::layout::find(PartId::PositionController(Motor::Slew)),
];

/// Why the simulator's right-hand side failed at a state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    /// The pose cannot be evaluated.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// The thread forces have no unique solution.
    #[error(transparent)]
    ThreadForce(#[from] ThreadForceError),
    /// B is not positive definite.
    #[error("the mass matrix is not positive definite at q = {0:?} rad")]
    MassMatrix(Vec<f64>),
}

/// Why a model could not be built: a bad parameter or configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A parameter override names no parameter.
    #[error("unknown parameter `{name}`{}", crate::naming::did_you_mean(.suggestions))]
    UnknownParameter {
        /// The name given.
        name: String,
        /// Known names close to it.
        suggestions: Vec<String>,
    },
    /// A parameter value that is not admissible.
    #[error("parameter `{name}` = {}: {reason}", crate::naming::number(*.value))]
    InvalidParameter {
        /// The parameter.
        name: String,
        /// Its value.
        value: f64,
        /// Why it is rejected.
        reason: String,
    },
    /// No such configuration.
    #[error("no configuration `{0}` in knuckle_boom (known: long, short)")]
    UnknownConfiguration(String),
    /// The kinematics cannot be evaluated at the initial pose.
    #[error("the initial pose cannot be evaluated: {0}")]
    PoseNotEvaluable(KinematicsError),
    /// B is not positive definite at the initial pose.
    #[error("the mass matrix is not positive definite at the initial pose")]
    MassMatrixAtPose,
    /// The initial pose puts a link outside its stroke (beyond [`STROKE_TOLERANCE`]).
    #[error(
        "the initial pose puts {} at {:.1} mm, outside its stroke {:.1}-{:.1} mm",
        knuckle_boom::SPEC.links[*.link], length * 1e3, stroke[0] * 1e3, stroke[1] * 1e3
    )]
    OutsideStroke {
        /// The link ([`knuckle_boom::link`] index).
        link: usize,
        /// Its length \[m\].
        length: f64,
        /// Its stroke `[min, max]` \[m\].
        stroke: [f64; 2],
    },
}

/// How far beyond a stop an initial pose may put a link \[m\] and still count as at the
/// stop: the thesis's poses are rounded to 0.1°, which is 0.3-0.7 mm of stroke (lab
/// tests 1 and 2 start 0.2 mm below `A1Min`). Further out is an error.
pub const STROKE_TOLERANCE: f64 = 0.5e-3;

/// What drives one motor.
#[derive(Debug, Clone, PartialEq)]
pub enum MotorCommand {
    /// A speed set-point signal \[1\] straight into the speed controller.
    Speed(Signal),
    /// A position controller producing the speed set-point.
    Position(PositionController),
    /// Raw joystick counts through the lab program of appendix F.
    Joystick(Channel, Signal),
}

impl MotorCommand {
    /// A constant set-point from t = 0.
    pub fn constant(value: f64) -> MotorCommand {
        MotorCommand::Speed(Signal::Step { value, start: 0.0 })
    }
}

/// The constant part of a simulation: configuration, parameters, and the parts built
/// from them (validated once).
#[derive(Debug, Clone)]
pub struct CraneModel {
    /// Configuration.
    pub configuration: Configuration,
    /// Values of the spec's parameters \[SI\], by [`knuckle_boom::param`] index.
    pub parameters: [f64; knuckle_boom::NPARAM],
    /// Values of the drive and controller parameters \[SI\], by [`DRIVE_PARAMETERS`] index.
    pub drive_parameters: DriveValues,
    /// The lower actuator(s).
    pub lower: ScrewActuator,
    /// The upper actuator.
    pub upper: ScrewActuator,
    /// The slew drive.
    pub slew: SlewDrive,
    /// Speed controllers, by [`Motor::index`].
    pub controllers: [SpeedController; 3],
    /// Drive inertia reflected onto each link's length rate \[kg\].
    pub link_drive_masses: [f64; 2],
    /// Stroke `[min, max]` of each link \[m\].
    pub strokes: [[f64; 2]; 2],
    /// The hoisting system, when the load hangs on the wire ([`CraneModel::with_wire`]);
    /// `None`: the load `m0` is a point mass rigidly at the tip.
    pub hoist: Option<HoistModel>,
    /// The spec's values the mechanics uses: [`CraneModel::parameters`], with `m0` = 0
    /// when the load hangs on the wire (it is then the wire's last node).
    mechanics_parameters: [f64; knuckle_boom::NPARAM],
}

impl CraneModel {
    /// The thesis crane in `configuration` (`long` or `short`) with a load `m0` \[kg\] at
    /// the tip, appendix E.1 values, the final friction of tables 6.2 and 6.3, the
    /// controllers of tables 4.1 and 4.2 on a 36 V supply.
    pub fn thesis(configuration: &str, load: f64) -> Result<CraneModel, ModelError> {
        let c = Configuration::from_name(configuration)
            .ok_or_else(|| ModelError::UnknownConfiguration(configuration.into()))?;
        let mut parameters: [f64; knuckle_boom::NPARAM] = c.info().values.try_into().expect("one value per parameter");
        parameters[param::m0] = load;
        let model = Self::from_parameters(c, parameters, DriveValues::defaults());
        model.validate()?;
        Ok(model)
    }

    /// The crane of `configuration` with every spec parameter (by
    /// [`knuckle_boom::param`] index) and every drive parameter given. Not validated:
    /// see [`CraneModel::validate`].
    pub fn from_parameters(
        configuration: Configuration,
        parameters: [f64; knuckle_boom::NPARAM],
        drive_parameters: DriveValues,
    ) -> CraneModel {
        let motor = DcMotor::from_table(drive_parameters.group(Group::Motor));
        let screw = |motor_of: Motor| {
            let DriveConnection::Screw(c) = motor_of.topology().drive else { unreachable!("a screw drive") };
            screw_actuator(motor, &parameters, &drive_parameters, c)
        };
        let control = SpeedController {
            parameters: SpeedControllerParameters::from_table(drive_parameters.group(Group::SpeedControl), &motor),
        };
        let strokes = [
            [parameters[param::A1Min], parameters[param::A1Max]],
            [parameters[param::A2Min], parameters[param::A2Max]],
        ];
        CraneModel {
            configuration,
            parameters,
            drive_parameters,
            lower: screw(Motor::Lower),
            upper: screw(Motor::Upper),
            slew: SlewDrive::new(motor, &parameters, drive_parameters.group(Group::Slew)),
            controllers: [control; 3],
            link_drive_masses: knuckle_boom::link_drive_inertias(&parameters),
            strokes,
            hoist: None,
            mechanics_parameters: parameters,
        }
    }

    /// The same crane with its load on the wire of the hoisting system ([`HoistModel`]):
    /// `m0` leaves the tip for the wire's last node.
    pub fn with_wire(mut self) -> Result<CraneModel, ModelError> {
        let hoist = HoistModel::from_parameters(&self.parameters, &self.drive_parameters).map_err(|reason| {
            ModelError::InvalidParameter { name: "NWE".into(), value: self.get("NWE").unwrap_or(f64::NAN), reason }
        })?;
        self.hoist = Some(hoist);
        self.mechanics_parameters[param::m0] = 0.0;
        Ok(self)
    }

    /// The spec's values the mechanics uses (`m0` = 0 with the wire).
    pub fn mechanics_parameters(&self) -> &[f64; knuckle_boom::NPARAM] {
        &self.mechanics_parameters
    }

    /// Number of state values: the crane's [`STATE_DIM`] and the hoist's.
    pub fn state_len(&self) -> usize {
        STATE_DIM + self.hoist.map_or(0, |h| h.state_len())
    }

    /// Name (`part.state`) and unit of every state, in order: the crane's
    /// ([`state_names`]), then the hoist's ([`HoistModel::state_names`]).
    pub fn state_names(&self) -> Vec<(String, &'static str)> {
        let hoist = self.hoist.map(|h| h.state_names()).unwrap_or_default();
        state_names().into_iter().chain(hoist).collect()
    }

    /// The screw drive of `motor` (`None` for the slew motor).
    pub fn screw(&self, motor: Motor) -> Option<&ScrewActuator> {
        match motor {
            Motor::Lower => Some(&self.lower),
            Motor::Upper => Some(&self.upper),
            Motor::Slew => None,
        }
    }

    /// Overrides a parameter by name (SI units): a spec parameter
    /// ([`knuckle_boom::PARAMETERS`]) or a drive or controller parameter
    /// ([`DRIVE_PARAMETERS`]); rebuilds what depends on it and validates the result.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ModelError> {
        let mut parameters = self.parameters;
        let mut drive = self.drive_parameters;
        if let Some(i) = knuckle_boom::SPEC.parameter_index(name) {
            parameters[i] = value;
        } else if let Some(i) = drive_parameter_index(name) {
            drive.0[i] = value;
        } else {
            return Err(ModelError::UnknownParameter {
                name: name.into(),
                suggestions: crate::naming::closest(name, parameter_names()),
            });
        }
        let mut model = Self::from_parameters(self.configuration, parameters, drive);
        model.validate()?;
        if self.hoist.is_some() {
            model = model.with_wire()?;
        }
        *self = model;
        Ok(())
    }

    /// Checks every value: spec and drive parameters finite and within their ranges
    /// (masses and inertias not negative), `NWE` a whole number; strokes with min < max.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |name: &str, value: f64, reason: &str| ModelError::InvalidParameter {
            name: name.into(),
            value,
            reason: reason.into(),
        };
        let invalid =
            |e: ParameterError| ModelError::InvalidParameter { name: e.name.into(), value: e.value, reason: e.reason };
        knuckle_boom::SPEC.check_values(&self.parameters).map_err(invalid)?;
        for (p, &value) in DRIVE_PARAMETERS.iter().zip(&self.drive_parameters.0) {
            check_value(p.name, p.unit, p.description, p.range, value).map_err(invalid)?;
        }
        let wire = self.drive_parameters.group(Group::Wire);
        crate::mechanics::wire::Wire::from_table(wire)
            .map_err(|reason| bad("NWE", wire[crate::mechanics::wire::param::NWE], &reason))?;
        for (j, [min, max]) in self.strokes.iter().enumerate() {
            if min >= max {
                let name = knuckle_boom::PARAMETERS[[param::A1Min, param::A2Min][j]].name;
                return Err(bad(name, *min, "the stroke minimum must be below its maximum"));
            }
        }
        Ok(())
    }

    /// The value of a parameter by name (spec or drive table), if there is one.
    pub fn get(&self, name: &str) -> Option<f64> {
        knuckle_boom::SPEC
            .parameter_index(name)
            .map(|i| self.parameters[i])
            .or_else(|| drive_parameter_index(name).map(|i| self.drive_parameters.0[i]))
    }

    /// Checks that a run can start at pose `q` \[rad\]: the kinematics evaluate, B is
    /// positive definite, and every link is inside its stroke (to [`STROKE_TOLERANCE`]).
    pub fn check_pose(&self, q: Vector3<f64>) -> Result<(), ModelError> {
        let mut k = knuckle_boom::Output::default();
        knuckle_boom::parametric::evaluate(&q, &self.parameters, &mut k).map_err(ModelError::PoseNotEvaluable)?;
        k.check_links(knuckle_boom::SPEC.links).map_err(ModelError::PoseNotEvaluable)?;
        if k.mass_matrix.cholesky().is_none() {
            return Err(ModelError::MassMatrixAtPose);
        }
        for (link, &stroke) in self.strokes.iter().enumerate() {
            let length = k.link_lengths[link];
            if !(stroke[0] - STROKE_TOLERANCE..=stroke[1] + STROKE_TOLERANCE).contains(&length) {
                return Err(ModelError::OutsideStroke { link, length, stroke });
            }
        }
        Ok(())
    }

    /// The initial state at pose `q` \[rad\], at rest, motors off.
    pub fn initial_state(&self, q: Vector3<f64>) -> StateVector {
        let mut x = StateVector::zeros();
        x.set_q(&q);
        x
    }

    /// The initial state of the crane and its hoist at pose `q` \[rad\], at rest, motors
    /// off, the wire hanging from the tip as `start` says (see
    /// [`HoistModel::initial_state`]); the crane's state alone without a hoist.
    pub fn initial_full_state(&self, q: Vector3<f64>, start: &HoistStart) -> Result<Vec<f64>, ModelError> {
        let mut x = vec![0.0; self.state_len()];
        x[..STATE_DIM].copy_from_slice(self.initial_state(q).as_slice());
        if let Some(h) = &self.hoist {
            let mut k = knuckle_boom::Output::default();
            knuckle_boom::parametric::evaluate(&q, &self.mechanics_parameters, &mut k)
                .map_err(ModelError::PoseNotEvaluable)?;
            h.initial_state(start, &k.point_positions[TIP], &mut x[STATE_DIM..]);
        }
        Ok(x)
    }
}

/// The screw drive of connection `c`.
fn screw_actuator(
    motor: DcMotor,
    spec: &[f64; knuckle_boom::NPARAM],
    drive: &DriveValues,
    c: ScrewConnection,
) -> ScrewActuator {
    let table = drive.group(Group::Screw);
    ScrewActuator {
        motor,
        gear_ratio: spec[c.gear_ratio],
        gear_efficiency: table[c.gear_efficiency],
        lead: spec[param::TSL],
        friction: crate::drives::friction::Friction::from_table(
            table.split_at(crate::drives::actuator::param::TS_mu_s).1,
        ),
        count: c.count.map_or(1.0, |n| spec[n]),
    }
}

/// Every parameter name a model takes: the spec's, then the drive table's.
pub fn parameter_names() -> impl Iterator<Item = &'static str> {
    knuckle_boom::PARAMETERS.iter().map(|p| p.name).chain(DRIVE_PARAMETERS.iter().map(|p| p.name))
}

/// Everything observable at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// q \[rad\].
    pub q: Vector3<f64>,
    /// q̇ [rad/s].
    pub q_dot: Vector3<f64>,
    /// q̈ [rad/s²].
    pub q_ddot: Vector3<f64>,
    /// Link lengths \[m\].
    pub link_lengths: [f64; 2],
    /// Link rates [m/s].
    pub link_rates: [f64; 2],
    /// Forces at the link ports \[N\] (all actuators of a link together).
    pub link_forces: [f64; 2],
    /// Thread forces \[N\].
    pub thread_forces: [f64; 2],
    /// Whether each link's threads stick (their stick mode, see
    /// [`crate::drives::actuator`]).
    pub threads_stuck: [bool; 2],
    /// Each link's stick margin \[N\]: the threads' static capacity less the friction
    /// they need to hold the link, stuck or (sliding slower than the stick speed) were
    /// they stuck; `-1e9` for a thread that slides faster or could not be held.
    pub thread_stick_margins: [f64; 2],
    /// Slew torque on θ1 [N m].
    pub slew_torque: f64,
    /// Motor voltages: lower, upper, slew \[V\].
    pub voltages: [f64; 3],
    /// Motor currents \[A\].
    pub currents: [f64; 3],
    /// Motor speeds [rad/s].
    pub motor_speeds: [f64; 3],
    /// Set-points after the stop correction \[1\].
    pub set_points: [f64; 3],
    /// Stop signals of the two links.
    pub stops: [StopSignals; 2],
    /// Tip position \[m\].
    pub tip: Vector3<f64>,
    /// Tip velocity [m/s].
    pub tip_velocity: Vector3<f64>,
    /// Position reference of each motor's position controller \[m\] (NaN if none).
    pub references: [f64; 3],
    /// Tracking error, reference − measured, of each position controller \[m\] (NaN if none).
    pub tracking_errors: [f64; 3],
    /// The hoist (wire, winch, brake), when the load hangs on the wire.
    pub hoist: Option<HoistObservation>,
}

/// Width of the numerical hysteresis of a stop switch that has tripped \[m\]: it releases
/// 1 µm inside the stroke, so that the event that set it cannot fire again at once.
pub const SWITCH_HYSTERESIS: f64 = 1e-6;

/// The discrete part of the simulator's state: constant between events and breakpoints.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DiscreteState {
    /// The stop switches as modes; `None` before the first segment (then they are
    /// evaluated from the link lengths).
    pub modes: Option<[StopSignals; 2]>,
    /// Whether the hoist's brake sticks; `None` before the first segment or without a
    /// hoist (then it sticks if the reel is slow enough and the brake can hold it).
    pub brake_stuck: Option<bool>,
    /// Whether each link's threads stick; `None` before the first segment (then a
    /// thread sticks if it is slow enough and can hold its link).
    pub threads_stuck: Option<[bool; 2]>,
    /// Start of the current segment \[s\]; `None` before the first (then piecewise-constant
    /// signals are evaluated at t).
    pub segment_start: Option<f64>,
}

/// The simulator's right-hand side: a model, what drives each motor, the external force
/// at the tip, the discrete modes of the current segment and the workspace.
#[derive(Debug, Clone)]
pub struct Crane {
    /// The model.
    pub model: CraneModel,
    /// What drives each motor, by [`Motor::index`].
    pub commands: [MotorCommand; 3],
    /// External force on the tip in world axes \[N\]: the port the wire will use; zero by
    /// default (the load `m0` hangs rigidly at the tip until then).
    pub tip_force: Vector3<f64>,
    /// What drives the hoist (when the model has one).
    pub hoist_command: HoistCommand,
    /// From these times on (by [`Motor::index`]) a motor's circuit is open: it carries
    /// no current and its drive runs free (held by the screws' self-locking friction).
    pub motor_failures: [Option<f64>; 3],
    /// Force of the wire on the tip \[N\], as last evaluated.
    wire_force: Vector3<f64>,
    k: knuckle_boom::Output,
    /// The pose `k` holds the kinematics of (NaN: none).
    k_pose: Vector3<f64>,
    /// The stop switches as discrete modes; `None` evaluates them from the lengths.
    modes: Option<[StopSignals; 2]>,
    /// The brake's stick mode; `None` decides it from the state.
    brake_stuck: Option<bool>,
    /// The threads' stick modes; `None` decides them from the state.
    threads_stuck: Option<[bool; 2]>,
    /// The time, the crane part of the state, and the link speeds (in stick speeds) and
    /// stick margins \[N\] [`Crane::observe`] last found there, for the event functions.
    last_sticking: Option<(f64, StateVector, [f64; 2], [f64; 2])>,
    /// Set while the solver asks for the rates alone: the stick margins of sliding
    /// threads are left out.
    rates_only: bool,
    /// Start of the current segment; `None` evaluates piecewise-constant signals at t.
    segment_start: Option<f64>,
    /// Room for a state derivative the event functions do not need.
    scratch: Vec<f64>,
    /// Whether each state is a position or an angle (unit m or rad), for the solver's
    /// absolute tolerances ([`DynSystem::is_position`]).
    positions: Vec<bool>,
}

const TIP: usize = knuckle_boom::point::tip;

impl Crane {
    /// A simulator of (a copy of) `model` with its motors driven by `commands` (by
    /// [`Motor::index`]).
    pub fn new(model: &CraneModel, commands: [MotorCommand; 3]) -> Self {
        Crane {
            model: model.clone(),
            commands,
            tip_force: Vector3::zeros(),
            hoist_command: HoistCommand::hold(),
            motor_failures: [None; 3],
            wire_force: Vector3::zeros(),
            k: knuckle_boom::Output::default(),
            k_pose: Vector3::repeat(f64::NAN),
            modes: None,
            brake_stuck: None,
            threads_stuck: None,
            last_sticking: None,
            rates_only: false,
            segment_start: None,
            scratch: vec![0.0; model.state_len()],
            positions: model.state_names().iter().map(|&(_, unit)| unit == "m" || unit == "rad").collect(),
        }
    }

    /// The discrete state of the current segment.
    pub fn discrete_state(&self) -> DiscreteState {
        DiscreteState {
            modes: self.modes,
            brake_stuck: self.brake_stuck,
            threads_stuck: self.threads_stuck,
            segment_start: self.segment_start,
        }
    }

    /// Restores a discrete state from [`Crane::discrete_state`], to observe a recorded
    /// state as the solver saw it.
    pub fn set_discrete_state(&mut self, state: DiscreteState) {
        (self.modes, self.brake_stuck, self.threads_stuck, self.segment_start) =
            (state.modes, state.brake_stuck, state.threads_stuck, state.segment_start);
    }

    /// Puts the kinematics of pose `q` in the workspace, unless it holds them already
    /// (the event functions are asked at the states the right-hand side just saw).
    fn kinematics_at(&mut self, q: &Vector3<f64>) -> Result<(), SimulationError> {
        if *q != self.k_pose {
            self.k_pose = Vector3::repeat(f64::NAN);
            knuckle_boom::parametric::evaluate(q, &self.model.mechanics_parameters, &mut self.k)?;
            self.k_pose = *q;
        }
        Ok(())
    }

    /// The speed set-point of `motor` before the stop correction with the reference and
    /// tracking error of its position controller (NaN without one); the rates of the
    /// position controller's states are written into `dx`.
    fn command(
        &self,
        motor: Motor,
        (t, held_t): (f64, f64),
        x: &StateVector,
        dx: &mut StateVector,
        stop: Option<StopSignals>,
    ) -> (f64, (f64, f64)) {
        let untracked = (f64::NAN, f64::NAN);
        match &self.commands[motor.index()] {
            MotorCommand::Speed(signal) => (signal.at(held_t), untracked),
            MotorCommand::Position(pc) => {
                let s = POSITION_SLOTS[motor.index()].expect("the topology gives this motor a position controller");
                let measured = self.k.point_positions[TIP][pc.quantity.axis()];
                let out = Part::evaluate(
                    pc,
                    &PositionInputs { t, measured, rate_per_set_point: f64::NAN },
                    &x.as_slice()[s.range()],
                    &mut dx.as_mut_slice()[s.range()],
                );
                (out.set_point, (out.reference, out.error))
            }
            MotorCommand::Joystick(channel, counts) => {
                let counts = counts.at(held_t);
                let stopped = stop.is_some_and(|s| channel.stopped(counts, s.at_lower_stop, s.at_upper_stop));
                (if stopped { 0.0 } else { channel.set_point(counts) }, untracked)
            }
        }
    }

    /// Evaluates every quantity at `(t, x)`; the state derivative is its second part.
    #[inline(always)]
    pub fn observe(&mut self, t: f64, x: &StateVector) -> Result<(Observation, StateVector), SimulationError> {
        let chol = self.mass_matrix_factor(&x.q())?;
        self.observe_factored(t, x, chol)
    }

    /// The kinematics of pose `q` in the workspace and the Cholesky factor of its mass
    /// matrix B(q).
    #[inline(always)]
    fn mass_matrix_factor(&mut self, q: &Vector3<f64>) -> Result<Cholesky<f64, Const<3>>, SimulationError> {
        self.kinematics_at(q)?;
        self.k.mass_matrix.cholesky().ok_or_else(|| SimulationError::MassMatrix(q.as_slice().to_vec()))
    }

    /// [`Crane::observe`] with the workspace at `x`'s pose and `chol` the Cholesky
    /// factor of its mass matrix ([`Crane::mass_matrix_factor`]).
    #[inline(always)]
    fn observe_factored(
        &mut self,
        t: f64,
        x: &StateVector,
        chol: Cholesky<f64, Const<3>>,
    ) -> Result<(Observation, StateVector), SimulationError> {
        let (q, p) = (x.q(), x.p());
        let m = &self.model;
        let k = &self.k;
        let q_dot = chol.solve(&p);
        let g = k.link_length_gradients;
        let rates = g * q_dot;
        let lengths = [k.link_lengths[0], k.link_lengths[1]];
        let stops = self
            .modes
            .unwrap_or_else(|| [stop_signals(lengths[0], m.strokes[0]), stop_signals(lengths[1], m.strokes[1])]);
        let held_t = self.segment_start.unwrap_or(t);
        let mut dx = StateVector::zeros();
        let mut references = [f64::NAN; 3];
        let mut tracking_errors = [f64::NAN; 3];
        let mut set_points = [0.0; 3];
        let mut motor_speeds = [0.0; 3];
        let mut voltages = [0.0; 3];
        let mut currents = [0.0; 3];
        let mut driving = SVector::<f64, 2>::zeros();
        let mut friction = SVector::<f64, 2>::zeros();
        let mut slew_torque = 0.0;
        let mut capacity = SVector::<f64, 2>::zeros();
        let mut stick_speed = [0.0; 2];
        for row in &TOPOLOGY {
            let d = row.motor.index();
            let stop = row.link().map(|l| stops[l]);
            let (sp, tracking) = self.command(row.motor, (t, held_t), x, &mut dx, stop);
            (references[d], tracking_errors[d]) = tracking;
            set_points[d] = match stop {
                Some(s) => corrected_set_point(sp, s.at_lower_stop, s.at_upper_stop),
                None => sp,
            };
            let failed = self.motor_failures[d].is_some_and(|f| held_t >= f);
            currents[d] = if failed { 0.0 } else { x.motor_current(row.motor) };
            // The motor speed is a flow of the drive's port; the voltage comes back from
            // the speed controller, so the drive is evaluated for its speed first.
            motor_speeds[d] = match row.drive {
                DriveConnection::Screw(c) => m.screw(row.motor).expect("a screw").motor_speed(rates[c.link]),
                DriveConnection::Slew => m.slew.motor_speed(q_dot[row.coordinate]),
            };
            let controller = &m.controllers[d];
            // The start-up hold is a time discontinuity: evaluated at the segment start.
            let controller_t = if held_t < controller.parameters.hold_time { held_t } else { t };
            let s = SPEED_SLOTS[d];
            let out = Part::evaluate(
                controller,
                &SpeedInputs {
                    t: controller_t,
                    set_point: set_points[d],
                    motor_speed: motor_speeds[d],
                    current: currents[d],
                },
                &x.as_slice()[s.range()],
                &mut dx.as_mut_slice()[s.range()],
            );
            voltages[d] = if failed { 0.0 } else { out.voltage };
            let s = DRIVE_SLOTS[d];
            let (state, rate) = (&x.as_slice()[s.range()], &mut dx.as_mut_slice()[s.range()]);
            // An open circuit: the drive sees no current (a drive's states are its motor
            // currents) and they stay where they were.
            let open = [0.0; 4];
            let state = if failed { &open[..s.len] } else { state };
            match row.drive {
                DriveConnection::Screw(c) => {
                    let screw = m.screw(row.motor).expect("a screw");
                    let ports =
                        screw.evaluate(&ScrewInputs { voltage: voltages[d], link_rate: rates[c.link] }, state, rate);
                    (driving[c.link], friction[c.link]) = (ports.driving_force, ports.friction_factor);
                    (capacity[c.link], stick_speed[c.link]) = (screw.static_friction_factor(), screw.stick_speed());
                }
                DriveConnection::Slew => {
                    let ports = m.slew.evaluate(
                        &SlewInputs { voltage: voltages[d], slew_rate: q_dot[row.coordinate] },
                        state,
                        rate,
                    );
                    slew_torque = ports.torque;
                }
            }
            if failed {
                dx.as_mut_slice()[s.range()].fill(0.0);
            }
        }

        // Generalized forces other than the link ports:
        // r = ½ q̇ᵀ ∂B q̇ + τ_g + e₁ T_slew + J_tipᵀ F_tip.
        let mut coordinate_torques = Vector3::zeros();
        coordinate_torques[Motor::Slew.topology().coordinate] = slew_torque;
        let efforts = Efforts {
            link_forces: SVector::zeros(),
            coordinate_torques,
            point_force: self.tip_force + self.wire_force,
        };
        let rest = momentum_rate(k, &q_dot, &efforts, TIP);
        let mut b_dot = SMatrix::<f64, 3, 3>::zeros();
        for i in 0..3 {
            b_dot += k.dmass_dq[i] * q_dot[i];
        }
        let centripetal = SVector::<f64, 2>::from_fn(|j, _| q_dot.dot(&(k.link_length_hessians[j] * q_dot)));
        let drive_masses = SVector::from(m.link_drive_masses);
        let passive = rest - b_dot * q_dot;
        // The thread forces with the links in `stuck` held (brought to rest within the
        // grip time), and each link's stick margin (see `Observation`).
        let solve = |stuck: [bool; 2]| {
            let held = [0, 1].map(|j| stuck[j].then(|| -rates[j] / THREAD_GRIP_TIME));
            thread_forces_held(&driving, &friction, &drive_masses, &chol, &g, &passive, &centripetal, &held)
        };
        let margin = |(threads, ports): &(SVector<f64, 2>, SVector<f64, 2>), j: usize| {
            capacity[j] * threads[j].abs() - (driving[j] - ports[j]).abs()
        };
        let slow = [0, 1].map(|j| rates[j].abs() < stick_speed[j]);
        // The margins a sliding thread would have stuck serve the event functions and
        // the first segment's modes, not the rates.
        let hypothetical = !self.rates_only || self.threads_stuck.is_none();
        let margins_of = |stuck: [bool; 2], solution: &(SVector<f64, 2>, SVector<f64, 2>)| {
            [0, 1].map(|j| {
                if stuck[j] {
                    margin(solution, j)
                } else if slow[j] && hypothetical {
                    let mut s = stuck;
                    s[j] = true;
                    solve(s).map_or(-1e9, |held| margin(&held, j))
                } else {
                    -1e9
                }
            })
        };
        let mut threads_stuck = self.threads_stuck.unwrap_or([false; 2]);
        let mut solution = solve(threads_stuck)?;
        let mut margins = margins_of(threads_stuck, &solution);
        if self.threads_stuck.is_none() {
            // Before the first segment: a slow thread that can hold its link sticks.
            let start = [0, 1].map(|j| slow[j] && margins[j] > 0.0);
            if start != threads_stuck {
                threads_stuck = start;
                solution = solve(threads_stuck)?;
                margins = margins_of(threads_stuck, &solution);
            }
        }
        let (threads, ports) = solution;
        let p_dot = rest + g.transpose() * ports;
        let q_ddot = chol.solve(&(p_dot - b_dot * q_dot));
        dx.set_q(&q_dot);
        dx.set_p(&p_dot);
        let o = Observation {
            q,
            q_dot,
            q_ddot,
            link_lengths: lengths,
            link_rates: [rates[0], rates[1]],
            link_forces: [ports[0], ports[1]],
            thread_forces: [threads[0], threads[1]],
            threads_stuck,
            thread_stick_margins: margins,
            slew_torque,
            voltages,
            currents,
            motor_speeds,
            set_points,
            stops,
            tip: k.point_positions[TIP],
            tip_velocity: k.point_jacobians[TIP] * q_dot,
            references,
            tracking_errors,
            hoist: None,
        };
        if hypothetical {
            let speeds = [0, 1].map(|j| rates[j].abs() / stick_speed[j]);
            self.last_sticking = Some((t, *x, speeds, margins));
        }
        Ok((o, dx))
    }

    /// Evaluates everything at `(t, x)` for the crane and its hoist (`x` of
    /// [`CraneModel::state_len`] values): the hoist first, from the tip's motion, then
    /// the crane with the wire's force on its tip. Writes the state derivative into `dx`.
    #[inline(always)]
    pub fn observe_full(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<Observation, SimulationError> {
        let base = crane_part(x);
        let chol = self.mass_matrix_factor(&base.q())?;
        let mut hoisted = None;
        if let Some(h) = self.model.hoist {
            let tip_velocity = self.k.point_jacobians[TIP] * chol.solve(&base.p());
            let mut inputs = HoistInputs {
                t,
                held_t: self.segment_start.unwrap_or(t),
                tip: self.k.point_positions[TIP],
                tip_velocity,
                brake_stuck: self.brake_stuck.unwrap_or(false),
            };
            let tail = &x[STATE_DIM..];
            let mut o = h.evaluate(&self.hoist_command, &inputs, tail, &mut dx[STATE_DIM..]);
            if self.brake_stuck.is_none() && h.brake_sticks_at_start(&o, HoistModel::reel_speed(tail)) {
                inputs.brake_stuck = true;
                o = h.evaluate(&self.hoist_command, &inputs, tail, &mut dx[STATE_DIM..]);
            }
            self.wire_force = o.tip_force;
            hoisted = Some(o);
        }
        let (mut o, rates) = self.observe_factored(t, &base, chol)?;
        o.hoist = hoisted;
        dx[..STATE_DIM].copy_from_slice(rates.as_slice());
        Ok(o)
    }

    /// [`Crane::observe`] and the tip acceleration [m/s²]: J q̈ + J̇ q̇, with J̇ q̇ as the
    /// forward difference of the generated tip Jacobian along q̇ over 1 µrad (relative
    /// error about 1e-6; for output, not on the right-hand side's path).
    pub fn observe_with_tip_acceleration(
        &mut self,
        t: f64,
        x: &[f64],
    ) -> Result<(Observation, Vector3<f64>), SimulationError> {
        let mut dx = [0.0; STATE_DIM];
        let o = if self.model.hoist.is_some() {
            let mut full = vec![0.0; x.len()];
            self.observe_full(t, x, &mut full)?
        } else {
            self.observe_full(t, x, &mut dx)?
        };
        // `observe` left the kinematics of q in the workspace.
        let mut acceleration = self.k.point_jacobians[TIP] * o.q_ddot;
        let speed = o.q_dot.norm();
        if speed > 0.0 {
            let h = 1e-6 / speed;
            self.kinematics_at(&(o.q + h * o.q_dot))?;
            let ahead = self.k.point_jacobians[TIP] * o.q_dot;
            acceleration += (ahead - o.tip_velocity) / h;
        }
        Ok((o, acceleration))
    }
}

impl Crane {
    /// The hoist's observation at `(t, x)` (the model has a hoist), its state derivative
    /// written into the crane's scratch buffer and dropped.
    fn observe_hoist(&mut self, t: f64, x: &[f64]) -> Result<HoistObservation, SimulationError> {
        let mut dx = std::mem::take(&mut self.scratch);
        dx.resize(x.len(), 0.0);
        let o = self.observe_full(t, x, &mut dx);
        self.scratch = dx;
        Ok(o?.hoist.expect("a hoist"))
    }

    /// The crane's stiffest state at `(t, x)`: the one whose own rate reacts fastest to
    /// it, by the diagonal of the Jacobian (forward differences). Returns its index and
    /// time constant 1/|∂ẋᵢ/∂xᵢ| \[s\]; `None` if the right-hand side fails there.
    pub fn stiffest_state(&mut self, t: f64, x: &[f64]) -> Option<(usize, f64)> {
        let n = self.dimension();
        let (mut f0, mut f1) = (vec![0.0; n], vec![0.0; n]);
        self.derivative(t, x, &mut f0).ok()?;
        let mut shifted = x.to_vec();
        let mut stiffest: Option<(usize, f64)> = None;
        for i in 0..n {
            let h = 1e-7 * (1.0 + x[i].abs());
            shifted[i] = x[i] + h;
            self.derivative(t, &shifted, &mut f1).ok()?;
            shifted[i] = x[i];
            let rate = (f1[i] - f0[i]) / h;
            if rate.is_finite() && stiffest.is_none_or(|(_, r)| rate.abs() > r) {
                stiffest = Some((i, rate.abs()));
            }
        }
        stiffest.map(|(i, r)| (i, 1.0 / r))
    }
}

/// The event function of a link's threads at link speed `speed` (in stick speeds,
/// [`ScrewActuator::stick_speed`]) and stick margin `margin` \[N\]: stuck, the margin in
/// hystereses (they break away where it falls below zero); sliding, positive until the
/// link is slower than the stick speed with the margin above the hysteresis.
fn thread_event(stuck: bool, speed: f64, margin: f64) -> f64 {
    let h = THREAD_STICK_HYSTERESIS;
    if stuck {
        margin / h
    } else {
        (speed - 1.0).max((h - margin) / h)
    }
}

/// The crane's part of a state (its first [`STATE_DIM`] values).
fn crane_part(x: &[f64]) -> StateVector {
    StateVector::from_column_slice(&x[..STATE_DIM])
}

impl DynSystem for Crane {
    type Error = SimulationError;
    fn dimension(&self) -> usize {
        self.model.state_len()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimulationError> {
        self.rates_only = true;
        let result = self.observe_full(t, x, dx).map(|_| ());
        self.rates_only = false;
        result
    }
    fn is_position(&self, i: usize) -> bool {
        self.positions[i]
    }
    /// The coordinates and the momenta as blocks of three (q̇ = B(q)⁻¹p and ṗ depend on
    /// both, even where p = 0 makes ∂q̇/∂q vanish); each drive's currents and its
    /// controllers' states as two blocks coupled both ways (a saturated controller
    /// passes nothing on, an unsaturated one does), which the coordinates and momenta
    /// drive (speeds, the tip's position), the currents driving the momenta; and the
    /// hoist's structure ([`HoistModel::jacobian_structure`]), in the current modes (the
    /// brake stuck or not).
    fn jacobian_structure(&self) -> JacobianStructure {
        let mut structure = JacobianStructure::none(self.dimension());
        let (q, p) = (0, 3);
        for i in 0..3 {
            (structure.blocks[q + i], structure.blocks[p + i]) = (q, p);
        }
        structure.couplings.extend([(q, q), (q, p), (p, q), (p, p)]);
        for d in 0..3 {
            // The drive's currents, and its controllers' states as one block.
            let current = DRIVE_SLOTS[d].offset;
            let controllers = SPEED_SLOTS[d].offset;
            for i in DRIVE_SLOTS[d].range() {
                structure.blocks[i] = current;
            }
            for i in SPEED_SLOTS[d].range().chain(POSITION_SLOTS[d].map_or(0..0, |s| s.range())) {
                structure.blocks[i] = controllers;
            }
            for block in [current, controllers] {
                structure.couplings.extend([(block, current), (block, controllers), (block, q), (block, p)]);
            }
            structure.couplings.push((p, current));
        }
        if let Some(h) = &self.model.hoist {
            h.jacobian_structure(STATE_DIM, &[q, p], self.brake_stuck != Some(true), &mut structure);
        }
        structure
    }
}

impl DynHybrid for Crane {
    fn event_count(&self) -> usize {
        6 + usize::from(self.model.hoist.is_some())
    }

    fn begin_segment(&mut self, t: f64, x: &[f64]) -> Result<(), SimulationError> {
        self.segment_start = Some(t);
        if self.brake_stuck.is_none() && self.model.hoist.is_some() {
            self.brake_stuck = Some(self.observe_hoist(t, x)?.brake_stuck);
        }
        if self.threads_stuck.is_none() {
            let mut dx = std::mem::take(&mut self.scratch);
            dx.resize(x.len(), 0.0);
            let o = self.observe_full(t, x, &mut dx);
            self.scratch = dx;
            self.threads_stuck = Some(o?.threads_stuck);
        }
        if self.modes.is_none() {
            self.kinematics_at(&x.q())?;
            let m = &self.model;
            self.modes = Some([
                stop_signals(self.k.link_lengths[0], m.strokes[0]),
                stop_signals(self.k.link_lengths[1], m.strokes[1]),
            ]);
        }
        Ok(())
    }

    /// The signed distances whose zeros switch the stop modes, in the order lower
    /// link's lower switch, its upper switch, upper link's lower switch, its upper
    /// switch, then the lower and the upper link's threads (`thread_event`), then
    /// (with a hoist) the brake's ([`HoistModel::brake_event`]): each positive while its
    /// switch or mode keeps its current state.
    fn events(&mut self, t: f64, x: &[f64], out: &mut [f64]) -> Result<(), SimulationError> {
        if let Some(h) = self.model.hoist {
            let o = self.observe_hoist(t, x)?;
            out[6] = h.brake_event(&o, HoistModel::reel_speed(&x[STATE_DIM..]));
        }
        let base = crane_part(x);
        if !matches!(self.last_sticking, Some((t_last, x_last, ..)) if t_last == t && x_last == base) {
            self.observe(t, &base)?;
        }
        let (_, _, speeds, margins) = self.last_sticking.expect("`observe` records it");
        let stuck = self.threads_stuck.unwrap_or_default();
        for j in 0..2 {
            out[4 + j] = thread_event(stuck[j], speeds[j], margins[j]);
        }
        self.kinematics_at(&x.q())?;
        let modes = self.modes.unwrap_or_default();
        for j in 0..2 {
            let l = self.k.link_lengths[j];
            let [min, max] = self.model.strokes[j];
            out[2 * j] = if modes[j].at_lower_stop { min + SWITCH_HYSTERESIS - l } else { l - min };
            out[2 * j + 1] = if modes[j].at_upper_stop { l - (max - SWITCH_HYSTERESIS) } else { max - l };
        }
        Ok(())
    }

    fn handle_event(&mut self, index: usize, _t: f64, _x: &[f64]) {
        if index == 6 {
            self.brake_stuck = self.brake_stuck.map(|s| !s);
            return;
        }
        if index >= 4 {
            let mut stuck = self.threads_stuck.unwrap_or_default();
            stuck[index - 4] = !stuck[index - 4];
            self.threads_stuck = Some(stuck);
            return;
        }
        let mut modes = self.modes.unwrap_or_default();
        let s = &mut modes[index / 2];
        if index.is_multiple_of(2) {
            s.at_lower_stop = !s.at_lower_stop;
        } else {
            s.at_upper_stop = !s.at_upper_stop;
        }
        self.modes = Some(modes);
    }

    /// The hold time, set-point edges and joystick samples, reference starts.
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let mut next: Option<f64> = None;
        let mut take = |b: Option<f64>| {
            if let Some(b) = b.filter(|&b| b > t) {
                next = Some(next.map_or(b, |n: f64| n.min(b)));
            }
        };
        for (d, c) in self.commands.iter().enumerate() {
            take(Some(self.model.controllers[d].parameters.hold_time));
            match c {
                MotorCommand::Speed(s) | MotorCommand::Joystick(_, s) => take(s.next_breakpoint(t)),
                MotorCommand::Position(pc) => take(Some(pc.reference.start())),
            }
        }
        self.motor_failures.iter().for_each(|f| take(*f));
        if let Some(h) = &self.model.hoist {
            take(Some(h.speed_controller.parameters.hold_time));
            take(self.hoist_command.next_breakpoint(t));
        }
        next
    }
}
