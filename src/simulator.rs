//! The crane simulator: a constant [`CraneModel`] (a `knuckle_boom` configuration, its
//! parameters with overrides, the drives and controllers) and a mutable state vector,
//! composed through the generalized coordinates as the thesis's bond graph composes
//! its submodels (fig. 4.18): the mechanics ([`crate::mechanics`]) take the port
//! forces of the two screw actuators ([`crate::actuator`]) and the slew torque
//! ([`crate::slew_drive`]); the motors are run by their speed controllers
//! ([`crate::controller`]) with the stop signals of the limit switches
//! ([`crate::limit_switches`]).
//!
//! The state x (21 values) is q (3), p (3), the motor currents of the lower, upper and
//! slew drives (3; the dual lower motors of the long arm are identical and carry one
//! current each), the two states of each speed controller (6) and the two states of
//! each motor's position controller (6; idle unless that motor tracks a position).
//!
//! The stop switches are discrete modes of the right-hand side: between events they are
//! constant, and the crane's [`Hybrid::events`] gives the signed distances whose zeros
//! switch them, so the solver locates each switching instant instead of stepping
//! across it. Time discontinuities (set-point edges, the start-up hold, reference
//! starts, joystick samples) are listed by its [`Hybrid::next_breakpoint`].

use nalgebra::{SMatrix, SVector, Vector3};

use crate::actuator::{thread_forces, ScrewActuator, ThreadForceError};
use crate::controller::{corrected_set_point, PidState, SpeedController};
use crate::integrator::{Hybrid, System};
use crate::joystick::Channel;
use crate::kinematics::KinematicsError;
use crate::limit_switches::{stop_signals, StopSignals};
use crate::mechanics::{momentum_rate, Efforts};
use crate::parameters::{default_drive_values, drive_parameter_index, Drive, DriveValues, DRIVE_PARAMETERS};
use crate::position_controller::PositionController;
use crate::signal::Signal;
use crate::slew_drive::SlewDrive;
use crate::specs::knuckle_boom;

/// Dimension of the simulator's state vector.
pub const STATE_DIM: usize = 21;

/// The state vector.
pub type StateVector = SVector<f64, STATE_DIM>;

/// Why the simulator's right-hand side failed.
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
    /// A parameter override names no parameter.
    #[error("unknown parameter `{name}`{}", crate::naming::did_you_mean(.suggestions))]
    UnknownParameter {
        /// The name given.
        name: String,
        /// Known names close to it.
        suggestions: Vec<String>,
    },
    /// A parameter value that is not admissible.
    #[error("parameter `{name}` = {value}: {reason}")]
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
}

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

/// The constant part of a simulation: configuration, parameters, drives, controllers.
#[derive(Debug, Clone)]
pub struct CraneModel {
    /// Configuration name.
    pub configuration: String,
    /// Values of the spec's parameters \[SI\], by [`knuckle_boom::PARAMETERS`] index.
    pub parameters: [f64; knuckle_boom::NPARAM],
    /// Values of the drive and controller parameters \[SI\], by [`DRIVE_PARAMETERS`] index.
    pub drive_parameters: DriveValues,
    /// The lower actuator(s).
    pub lower: ScrewActuator,
    /// The upper actuator.
    pub upper: ScrewActuator,
    /// The slew drive.
    pub slew: SlewDrive,
    /// Speed controllers: lower, upper, slew.
    pub controllers: [SpeedController; 3],
    /// Drive inertia reflected onto each link's length rate \[kg\].
    pub link_drive_masses: [f64; 2],
    /// Stroke `[min, max]` of each link \[m\].
    pub strokes: [[f64; 2]; 2],
}

impl CraneModel {
    /// The thesis crane in `configuration` (`long` or `short`) with a load `m0` \[kg\] at
    /// the tip, appendix E.1 values, the final friction of tables 6.2 and 6.3, the
    /// controllers of tables 4.1 and 4.2 on a 36 V supply.
    pub fn thesis(configuration: &str, load: f64) -> Result<CraneModel, SimulationError> {
        let info = knuckle_boom::SPEC
            .configuration(configuration)
            .ok_or_else(|| SimulationError::UnknownConfiguration(configuration.into()))?;
        let mut parameters: [f64; knuckle_boom::NPARAM] = info.values.try_into().expect("one value per parameter");
        parameters[index("m0")] = load;
        let model = Self::from_parameters(configuration, parameters, default_drive_values());
        model.validate()?;
        Ok(model)
    }

    /// The thesis crane as [`CraneModel::thesis`] builds it, with every spec parameter
    /// (by [`knuckle_boom::PARAMETERS`] index) and every drive parameter (by
    /// [`DRIVE_PARAMETERS`] index) given. Not validated: see [`CraneModel::validate`].
    pub fn from_parameters(
        configuration: &str,
        parameters: [f64; knuckle_boom::NPARAM],
        drive_parameters: DriveValues,
    ) -> CraneModel {
        let v = |name: &str| parameters[index(name)];
        let d = Drive(&drive_parameters);
        let motor = d.motor();
        let screw = |ratio: f64, efficiency: f64, count: f64| ScrewActuator {
            motor,
            gear_ratio: ratio,
            gear_efficiency: efficiency,
            lead: v("TSL"),
            friction: d.friction("TS"),
            count,
        };
        let control = SpeedController { parameters: d.speed_controller(&motor) };
        CraneModel {
            configuration: configuration.into(),
            parameters,
            drive_parameters,
            lower: screw(v("LAGR"), d.get("LAGE"), v("n_lower")),
            upper: screw(v("UAGR"), d.get("UAGE"), 1.0),
            slew: SlewDrive {
                motor,
                gear_ratio: v("BGR"),
                gear_efficiency: d.get("BGE"),
                pinion_teeth: v("SRSGT"),
                ring_teeth: v("SRLGT"),
                friction: d.friction("SR"),
                normal_force: d.get("SR_FN"),
            },
            controllers: [control; 3],
            link_drive_masses: knuckle_boom::link_drive_inertias(&parameters),
            strokes: [[v("A1Min"), v("A1Max")], [v("A2Min"), v("A2Max")]],
        }
    }

    /// Overrides a parameter by name (SI units): a spec parameter
    /// ([`knuckle_boom::PARAMETERS`]) or a drive or controller parameter
    /// ([`DRIVE_PARAMETERS`]); rebuilds what depends on it and validates the result.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), SimulationError> {
        let mut parameters = self.parameters;
        let mut drive = self.drive_parameters;
        if let Some(i) = knuckle_boom::SPEC.parameter_index(name) {
            parameters[i] = value;
        } else if let Some(i) = drive_parameter_index(name) {
            drive[i] = value;
        } else {
            return Err(SimulationError::UnknownParameter {
                name: name.into(),
                suggestions: crate::naming::closest(name, parameter_names()),
            });
        }
        let model = Self::from_parameters(&self.configuration, parameters, drive);
        model.validate()?;
        *self = model;
        Ok(())
    }

    /// Checks every value: finite; masses and inertias (units `kg`, `kg m^2`) not
    /// negative; strokes with min < max; drive parameters within their ranges.
    pub fn validate(&self) -> Result<(), SimulationError> {
        let bad = |name: &str, value: f64, reason: &str| SimulationError::InvalidParameter {
            name: name.into(),
            value,
            reason: reason.into(),
        };
        for (p, &value) in knuckle_boom::PARAMETERS.iter().zip(&self.parameters) {
            if !value.is_finite() {
                return Err(bad(p.name, value, "not a finite number"));
            }
            if matches!(p.unit, "kg" | "kg m^2") && value < 0.0 {
                return Err(bad(p.name, value, &format!("a {} cannot be negative", p.description)));
            }
        }
        for (p, &value) in DRIVE_PARAMETERS.iter().zip(&self.drive_parameters) {
            if !(value >= p.range[0] && value <= p.range[1]) {
                return Err(bad(
                    p.name,
                    value,
                    &format!("{} must be in [{}, {}] {}", p.description, p.range[0], p.range[1], p.unit),
                ));
            }
        }
        for (j, [min, max]) in self.strokes.iter().enumerate() {
            if min >= max {
                let name = ["A1Min", "A2Min"][j];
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
            .or_else(|| drive_parameter_index(name).map(|i| self.drive_parameters[i]))
    }

    /// The initial state at pose `q` \[rad\], at rest, motors off.
    pub fn initial_state(&self, q: Vector3<f64>) -> StateVector {
        let mut x = StateVector::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&q);
        x
    }
}

/// Every parameter name a model takes: the spec's, then the drive table's.
pub fn parameter_names() -> impl Iterator<Item = &'static str> {
    knuckle_boom::PARAMETERS.iter().map(|p| p.name).chain(DRIVE_PARAMETERS.iter().map(|p| p.name))
}

fn index(name: &str) -> usize {
    knuckle_boom::SPEC.parameter_index(name).unwrap_or_else(|| panic!("knuckle_boom declares `{name}`"))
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
}

/// Offset of a motor's speed-controller states in the state vector.
const SPEED_STATES: usize = 9;
/// Offset of a motor's position-controller states in the state vector.
const POSITION_STATES: usize = 15;
/// Width of the numerical hysteresis of a stop switch that has tripped \[m\]: it releases
/// 1 µm inside the stroke, so that the event that set it cannot fire again at once.
pub const SWITCH_HYSTERESIS: f64 = 1e-6;

/// The discrete part of the simulator's state: constant between events and breakpoints.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DiscreteState {
    /// The stop switches as modes; `None` before the first segment (then they are
    /// evaluated from the link lengths).
    pub modes: Option<[StopSignals; 2]>,
    /// Start of the current segment \[s\]; `None` before the first (then piecewise-constant
    /// signals are evaluated at t).
    pub segment_start: Option<f64>,
}

/// The simulator's right-hand side: a model, what drives each motor, the discrete
/// modes of the current segment and the workspace.
pub struct Crane<'a> {
    /// The model.
    pub model: &'a CraneModel,
    /// What drives the lower, upper and slew motors.
    pub commands: [MotorCommand; 3],
    /// External force on the tip in world axes \[N\]: the port the wire will use; zero by
    /// default (the load `m0` hangs rigidly at the tip until then).
    pub tip_force: Vector3<f64>,
    k: knuckle_boom::Output,
    /// The pose `k` holds the kinematics of (NaN: none).
    k_pose: Vector3<f64>,
    tip: usize,
    /// The stop switches as discrete modes; `None` evaluates them from the lengths.
    modes: Option<[StopSignals; 2]>,
    /// Start of the current segment; `None` evaluates piecewise-constant signals at t.
    segment_start: Option<f64>,
}

impl<'a> Crane<'a> {
    /// A simulator of `model` with its motors driven by `commands` (lower, upper, slew).
    pub fn new(model: &'a CraneModel, commands: [MotorCommand; 3]) -> Self {
        let tip = knuckle_boom::SPEC.point_index("tip").expect("knuckle_boom has a tip");
        Crane {
            model,
            commands,
            tip_force: Vector3::zeros(),
            k: knuckle_boom::Output::default(),
            k_pose: Vector3::repeat(f64::NAN),
            tip,
            modes: None,
            segment_start: None,
        }
    }

    /// The discrete state of the current segment.
    pub fn discrete_state(&self) -> DiscreteState {
        DiscreteState { modes: self.modes, segment_start: self.segment_start }
    }

    /// Restores a discrete state from [`Crane::discrete_state`], to observe a recorded
    /// state as the solver saw it.
    pub fn set_discrete_state(&mut self, state: DiscreteState) {
        (self.modes, self.segment_start) = (state.modes, state.segment_start);
    }

    /// Puts the kinematics of pose `q` in the workspace, unless it holds them already
    /// (the event functions are asked at the states the right-hand side just saw).
    fn kinematics_at(&mut self, q: &Vector3<f64>) -> Result<(), SimulationError> {
        if *q != self.k_pose {
            self.k_pose = Vector3::repeat(f64::NAN);
            knuckle_boom::parametric::evaluate(q, &self.model.parameters, &mut self.k)?;
            self.k_pose = *q;
        }
        Ok(())
    }

    /// Evaluates every quantity at `(t, x)`; the state derivative is its second part.
    pub fn observe(&mut self, t: f64, x: &StateVector) -> Result<(Observation, StateVector), SimulationError> {
        let m = self.model;
        let q: Vector3<f64> = x.fixed_rows::<3>(0).into_owned();
        let p: Vector3<f64> = x.fixed_rows::<3>(3).into_owned();
        let currents = [x[6], x[7], x[8]];
        self.kinematics_at(&q)?;
        let k = &self.k;
        let chol = k.mass_matrix.cholesky().ok_or_else(|| SimulationError::MassMatrix(q.as_slice().to_vec()))?;
        let q_dot = chol.solve(&p);
        let g = k.link_length_gradients;
        let rates = g * q_dot;
        let lengths = [k.link_lengths[0], k.link_lengths[1]];
        let stops = self
            .modes
            .unwrap_or_else(|| [stop_signals(lengths[0], m.strokes[0]), stop_signals(lengths[1], m.strokes[1])]);
        let tip = k.point_positions[self.tip];
        let tip_velocity = k.point_jacobians[self.tip] * q_dot;
        let held_t = self.segment_start.unwrap_or(t);
        let mut dx = StateVector::zeros();
        let mut references = [f64::NAN; 3];
        let mut tracking_errors = [f64::NAN; 3];
        let mut set_points = [0.0; 3];
        for d in 0..3 {
            let stop = (d < 2).then(|| stops[d]);
            set_points[d] = match &self.commands[d] {
                MotorCommand::Speed(signal) => signal.at(held_t),
                MotorCommand::Position(pc) => {
                    let state = PidState {
                        integral: x[POSITION_STATES + 2 * d],
                        derivative_state: x[POSITION_STATES + 2 * d + 1],
                    };
                    let out = pc.evaluate(t, tip[pc.quantity.axis()], &state);
                    dx[POSITION_STATES + 2 * d] = out.rates.integral;
                    dx[POSITION_STATES + 2 * d + 1] = out.rates.derivative_state;
                    references[d] = out.reference;
                    tracking_errors[d] = out.error;
                    out.set_point
                }
                MotorCommand::Joystick(channel, counts) => {
                    let counts = counts.at(held_t);
                    let stopped = stop.is_some_and(|s| channel.stopped(counts, s.at_lower_stop, s.at_upper_stop));
                    if stopped {
                        0.0
                    } else {
                        channel.set_point(counts)
                    }
                }
            };
            if let Some(s) = stop {
                set_points[d] = corrected_set_point(set_points[d], s.at_lower_stop, s.at_upper_stop);
            }
        }
        let motor_speeds = [m.lower.motor_speed(rates[0]), m.upper.motor_speed(rates[1]), m.slew.motor_speed(q_dot[0])];
        let mut voltages = [0.0; 3];
        for d in 0..3 {
            let state = PidState { integral: x[SPEED_STATES + 2 * d], derivative_state: x[SPEED_STATES + 2 * d + 1] };
            // The start-up hold is a time discontinuity: evaluated at the segment start.
            let controller_t = if held_t < m.controllers[d].parameters.hold_time { held_t } else { t };
            let out = m.controllers[d].evaluate(controller_t, set_points[d], motor_speeds[d], currents[d], &state);
            voltages[d] = out.voltage;
            dx[SPEED_STATES + 2 * d] = out.rates.integral;
            dx[SPEED_STATES + 2 * d + 1] = out.rates.derivative_state;
        }
        dx[6] = m.lower.current_rate(voltages[0], currents[0], rates[0]);
        dx[7] = m.upper.current_rate(voltages[1], currents[1], rates[1]);
        dx[8] = m.slew.current_rate(voltages[2], currents[2], q_dot[0]);

        // Generalized forces other than the link ports:
        // r = ½ q̇ᵀ ∂B q̇ + τ_g + e₁ T_slew + J_tipᵀ F_tip.
        let slew_torque = m.slew.slew_torque(currents[2], q_dot[0]);
        let efforts = Efforts {
            link_forces: SVector::zeros(),
            coordinate_torques: Vector3::new(slew_torque, 0.0, 0.0),
            point_force: self.tip_force,
        };
        let rest = momentum_rate(k, &q_dot, &efforts, self.tip);
        let mut b_dot = SMatrix::<f64, 3, 3>::zeros();
        for i in 0..3 {
            b_dot += k.dmass_dq[i] * q_dot[i];
        }
        let centripetal = SVector::<f64, 2>::from_fn(|j, _| q_dot.dot(&(k.link_length_hessians[j] * q_dot)));
        let driving = SVector::<f64, 2>::new(
            m.lower.driving_force(currents[0], rates[0]),
            m.upper.driving_force(currents[1], rates[1]),
        );
        let friction = SVector::<f64, 2>::new(m.lower.friction_factor(rates[0]), m.upper.friction_factor(rates[1]));
        let (threads, ports) = thread_forces(
            &driving,
            &friction,
            &SVector::from(m.link_drive_masses),
            &chol,
            &g,
            &(rest - b_dot * q_dot),
            &centripetal,
        )?;
        let p_dot = rest + g.transpose() * ports;
        let q_ddot = chol.solve(&(p_dot - b_dot * q_dot));
        dx.fixed_rows_mut::<3>(0).copy_from(&q_dot);
        dx.fixed_rows_mut::<3>(3).copy_from(&p_dot);
        Ok((
            Observation {
                q,
                q_dot,
                q_ddot,
                link_lengths: lengths,
                link_rates: [rates[0], rates[1]],
                link_forces: [ports[0], ports[1]],
                thread_forces: [threads[0], threads[1]],
                slew_torque,
                voltages,
                currents,
                motor_speeds,
                set_points,
                stops,
                tip,
                tip_velocity,
                references,
                tracking_errors,
            },
            dx,
        ))
    }

    /// [`Crane::observe`] and the tip acceleration [m/s²]: J q̈ + J̇ q̇, with J̇ q̇ as the
    /// forward difference of the generated tip Jacobian along q̇ over 1 µrad (relative
    /// error about 1e-6; for output, not on the right-hand side's path).
    pub fn observe_with_tip_acceleration(
        &mut self,
        t: f64,
        x: &StateVector,
    ) -> Result<(Observation, Vector3<f64>), SimulationError> {
        let (o, _) = self.observe(t, x)?;
        // `observe` left the kinematics of q in the workspace.
        let mut acceleration = self.k.point_jacobians[self.tip] * o.q_ddot;
        let speed = o.q_dot.norm();
        if speed > 0.0 {
            let h = 1e-6 / speed;
            self.kinematics_at(&(o.q + h * o.q_dot))?;
            let ahead = self.k.point_jacobians[self.tip] * o.q_dot;
            acceleration += (ahead - o.tip_velocity) / h;
        }
        Ok((o, acceleration))
    }
}

impl System<STATE_DIM> for Crane<'_> {
    type Error = SimulationError;
    fn derivative(&mut self, t: f64, x: &StateVector) -> Result<StateVector, SimulationError> {
        self.observe(t, x).map(|(_, dx)| dx)
    }
}

impl Hybrid<STATE_DIM> for Crane<'_> {
    const EVENTS: usize = 4;

    fn begin_segment(&mut self, t: f64, x: &StateVector) -> Result<(), SimulationError> {
        self.segment_start = Some(t);
        if self.modes.is_none() {
            let q: Vector3<f64> = x.fixed_rows::<3>(0).into_owned();
            self.kinematics_at(&q)?;
            let m = self.model;
            self.modes = Some([
                stop_signals(self.k.link_lengths[0], m.strokes[0]),
                stop_signals(self.k.link_lengths[1], m.strokes[1]),
            ]);
        }
        Ok(())
    }

    /// The signed distances whose zeros switch the stop modes, in the order lower
    /// link's lower switch, its upper switch, upper link's lower switch, its upper
    /// switch: each positive while its switch keeps its current state.
    fn events(&mut self, _t: f64, x: &StateVector, out: &mut [f64]) -> Result<(), SimulationError> {
        let q: Vector3<f64> = x.fixed_rows::<3>(0).into_owned();
        self.kinematics_at(&q)?;
        let modes = self.modes.unwrap_or_default();
        for j in 0..2 {
            let l = self.k.link_lengths[j];
            let [min, max] = self.model.strokes[j];
            out[2 * j] = if modes[j].at_lower_stop { min + SWITCH_HYSTERESIS - l } else { l - min };
            out[2 * j + 1] = if modes[j].at_upper_stop { l - (max - SWITCH_HYSTERESIS) } else { max - l };
        }
        Ok(())
    }

    fn handle_event(&mut self, index: usize, _t: f64, _x: &StateVector) {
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
        next
    }
}
