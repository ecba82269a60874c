//! The crane on a moving base: the nine-coordinate mechanics of the crane-at-sea spec
//! (q = (η, θ), η the platform's surge, sway, heave, roll, pitch, yaw) reduced to the
//! crane's three rows, so that the drives, the threads' stick modes and the stops work
//! on θ as on a fixed base.
//!
//! With P = B(q) q̇ the nine momenta (B with the added mass A in its platform block),
//! Lagrange's equations in the Hamiltonian form of eq. 2.21 are Ṗ = ½ q̇ᵀ ∂B/∂q q̇ +
//! τ_g + Q, and B q̈ = Ṗ − Ḃ q̇. The crane's state keeps its three momenta p_θ.
//!
//! - `prescribed`: η(t), η̇(t), η̈(t) are given. θ̇ = B_θθ⁻¹(p_θ − B_θη η̇), and
//!   B_θθ θ̈ = Ṗ_θ − (Ḃq̇)_θ − B_θη η̈: the crane's rows of the nine-coordinate equations
//!   with the base's accelerations as inputs.
//! - `floating`: the platform's η and P_η are states (after the hoist's). From the
//!   block form of B q̇ = P, θ̇ = S⁻¹(p_θ − B_θη B_ηη⁻¹ P_η) and η̇ = B_ηη⁻¹(P_η − B_ηθ θ̇)
//!   with S = B_θθ − B_θη B_ηη⁻¹ B_ηθ, and S θ̈ = Ṗ_θ − (Ḃq̇)_θ − B_θη B_ηη⁻¹ rη with
//!   rη = Ṗ_η − (Ḃq̇)_η; Ṗ_η holds the platform's forces ([`PlatformModel::forces`]) and
//!   the tip force's share J_tip,ηᵀ F. The crane's drives act between the platform and
//!   the arms through θ alone (the links' lengths do not depend on η), so the threads'
//!   forces are solved with S in place of B.
//!
//! Either way the crane's mechanics ([`Crane::observe_factored`]) gets a 3×3 mass matrix
//! (B_θθ or S), the gravity and Jacobians of its rows, and [`BaseTerms`]: its rates, the
//! velocity products of the nine coordinates and the base's share of θ̈.

use std::sync::Arc;

use nalgebra::{Cholesky, Const, Matrix3, SMatrix, SVector, Vector3, Vector6};

use super::*;
use crate::control::compensation::{ArmCompensation, CarriedTip};
use crate::kinematics::registry::{CraneKinematics, PlatformKinematics, PlatformPose};
use crate::sea::load::{LoadBody, LoadWaterForces};
use crate::sea::motion::{PrescribedMotion, WaveResponse};
use crate::sea::mru::{point_motion, MotionSample, Mru};
use crate::sea::platform::PlatformModel;
use crate::spec::{at_sea, PLATFORM_DOF};

/// How the crane's base moves.
#[derive(Debug, Clone, PartialEq)]
pub enum BaseMotion {
    /// The base follows a given motion.
    Prescribed(Box<PrescribedMotion>),
    /// The base moves as the platform's motion RAOs say in its sea (the steady linear
    /// response, [`BaseModel::response`]).
    Response,
    /// The base moves as another model says, step by step ([`Crane::external_base`]:
    /// an FMU's `vesselPosition`, `vesselVelocity`, `vesselAcceleration`).
    External,
    /// The platform floats, coupled both ways with the crane.
    Floating,
}

/// The crane's moving base: how it moves and the platform it is.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseModel {
    /// How it moves.
    pub motion: BaseMotion,
    /// The platform: vessel, hull, the spec's values, the sea.
    pub platform: PlatformModel,
    /// The initial η and η̇ of a floating platform (at rest) or of one moved by
    /// another model \[m, rad; per s\].
    pub initial: [Vector6<f64>; 2],
    /// The motion of [`BaseMotion::Response`]: the RAOs of the platform, the crane held
    /// at its initial pose, in the platform's sea.
    pub response: Option<WaveResponse>,
    /// The motion reference unit that measures the base's motion for the heave
    /// compensation.
    pub mru: Mru,
    /// The load as a body in the water ([`crate::sea::load`]); `None`: a point mass
    /// that the water does not touch.
    pub load_body: Option<LoadBody>,
}

/// The floating platform's states after the crane's and the hoist's: η, then P_η.
pub const PLATFORM_STATES: usize = 2 * PLATFORM_DOF;

impl BaseModel {
    /// The radiation memory's states, after η and P_η (floating only).
    pub fn memory_len(&self) -> usize {
        self.platform.vessel.memory.as_ref().map_or(0, |m| m.state_len())
    }

    /// η, η̇, η̈ at `t` of a prescribed base; `None` for a floating one.
    pub fn given_motion(&self, t: f64) -> Option<[Vector6<f64>; 3]> {
        match &self.motion {
            BaseMotion::Prescribed(m) => Some(m.at(t)),
            BaseMotion::Response => self.response.as_ref().map(|r| r.at(t)),
            BaseMotion::Floating | BaseMotion::External => None,
        }
    }

    /// The water's forces on the load of `hoist` in its `tail` at `t` (a load body).
    pub fn load_water(&self, hoist: &crate::sim::hoist::HoistModel, t: f64, tail: &[f64]) -> LoadWaterForces {
        let Some(body) = &self.load_body else { return LoadWaterForces::NONE };
        let (p, v) = hoist.load_motion(tail);
        let platform = &self.platform;
        body.forces(&platform.components, platform.waves.heading(), hoist.gravity, (&p, &v), t)
    }

    /// Its states: η and P_η when floating, none when prescribed.
    pub fn state_len(&self) -> usize {
        match self.motion {
            BaseMotion::Floating => PLATFORM_STATES + self.memory_len(),
            BaseMotion::Prescribed(_) | BaseMotion::Response | BaseMotion::External => 0,
        }
    }

    /// Name and unit of each of its states.
    pub fn state_names(&self) -> Vec<(String, &'static str)> {
        if self.state_len() == 0 {
            return Vec::new();
        }
        let names = ["surge", "sway", "heave", "roll", "pitch", "yaw"];
        let coordinates =
            names.iter().enumerate().map(|(i, n)| (format!("platform.{n}"), if i < 3 { "m" } else { "rad" }));
        let momenta =
            names.iter().enumerate().map(|(i, n)| (format!("platform.p_{n}"), if i < 3 { "N s" } else { "N m s" }));
        let memory = (0..self.memory_len()).map(|k| (format!("platform.radiation_{}", k + 1), "1"));
        coordinates.chain(momenta).chain(memory).collect()
    }
}

/// A base motion another model gives at a time t₀: η, η̇, η̈ there, extended in time at
/// that acceleration (η(t) = η₀ + η̇₀ (t − t₀) + ½ η̈₀ (t − t₀)²) until the next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExternalBase {
    /// t₀ \[s\].
    pub t0: f64,
    /// η₀, η̇₀, η̈₀ \[m, rad; per s; per s²\].
    pub motion: [Vector6<f64>; 3],
}

impl ExternalBase {
    /// At rest at η = 0 from t = 0.
    pub const REST: ExternalBase = ExternalBase { t0: 0.0, motion: [Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0); 3] };

    /// η, η̇, η̈ at `t`.
    pub fn at(&self, t: f64) -> [Vector6<f64>; 3] {
        let [eta, eta_dot, eta_ddot] = self.motion;
        let h = t - self.t0;
        [eta + eta_dot * h + eta_ddot * (0.5 * h * h), eta_dot + eta_ddot * h, eta_ddot]
    }
}

/// The platform's motion at one state, for the observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseObservation {
    /// η \[m, rad\].
    pub eta: Vector6<f64>,
    /// η̇ [m/s, rad/s].
    pub eta_dot: Vector6<f64>,
    /// η̈ [m/s², rad/s²].
    pub eta_ddot: Vector6<f64>,
    /// The wave elevation at the platform origin \[m\].
    pub wave_elevation: f64,
    /// The tip in the platform frame \[m\].
    pub tip_in_platform: Vector3<f64>,
    /// What the motion reference unit gives.
    pub mru: MotionSample,
    /// The tip's velocity in the earth frame as the heave compensation estimates it
    /// from the unit and the crane's encoders [m/s]
    /// ([`crate::control::compensation::CarriedTip::tip_velocity`]).
    pub tip_velocity_measured: Vector3<f64>,
    /// The platform's forces on η (hydrostatic, hydrodynamic, mooring, waves) \[N, N m\];
    /// zero when prescribed.
    pub platform_forces: Vector6<f64>,
    /// The water's forces on the load (none without a load body or in the air).
    pub load_water: LoadWaterForces,
}

/// What the moving base gives the crane's mechanics at one state (see the module
/// documentation).
#[derive(Debug, Clone, Copy)]
pub(super) struct BaseTerms {
    /// θ̇ [rad/s].
    pub q_dot: Vector3<f64>,
    /// ½ q̇ᵀ ∂B/∂θₖ q̇ over all nine rates [N m].
    pub velocity_forces: Vector3<f64>,
    /// (Ḃq̇)_θ and the base's share of B θ̈ [N m].
    pub accelerations: Vector3<f64>,
    /// The tip's velocity in the earth frame [m/s].
    pub tip_velocity: Vector3<f64>,
}

/// The nine-coordinate state of one evaluation: kept between the kinematics and the
/// forces of a right-hand side.
#[derive(Debug, Clone)]
pub(super) struct BaseWorkspace {
    pub k: Box<PlatformKinematics>,
    pub q_dot: SVector<f64, 9>,
    pub eta: Vector6<f64>,
    pub eta_ddot_given: Vector6<f64>,
    /// (Ḃq̇) and ½ q̇ᵀ ∂B/∂qₖ q̇ over the nine coordinates.
    pub b_dot_q_dot: SVector<f64, 9>,
    pub velocity_forces: SVector<f64, 9>,
    /// B_ηη (with A) factored, and B_θη.
    pub platform_factor: Option<Cholesky<f64, Const<6>>>,
    pub coupling: SMatrix<f64, 3, 6>,
    /// rη = Ṗ_η − (Ḃq̇)_η, and Ṗ_η's parts, after [`Crane::base_forces`].
    pub r_eta: Vector6<f64>,
    pub p_eta_dot: Vector6<f64>,
    pub platform_forces: Vector6<f64>,
    pub t: f64,
    /// The waves' excitation and the time it is for.
    pub excitation: (f64, Vector6<f64>),
    /// The radiation memory's states and their force on η.
    pub memory: Vec<f64>,
    pub memory_force: Vector6<f64>,
    /// The tip in the platform frame, the MRU's sample (its acceleration only when
    /// sampled) and the tip's velocity the compensation estimates from it.
    pub tip_in_platform: Vector3<f64>,
    pub mru_sample: MotionSample,
    pub tip_velocity_measured: Vector3<f64>,
    /// The tip's earth-frame position as the MRU and the encoders give it, and the
    /// arms' compensation's set-points by motor.
    pub tip_measured: Vector3<f64>,
    pub arm_set_points: [f64; 3],
    /// The water's forces on the load at the last evaluation.
    pub load_water: LoadWaterForces,
}

impl Default for BaseWorkspace {
    fn default() -> Self {
        BaseWorkspace {
            k: Box::default(),
            q_dot: SVector::zeros(),
            eta: Vector6::zeros(),
            eta_ddot_given: Vector6::zeros(),
            b_dot_q_dot: SVector::zeros(),
            velocity_forces: SVector::zeros(),
            platform_factor: None,
            coupling: SMatrix::zeros(),
            r_eta: Vector6::zeros(),
            p_eta_dot: Vector6::zeros(),
            platform_forces: Vector6::zeros(),
            t: f64::NAN,
            excitation: (f64::NAN, Vector6::zeros()),
            memory: Vec::new(),
            memory_force: Vector6::zeros(),
            tip_in_platform: Vector3::zeros(),
            mru_sample: point_motion(&Vector3::zeros(), &Vector6::zeros(), &Vector6::zeros(), &Vector6::zeros()),
            tip_velocity_measured: Vector3::zeros(),
            tip_measured: Vector3::zeros(),
            arm_set_points: [0.0; 3],
            load_water: LoadWaterForces::NONE,
        }
    }
}

impl Crane {
    /// The base's offset in the state: after the crane's and the hoist's states.
    pub(super) fn base_offset(&self) -> usize {
        STATE_DIM + self.model.hoist.map_or(0, |h| h.state_len())
    }

    /// The nine-coordinate kinematics at `(t, x)` into the workspace, the crane's
    /// three-coordinate view of them into `self.k` (mass matrix B_θθ or S, its rows'
    /// gravity, Jacobians and link terms, the tip in the earth frame), and the factor
    /// of that mass matrix with the [`BaseTerms`] (their forces still without the
    /// tip force's share: [`Crane::base_forces`]).
    pub(super) fn base_kinematics(
        &mut self,
        t: f64,
        x: &[f64],
        base: &Arc<BaseModel>,
    ) -> Result<(Cholesky<f64, Const<3>>, BaseTerms), SimulationError> {
        let crane_state = crane_part(x);
        let (theta, p_theta) = (crane_state.q(), crane_state.p());
        let offset = self.base_offset();
        let (eta, given) = match &base.motion {
            BaseMotion::External => {
                let [eta, eta_dot, eta_ddot] = self.external_base.at(t);
                (eta, Some((eta_dot, eta_ddot)))
            }
            BaseMotion::Prescribed(_) | BaseMotion::Response => {
                let [eta, eta_dot, eta_ddot] = base.given_motion(t).expect("a prescribed motion");
                (eta, Some((eta_dot, eta_ddot)))
            }
            BaseMotion::Floating => (Vector6::from_column_slice(&x[offset..offset + PLATFORM_DOF]), None),
        };
        let mut q = PlatformPose::zeros();
        q.fixed_rows_mut::<6>(0).copy_from(&eta);
        q.fixed_rows_mut::<3>(PLATFORM_DOF).copy_from(&theta);
        let w = &mut self.sea;
        w.eta = eta;
        (at_sea().functions.evaluate)(&q, &base.platform.parameters, &mut w.k)?;
        let k = &w.k;
        let mut b = k.mass_matrix;
        if given.is_none() {
            let mut platform_block = b.fixed_view_mut::<6, 6>(0, 0);
            platform_block += &base.platform.added_mass;
        }
        let b_tt: Matrix3<f64> = b.fixed_view::<3, 3>(6, 6).into();
        let b_te: SMatrix<f64, 3, 6> = b.fixed_view::<3, 6>(6, 0).into();
        let not_definite = || SimulationError::MassMatrix(q.as_slice().to_vec());
        let (chol, eta_dot, theta_dot) = match given {
            Some((eta_dot, eta_ddot)) => {
                w.eta_ddot_given = eta_ddot;
                w.platform_factor = None;
                let chol = b_tt.cholesky().ok_or_else(not_definite)?;
                let theta_dot = chol.solve(&(p_theta - b_te * eta_dot));
                (chol, eta_dot, theta_dot)
            }
            None => {
                // Known only once the forces are: the MRU's acceleration channel of a
                // continuous unit is taken in the observation.
                w.eta_ddot_given = Vector6::zeros();
                let b_ee: nalgebra::Matrix6<f64> = b.fixed_view::<6, 6>(0, 0).into();
                let platform = b_ee.cholesky().ok_or_else(not_definite)?;
                let p_eta = Vector6::from_column_slice(&x[offset + PLATFORM_DOF..offset + PLATFORM_STATES]);
                if let Some(m) = &base.platform.vessel.memory {
                    let z = &x[offset + PLATFORM_STATES..offset + PLATFORM_STATES + m.state_len()];
                    w.memory.clear();
                    w.memory.extend_from_slice(z);
                    w.memory_force = m.forces(z);
                }
                let schur = b_tt - b_te * platform.solve(&b_te.transpose());
                let chol = schur.cholesky().ok_or_else(not_definite)?;
                let theta_dot = chol.solve(&(p_theta - b_te * platform.solve(&p_eta)));
                let eta_dot = platform.solve(&(p_eta - b_te.transpose() * theta_dot));
                w.platform_factor = Some(platform);
                (chol, eta_dot, theta_dot)
            }
        };
        w.coupling = b_te;
        w.q_dot.fixed_rows_mut::<6>(0).copy_from(&eta_dot);
        w.q_dot.fixed_rows_mut::<3>(PLATFORM_DOF).copy_from(&theta_dot);
        w.b_dot_q_dot = SVector::zeros();
        for (i, db) in k.dmass_dq.iter().enumerate() {
            let v = db * w.q_dot;
            w.velocity_forces[i] = 0.5 * w.q_dot.dot(&v);
            w.b_dot_q_dot += v * w.q_dot[i];
        }
        // The crane's view: its rows and columns; the velocity products, the base's
        // accelerations and the tip's velocity come in the terms.
        let crane_mass = if given.is_some() { b_tt } else { chol.l() * chol.l().transpose() };
        crane_view(&mut self.k, k, crane_mass);
        self.k_pose = Vector3::repeat(f64::NAN);
        let tip_velocity = k.point_jacobians[TIP] * w.q_dot;
        // The tip as the crane's own encoders see it: in its base's frame.
        let rotation = euler_zyx(eta[3], eta[4], eta[5]);
        w.tip_in_platform = rotation.transpose() * (k.point_positions[TIP] - eta.fixed_rows::<3>(0));
        self.crane_tip = Some(w.tip_in_platform - Vector3::from(base.platform.vessel.crane_mount));
        // What the compensation knows of the tip's motion: on the solver's right-hand
        // sides only when something compensates, always for an observation.
        if self.hoist_command.compensation || self.arm_compensation.is_some() || !self.rates_only {
            let mru = &base.mru;
            w.mru_sample = match (self.external_mru, self.mru_queue.current) {
                (Some(sample), _) => sample,
                (None, Some(sample)) if mru.is_sampled() => sample,
                _ => mru.measure(0, &point_motion(&mru.point, &eta, &eta_dot, &w.eta_ddot_given)),
            };
            let jacobian = rotation.transpose() * k.point_jacobians[TIP].fixed_view::<3, 3>(0, PLATFORM_DOF);
            let carried = CarriedTip::new(&w.mru_sample, &mru.point, &w.tip_in_platform);
            w.tip_velocity_measured = carried.tip_velocity(&(jacobian * theta_dot));
            w.tip_measured = carried.position;
            if let Some(arms) = &self.arm_compensation {
                let rates = arms.coordinate_rates(&carried.position, &carried.velocity, &(carried.attitude * jacobian));
                w.arm_set_points = arm_set_points(&self.model, &self.k, &rates);
            }
        }
        let terms = BaseTerms {
            q_dot: theta_dot,
            velocity_forces: w.velocity_forces.fixed_rows::<3>(PLATFORM_DOF).into(),
            accelerations: Vector3::zeros(),
            tip_velocity,
        };
        Ok((chol, terms))
    }

    /// Completes `terms` once the tip force `tip_force` (earth frame) is known: the
    /// platform's Ṗ_η when floating, and the base's share of the crane's accelerations.
    pub(super) fn base_forces(&mut self, t: f64, base: &BaseModel, tip_force: &Vector3<f64>, terms: &mut BaseTerms) {
        let w = &mut self.sea;
        let b_dot_theta: Vector3<f64> = w.b_dot_q_dot.fixed_rows::<3>(PLATFORM_DOF).into();
        terms.accelerations = b_dot_theta
            + match &w.platform_factor {
                None => w.coupling * w.eta_ddot_given,
                Some(platform) => {
                    let k = &w.k;
                    let tip_share: Vector6<f64> =
                        k.point_jacobians[TIP].fixed_view::<3, 6>(0, 0).transpose() * tip_force;
                    let eta_dot: Vector6<f64> = w.q_dot.fixed_rows::<6>(0).into();
                    // The excitation at t, kept for the difference Jacobian's columns,
                    // which all share the time.
                    if w.excitation.0 != t {
                        w.excitation = (t, base.platform.excitation_at(t));
                    }
                    w.platform_forces = base.platform.forces(&w.eta, &eta_dot, &w.excitation.1);
                    if base.platform.vessel.memory.is_some() {
                        w.platform_forces += w.memory_force;
                    }
                    w.p_eta_dot = w.velocity_forces.fixed_rows::<6>(0)
                        + k.gravity.fixed_rows::<6>(0)
                        + tip_share
                        + w.platform_forces;
                    w.r_eta = w.p_eta_dot - w.b_dot_q_dot.fixed_rows::<6>(0);
                    w.coupling * platform.solve(&w.r_eta)
                }
            };
        w.t = t;
    }
}

impl Crane {
    /// The platform's motion once the crane's accelerations `theta_ddot` are known, and
    /// its state derivative (η̇, Ṗ_η) written into `dx` when floating.
    pub(super) fn base_observation(
        &self,
        base: &BaseModel,
        theta_ddot: &Vector3<f64>,
        dx: &mut [f64],
    ) -> BaseObservation {
        let w = &self.sea;
        let eta_dot: Vector6<f64> = w.q_dot.fixed_rows::<6>(0).into();
        let eta_ddot = match &w.platform_factor {
            None => w.eta_ddot_given,
            Some(platform) => {
                let offset = self.base_offset();
                dx[offset..offset + PLATFORM_DOF].copy_from_slice(eta_dot.as_slice());
                dx[offset + PLATFORM_DOF..offset + PLATFORM_STATES].copy_from_slice(w.p_eta_dot.as_slice());
                if let Some(m) = &base.platform.vessel.memory {
                    let n = m.state_len();
                    m.rates(&w.memory, &eta_dot, &mut dx[offset + PLATFORM_STATES..offset + PLATFORM_STATES + n]);
                }
                platform.solve(&(w.r_eta - w.coupling.transpose() * theta_ddot))
            }
        };
        let mru = &base.mru;
        let mru_sample = if mru.is_sampled() || self.external_mru.is_some() {
            w.mru_sample
        } else {
            mru.measure(0, &point_motion(&mru.point, &w.eta, &eta_dot, &eta_ddot))
        };
        BaseObservation {
            eta: w.eta,
            eta_dot,
            eta_ddot,
            wave_elevation: base.platform.wave_elevation(w.t),
            tip_in_platform: w.tip_in_platform,
            platform_forces: w.platform_forces,
            mru: mru_sample,
            tip_velocity_measured: w.tip_velocity_measured,
            load_water: w.load_water,
        }
    }
}

impl Crane {
    /// The tip's acceleration in the earth frame at the state `o` was observed at (the
    /// workspace holds its kinematics): J q̈ + J̇ q̇ over the nine coordinates, J̇ q̇ as
    /// the forward difference of the generated tip Jacobian along q̇ over 1 µ(m, rad)
    /// (for output, not on the right-hand side's path).
    pub(super) fn base_tip_acceleration(&mut self, o: &Observation) -> Result<Vector3<f64>, SimulationError> {
        let b = o.base.as_ref().expect("observed at sea");
        let base = self.model.base.clone().expect("at sea");
        let w = &mut self.sea;
        let mut q_ddot = SVector::<f64, 9>::zeros();
        q_ddot.fixed_rows_mut::<6>(0).copy_from(&b.eta_ddot);
        q_ddot.fixed_rows_mut::<3>(PLATFORM_DOF).copy_from(&o.q_ddot);
        let mut acceleration = w.k.point_jacobians[TIP] * q_ddot;
        let speed = w.q_dot.norm();
        if speed > 0.0 {
            let h = 1e-6 / speed;
            let mut q = PlatformPose::zeros();
            q.fixed_rows_mut::<6>(0).copy_from(&w.eta);
            q.fixed_rows_mut::<3>(PLATFORM_DOF).copy_from(&o.q);
            let velocity = w.k.point_jacobians[TIP] * w.q_dot;
            (at_sea().functions.evaluate)(&(q + h * w.q_dot), &base.platform.parameters, &mut w.k)?;
            acceleration += (w.k.point_jacobians[TIP] * w.q_dot - velocity) / h;
        }
        Ok(acceleration)
    }
}

/// Each motor's speed set-point \[1\] that drives the coordinate rates `rates` [rad/s] of
/// `model` at the kinematics `k` (the links' rates through their gradients): the motor
/// speed over its controller's `MaxRpm`, limited to [−1, 1].
fn arm_set_points(model: &CraneModel, k: &CraneKinematics, rates: &Vector3<f64>) -> [f64; 3] {
    std::array::from_fn(|d| {
        let row = &crate::sim::topology::TOPOLOGY[d];
        let motor_speed = match row.drive {
            DriveConnection::Screw(c) => {
                let link_rate = k.link_length_gradients.row(c.link).dot(&rates.transpose());
                model.screw(row.motor).expect("a screw").motor_speed(link_rate)
            }
            DriveConnection::Slew => model.slew.motor_speed(rates[row.coordinate]),
        };
        let max_speed = model.controllers[d].parameters.max_rpm * std::f64::consts::PI / 30.0;
        (motor_speed / max_speed).clamp(-1.0, 1.0)
    })
}

impl Crane {
    /// Makes the motors of [`MotorCommand::Compensation`] hold the tip in the earth
    /// `axes` (x, y, z) with gain `gain` [1/s] at its point in state `x` at time `t`, as
    /// the MRU measures it there (at sea).
    pub fn compensate_arms(&mut self, axes: [bool; 3], gain: f64, t: f64, x: &[f64]) -> Result<(), SimulationError> {
        self.arm_compensation = None;
        let mut dx = vec![0.0; x.len()];
        self.observe_full(t, x, &mut dx)?;
        self.arm_compensation = Some(ArmCompensation { axes, gain, point: self.sea.tip_measured });
        Ok(())
    }
}

/// The crane's three-coordinate view of the nine-coordinate kinematics `k` into `c`:
/// the mass matrix `mass` (B_θθ or its Schur complement), no ∂B/∂q (the velocity
/// products come in [`BaseTerms`]), the crane's rows of the gravity, the link terms and
/// the points' Jacobians in the crane's columns, the points in the earth frame.
fn crane_view(c: &mut CraneKinematics, k: &PlatformKinematics, mass: Matrix3<f64>) {
    c.mass_matrix = mass;
    c.dmass_dq = [Matrix3::zeros(); 3];
    c.gravity = k.gravity.fixed_rows::<3>(PLATFORM_DOF).into();
    c.link_lengths = k.link_lengths;
    c.link_length_gradients = k.link_length_gradients.fixed_view::<2, 3>(0, PLATFORM_DOF).into();
    for j in 0..2 {
        c.link_length_hessians[j] = k.link_length_hessians[j].fixed_view::<3, 3>(PLATFORM_DOF, PLATFORM_DOF).into();
    }
    c.point_positions = k.point_positions;
    for (i, jac) in k.point_jacobians.iter().enumerate() {
        c.point_jacobians[i] = jac.fixed_view::<3, 3>(0, PLATFORM_DOF).into();
    }
    c.potential_energy = k.potential_energy;
}

/// R = Rz(ψ) Ry(θ) Rx(φ), the platform's attitude (Fossen eq. 2.18).
pub fn euler_zyx(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}
