//! The crane simulator: a constant [`CraneModel`] (a `knuckle_boom` configuration, its
//! parameters with overrides, the drives and controllers) and a mutable state vector,
//! composed through the generalized coordinates as the thesis's bond graph composes
//! its submodels (fig. 4.18): the mechanics ([`crate::mechanics`]) take the port
//! forces of the two screw actuators ([`crate::actuator`]) and the slew torque
//! ([`crate::slew_drive`]); the motors are run by their speed controllers
//! ([`crate::controller`]) with the stop signals of the limit switches
//! ([`crate::limit_switches`]).
//!
//! The state x (15 values) is q (3), p (3), the motor currents of the lower, upper and
//! slew drives (3; the dual lower motors of the long arm are identical and carry one
//! current each) and the two states of each speed controller (6).

use nalgebra::{SMatrix, SVector, Vector3};

use crate::actuator::{thread_forces, Friction, ScrewActuator, ThreadForceError};
use crate::controller::{corrected_set_point, SpeedController, SpeedControllerParameters, SpeedControllerState};
use crate::integrator::System;
use crate::kinematics::KinematicsError;
use crate::limit_switches::{stop_signals, StopSignals};
use crate::motor::DcMotor;
use crate::slew_drive::SlewDrive;
use crate::specs::knuckle_boom;

/// Dimension of the simulator's state vector.
pub const STATE_DIM: usize = 15;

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
    #[error("unknown parameter `{name}`; closest: {suggestions:?}")]
    UnknownParameter {
        /// The name given.
        name: String,
        /// Known names close to it.
        suggestions: Vec<String>,
    },
    /// No such configuration.
    #[error("no configuration `{0}` in knuckle_boom (known: long, short)")]
    UnknownConfiguration(String),
}

/// Normalized speed set-points in [−1, 1] of the three motors.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SetPoints {
    /// Lower actuator(s).
    pub lower: f64,
    /// Upper actuator.
    pub upper: f64,
    /// Slew drive.
    pub slew: f64,
}

/// The constant part of a simulation: configuration, parameters, drives, controllers.
#[derive(Debug, Clone)]
pub struct CraneModel {
    /// Configuration name.
    pub configuration: String,
    /// Values of the spec's parameters [SI], by [`knuckle_boom::PARAMETERS`] index.
    pub parameters: [f64; knuckle_boom::NPARAM],
    /// The lower actuator(s).
    pub lower: ScrewActuator,
    /// The upper actuator.
    pub upper: ScrewActuator,
    /// The slew drive.
    pub slew: SlewDrive,
    /// Speed controllers: lower, upper, slew.
    pub controllers: [SpeedController; 3],
    /// Drive inertia reflected onto each link's length rate [kg].
    pub link_drive_masses: [f64; 2],
    /// Stroke `[min, max]` of each link [m].
    pub strokes: [[f64; 2]; 2],
}

impl CraneModel {
    /// The thesis crane in `configuration` (`long` or `short`) with a load `m0` [kg] at
    /// the tip, appendix E.1 values, the final friction of tables 6.2 and 6.3, the
    /// controllers of tables 4.1 and 4.2 on a 36 V supply.
    pub fn thesis(configuration: &str, load: f64) -> Result<CraneModel, SimulationError> {
        let info = knuckle_boom::SPEC
            .configuration(configuration)
            .ok_or_else(|| SimulationError::UnknownConfiguration(configuration.into()))?;
        let mut parameters: [f64; knuckle_boom::NPARAM] = info.values.try_into().expect("one value per parameter");
        parameters[index("m0")] = load;
        Ok(Self::from_parameters(configuration, parameters))
    }

    /// The thesis crane as [`CraneModel::thesis`] builds it, with every spec parameter
    /// given (by [`knuckle_boom::PARAMETERS`] index) instead of the configuration's.
    pub fn from_parameters(configuration: &str, parameters: [f64; knuckle_boom::NPARAM]) -> CraneModel {
        let v = |name: &str| parameters[index(name)];
        let motor = DcMotor::RE50;
        let screw = |ratio: f64, count: f64| ScrewActuator {
            motor,
            gear_ratio: ratio,
            gear_efficiency: 0.83,
            lead: v("TSL"),
            friction: Friction::SCREW_TABLE_6_2,
            count,
        };
        let supply = 36.0;
        let control =
            SpeedController { parameters: SpeedControllerParameters::table_4_2(supply, motor.no_load_rpm(supply)) };
        CraneModel {
            configuration: configuration.into(),
            parameters,
            lower: screw(v("LAGR"), v("n_lower")),
            upper: screw(v("UAGR"), 1.0),
            slew: SlewDrive {
                gear_ratio: v("BGR"),
                pinion_teeth: v("SRSGT"),
                ring_teeth: v("SRLGT"),
                ..SlewDrive::LAB_CRANE
            },
            controllers: [control; 3],
            link_drive_masses: knuckle_boom::link_drive_inertias(&parameters),
            strokes: [[v("A1Min"), v("A1Max")], [v("A2Min"), v("A2Max")]],
        }
    }

    /// Overrides a spec parameter by name (SI units) and rebuilds what depends on it.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), SimulationError> {
        let i = knuckle_boom::SPEC.parameter_index(name).ok_or_else(|| SimulationError::UnknownParameter {
            name: name.into(),
            suggestions: crate::cli::closest(name, knuckle_boom::SPEC.parameters.iter().map(|p| p.name)),
        })?;
        let mut parameters = self.parameters;
        parameters[i] = value;
        let controllers = self.controllers;
        *self = Self::from_parameters(&self.configuration, parameters);
        self.controllers = controllers;
        Ok(())
    }

    /// The initial state at pose `q` [rad], at rest, motors off.
    pub fn initial_state(&self, q: Vector3<f64>) -> StateVector {
        let mut x = StateVector::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&q);
        x
    }
}

fn index(name: &str) -> usize {
    knuckle_boom::SPEC.parameter_index(name).unwrap_or_else(|| panic!("knuckle_boom declares `{name}`"))
}

/// Everything observable at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// q [rad].
    pub q: Vector3<f64>,
    /// q̇ [rad/s].
    pub q_dot: Vector3<f64>,
    /// q̈ [rad/s²].
    pub q_ddot: Vector3<f64>,
    /// Link lengths [m].
    pub link_lengths: [f64; 2],
    /// Link rates [m/s].
    pub link_rates: [f64; 2],
    /// Forces at the link ports [N] (all actuators of a link together).
    pub link_forces: [f64; 2],
    /// Thread forces [N].
    pub thread_forces: [f64; 2],
    /// Slew torque on θ1 [N m].
    pub slew_torque: f64,
    /// Motor voltages: lower, upper, slew [V].
    pub voltages: [f64; 3],
    /// Motor currents [A].
    pub currents: [f64; 3],
    /// Motor speeds [rad/s].
    pub motor_speeds: [f64; 3],
    /// Set-points after the stop correction [1].
    pub set_points: [f64; 3],
    /// Stop signals of the two links.
    pub stops: [StopSignals; 2],
    /// Tip position [m].
    pub tip: Vector3<f64>,
    /// Tip velocity [m/s].
    pub tip_velocity: Vector3<f64>,
}

/// The simulator's right-hand side: a model, a set-point signal and the workspace.
pub struct Crane<'a, F: FnMut(f64) -> SetPoints> {
    /// The model.
    pub model: &'a CraneModel,
    /// Set-points as functions of time.
    pub set_points: F,
    k: knuckle_boom::Output,
    tip: usize,
}

impl<'a, F: FnMut(f64) -> SetPoints> Crane<'a, F> {
    /// A simulator of `model` run by `set_points`.
    pub fn new(model: &'a CraneModel, set_points: F) -> Self {
        let tip = knuckle_boom::SPEC.point_index("tip").expect("knuckle_boom has a tip");
        Crane { model, set_points, k: knuckle_boom::Output::default(), tip }
    }

    /// Evaluates every quantity at `(t, x)`; the state derivative is its second part.
    pub fn observe(&mut self, t: f64, x: &StateVector) -> Result<(Observation, StateVector), SimulationError> {
        let m = self.model;
        let q: Vector3<f64> = x.fixed_rows::<3>(0).into_owned();
        let p: Vector3<f64> = x.fixed_rows::<3>(3).into_owned();
        let currents = [x[6], x[7], x[8]];
        knuckle_boom::parametric::evaluate(&q, &m.parameters, &mut self.k)?;
        let k = &self.k;
        let chol = k.mass_matrix.cholesky().ok_or_else(|| SimulationError::MassMatrix(q.as_slice().to_vec()))?;
        let q_dot = chol.solve(&p);
        let g = k.link_length_gradients;
        let rates = g * q_dot;
        let lengths = [k.link_lengths[0], k.link_lengths[1]];
        let stops = [stop_signals(lengths[0], m.strokes[0]), stop_signals(lengths[1], m.strokes[1])];
        let sp = (self.set_points)(t);
        let set_points = [
            corrected_set_point(sp.lower, stops[0].at_lower_stop, stops[0].at_upper_stop),
            corrected_set_point(sp.upper, stops[1].at_lower_stop, stops[1].at_upper_stop),
            sp.slew,
        ];
        let motor_speeds = [m.lower.motor_speed(rates[0]), m.upper.motor_speed(rates[1]), m.slew.motor_speed(q_dot[0])];
        let mut voltages = [0.0; 3];
        let mut dx = StateVector::zeros();
        for d in 0..3 {
            let state = SpeedControllerState { integral: x[9 + 2 * d], derivative_state: x[10 + 2 * d] };
            let out = m.controllers[d].evaluate(t, set_points[d], motor_speeds[d], currents[d], &state);
            voltages[d] = out.voltage;
            dx[9 + 2 * d] = out.rates.integral;
            dx[10 + 2 * d] = out.rates.derivative_state;
        }
        dx[6] = m.lower.current_rate(voltages[0], currents[0], rates[0]);
        dx[7] = m.upper.current_rate(voltages[1], currents[1], rates[1]);
        dx[8] = m.slew.current_rate(voltages[2], currents[2], q_dot[0]);

        // Generalized forces other than the link ports: r = ½ q̇ᵀ ∂B q̇ + τ_g + e₁ T_slew.
        let slew_torque = m.slew.slew_torque(currents[2], q_dot[0]);
        let mut rest = k.gravity;
        rest[0] += slew_torque;
        let mut b_dot = SMatrix::<f64, 3, 3>::zeros();
        for i in 0..3 {
            rest[i] += 0.5 * q_dot.dot(&(k.dmass_dq[i] * q_dot));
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
            &k.mass_matrix,
            &g,
            &(rest - b_dot * q_dot),
            &centripetal,
        )?;
        let p_dot = rest + g.transpose() * ports;
        let q_ddot = chol.solve(&(p_dot - b_dot * q_dot));
        dx.fixed_rows_mut::<3>(0).copy_from(&q_dot);
        dx.fixed_rows_mut::<3>(3).copy_from(&p_dot);
        let tip = self.tip;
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
                tip: k.point_positions[tip],
                tip_velocity: k.point_jacobians[tip] * q_dot,
            },
            dx,
        ))
    }
}

impl<F: FnMut(f64) -> SetPoints> System<STATE_DIM> for Crane<'_, F> {
    type Error = SimulationError;
    fn derivative(&mut self, t: f64, x: &StateVector) -> Result<StateVector, SimulationError> {
        self.observe(t, x).map(|(_, dx)| dx)
    }
}
