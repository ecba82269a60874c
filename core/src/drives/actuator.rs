//! The electric screw actuator of section 4.2.2 (fig. 4.10) as a two-port: current and
//! link rate in, force at the link port out. Motor ([`DcMotor`]) → gearbox (ratio n,
//! efficiency η on the effort, eq. 4.23) → trapezoidal screw (lead `TSL`, friction on the
//! screw shaft by eq. 4.24 with the thread's normal force F_N) → the link.
//!
//! The rotor, gearbox and screw inertias are reflected into B(q) by the spec, so the
//! drive is kinematic here: ω_screw = (2π/TSL) ℓ̇, ω_motor = n ω_screw.
//!
//! # Closing the loop through F_N
//!
//! F_N is the axial force in the thread, between nut and rod. Because the drive's
//! inertia m_d sits on the screw side of the thread, that force is not the force the
//! drive applies at the link port but F = F_port − m_d ℓ̈, and both F_port (through the
//! friction) and ℓ̈ (through the dynamics) depend on it. [`thread_forces`] solves this
//! exactly for all links at once: with the port forces F_port = A − C |F| and the
//! dynamics q̈ = B⁻¹(r + Gᵀ F_port), F = W (A − C |F|) − b with W = I − M_d G B⁻¹ Gᵀ and
//! b = M_d (G B⁻¹ r + Ġ q̇), a piecewise-linear system solved over the sign patterns of F.
//! Because W carries only the load side's share of the inertia (the drive inertia
//! dominates), the solution is unique where a massless screw's self-locking friction
//! (2π/TSL·μ ≈ 1.45 > 1 with table 6.2) would give two or none.
//!
//! # Stick mode
//!
//! Eq. 4.24's tanh is zero at rest, so a loaded screw with its motor still creeps at the
//! speed where the smoothed friction carries the load (s ω ≈ 0.85 for the self-locking
//! screws of table 6.2: about 0.3 mm/s at the tip of the held crane). A self-locking
//! thread at rest holds, so a screw has a stick mode ([`crate::sim::crane`] switches it by
//! events, as the brake's): stuck, the thread exerts whatever port force brings the
//! link to rest within [`THREAD_GRIP_TIME`] ([`thread_forces_held`]), as long as the
//! friction that takes, |A − F_port|, stays within the static capacity
//! (2π/TSL) μ_s |F| ([`ScrewActuator::static_friction_factor`]); it sticks again when the
//! screw turns slower than 1/s ([`ScrewActuator::stick_speed`], where the tanh has not
//! reached its static level) with the friction needed [`THREAD_STICK_HYSTERESIS`] inside
//! the capacity.

use nalgebra::{Cholesky, Const, SMatrix, SVector};

pub use crate::drives::friction::Friction;
use crate::drives::motor::DcMotor;
use crate::sim::parts::{defaults, parameter_table, Part, StateDef, EFFICIENCY};

parameter_table! {
    /// The screw actuators' parameters besides the spec's (`LAGR`, `UAGR`, `TSL`,
    /// `n_lower`): gearbox efficiencies (E.1) and the final thread friction of table 6.2.
    pub const PARAMETERS; pub mod param;
    LAGE, "1", EFFICIENCY, 0.83, "lower actuator gearbox efficiency (E.1)";
    UAGE, "1", EFFICIENCY, 0.83, "upper actuator gearbox efficiency (E.1)";
    TS_mu_s, "1", [0.0, 1.0], 0.0023, "trapezoidal screw static friction coefficient (table 6.2)";
    TS_mu_c, "1", [0.0, 1.0], 0.0023, "trapezoidal screw Coulomb friction coefficient (table 6.2)";
    TS_mu_v, "N m s/rad", [0.0, 1.0], 0.0, "trapezoidal screw viscous friction coefficient (table 6.2)";
    TS_s, "s/rad", [1.0, 10000.0], 100.0, "trapezoidal screw friction slope s (table 6.2)";
}

impl Friction {
    /// The final trapezoidal-screw friction of table 6.2 (Coulomb only, μ = 0.0023, s = 100).
    pub const SCREW_TABLE_6_2: Friction = Friction::from_table(defaults::<6>(PARAMETERS).split_at(param::TS_mu_s).1);
}

/// Time constant with which a stuck thread brings its link to rest \[s\]: ℓ̈ = −ℓ̇/T. As
/// the brake's grip ([`crate::drives::brake::GRIP_TIME`]), short against the arms' motion
/// (the slowest pendulum of the load, 2 s) and long against the solver's smallest steps.
pub const THREAD_GRIP_TIME: f64 = 1e-3;

/// Margin \[N\] by which the friction a stuck thread needs must stay inside its static
/// capacity for a sliding thread to stick (the mode's hysteresis, so that breaking away
/// and sticking cannot alternate at one instant): 1 N, against thread forces of
/// hundreds of newtons.
pub const THREAD_STICK_HYSTERESIS: f64 = 1.0;

/// One link's screw drive: `count` identical actuators in parallel on the same link
/// (the long arm's dual lower actuator), each with its own motor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScrewActuator {
    /// The motor of each actuator.
    pub motor: DcMotor,
    /// Gearbox reduction n (`LAGR`, `UAGR`).
    pub gear_ratio: f64,
    /// Gearbox efficiency η on the effort (`LAGE`, `UAGE`), eq. 4.23.
    pub gear_efficiency: f64,
    /// Screw lead [m per revolution] (`TSL`).
    pub lead: f64,
    /// Thread friction, eq. 4.24.
    pub friction: Friction,
    /// Actuators in parallel (`n_lower` for the lower link).
    pub count: f64,
}

impl ScrewActuator {
    /// Screw shaft speed [rad/s] at link rate `link_rate` [m/s].
    pub fn screw_speed(&self, link_rate: f64) -> f64 {
        2.0 * std::f64::consts::PI / self.lead * link_rate
    }

    /// Motor speed [rad/s] at link rate `link_rate` [m/s].
    pub fn motor_speed(&self, link_rate: f64) -> f64 {
        self.gear_ratio * self.screw_speed(link_rate)
    }

    /// Torque one motor delivers to its screw through the gearbox [N m], eq. 4.23.
    pub fn screw_drive_torque(&self, current: f64) -> f64 {
        self.gear_efficiency * self.gear_ratio * self.motor.torque(current)
    }

    /// The port force's part that does not depend on F_N \[N\]: all actuators' screw
    /// torques less the viscous friction, through the lead.
    pub fn driving_force(&self, current: f64, link_rate: f64) -> f64 {
        let omega = self.screw_speed(link_rate);
        let k = 2.0 * std::f64::consts::PI / self.lead;
        self.count * k * (self.screw_drive_torque(current) - self.friction.viscous_coefficient * omega)
    }

    /// Port force lost per newton of total thread force |F| \[1\]: each of the `count`
    /// threads carries |F|/count and loses φ(ω)·|F|/count of torque.
    pub fn friction_factor(&self, link_rate: f64) -> f64 {
        2.0 * std::f64::consts::PI / self.lead * self.friction.normal_force_factor(self.screw_speed(link_rate))
    }

    /// Port force the threads can hold at rest per newton of total thread force |F| \[1\]:
    /// (2π/TSL) μ_s, the static level of eq. 4.24 through the lead.
    pub fn static_friction_factor(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.lead * self.friction.static_coefficient
    }

    /// Link rate below which a sliding thread may stick [m/s]: the screw at 1/s, where
    /// eq. 4.24's tanh is at three quarters of its static level.
    pub fn stick_speed(&self) -> f64 {
        self.lead / (2.0 * std::f64::consts::PI * self.friction.slope)
    }

    /// Force at the link port \[N\] for a given total thread force `thread_force` \[N\].
    pub fn port_force(&self, current: f64, link_rate: f64, thread_force: f64) -> f64 {
        self.driving_force(current, link_rate) - self.friction_factor(link_rate) * thread_force.abs()
    }

    /// di/dt of each motor [A/s] at `voltage` \[V\].
    pub fn current_rate(&self, voltage: f64, current: f64, link_rate: f64) -> f64 {
        self.motor.current_rate(voltage, current, self.motor_speed(link_rate))
    }
}

/// What arrives at a screw drive's ports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScrewInputs {
    /// Motor voltage from the speed controller \[V\].
    pub voltage: f64,
    /// Link rate ℓ̇ from the mechanics [m/s].
    pub link_rate: f64,
}

/// What a screw drive gives at its ports: the port force F_port = A − C |F| as its two
/// coefficients (the thread force F closes the loop, [`thread_forces`]), and the motor
/// speed for the speed controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScrewOutputs {
    /// A: the port force's part that does not depend on the thread force \[N\].
    pub driving_force: f64,
    /// C: port force lost per newton of thread force \[1\].
    pub friction_factor: f64,
    /// Motor speed [rad/s].
    pub motor_speed: f64,
}

/// The states of a screw drive: its motor current (each motor of a dual actuator
/// carries the same).
pub const SCREW_STATES: &[StateDef] =
    &[StateDef { name: "motor_current", unit: "A", description: "armature current of each motor" }];

impl Part for ScrewActuator {
    const STATES: &'static [StateDef] = SCREW_STATES;
    const PARAMETERS: &'static [crate::sim::parts::ParameterDef] = PARAMETERS;
    type Inputs = ScrewInputs;
    type Outputs = ScrewOutputs;

    fn evaluate(&self, inputs: &ScrewInputs, state: &[f64], rates: &mut [f64]) -> ScrewOutputs {
        let current = state[0];
        rates[0] = self.current_rate(inputs.voltage, current, inputs.link_rate);
        ScrewOutputs {
            driving_force: self.driving_force(current, inputs.link_rate),
            friction_factor: self.friction_factor(inputs.link_rate),
            motor_speed: self.motor_speed(inputs.link_rate),
        }
    }
}

/// Why the thread forces could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ThreadForceError {
    /// No sign pattern of the thread forces is consistent.
    #[error("no consistent thread forces (driving forces {driving:?} N)")]
    NoSolution {
        /// The driving forces A \[N\].
        driving: Vec<f64>,
    },
    /// More than one sign pattern is consistent with different forces.
    #[error("thread forces are not unique: {first:?} N and {second:?} N")]
    NotUnique {
        /// One solution \[N\].
        first: Vec<f64>,
        /// Another \[N\].
        second: Vec<f64>,
    },
}

/// The thread forces F of all links (see the module documentation) for driving forces
/// `driving` (A), friction factors `friction` (C), drive masses `drive_mass` (M_d, the
/// drive inertia reflected onto each link's length rate \[kg\]), and the mechanics at the
/// pose: B's Cholesky factor (the caller has it already, for q̇ = B⁻¹p), the link
/// gradients G, `rest` = r (all generalized forces but the link ports, less Ḃq̇) and
/// `centripetal` = Ġq̇ [m/s²]. Returns (F, F_port).
#[allow(clippy::too_many_arguments)]
pub fn thread_forces<const N: usize, const L: usize>(
    driving: &SVector<f64, L>,
    friction: &SVector<f64, L>,
    drive_mass: &SVector<f64, L>,
    mass_factor: &Cholesky<f64, Const<N>>,
    gradients: &SMatrix<f64, L, N>,
    rest: &SVector<f64, N>,
    centripetal: &SVector<f64, L>,
) -> Result<(SVector<f64, L>, SVector<f64, L>), ThreadForceError> {
    thread_forces_held(driving, friction, drive_mass, mass_factor, gradients, rest, centripetal, &[None; L])
}

/// [`thread_forces`] with some threads stuck: a link whose entry of `held` is
/// `Some(a)` has the link acceleration ℓ̈ = a \[m/s²\] (a stuck thread's grip, see
/// [`THREAD_GRIP_TIME`]), and its port force is whatever gives it; the other links
/// slide with F_port = A − C |F|. With F_port = u unknown, ℓ̈ = a₀ + H u (H = G B⁻¹ Gᵀ,
/// a₀ = G B⁻¹ r + Ġq̇) and F = u − M_d ℓ̈ = W u − b; a held row reads H_j u = a − a₀_j,
/// a sliding one u_j + C_j σ_j (W u − b)_j = A_j. Returns (F, F_port).
#[allow(clippy::too_many_arguments)]
pub fn thread_forces_held<const N: usize, const L: usize>(
    driving: &SVector<f64, L>,
    friction: &SVector<f64, L>,
    drive_mass: &SVector<f64, L>,
    mass_factor: &Cholesky<f64, Const<N>>,
    gradients: &SMatrix<f64, L, N>,
    rest: &SVector<f64, N>,
    centripetal: &SVector<f64, L>,
    held: &[Option<f64>; L],
) -> Result<(SVector<f64, L>, SVector<f64, L>), ThreadForceError> {
    if held.iter().any(Option::is_some) {
        return held_thread_forces(driving, friction, drive_mass, mass_factor, gradients, rest, centripetal, held);
    }
    let binv_gt = mass_factor.solve(&gradients.transpose());
    let m_d = SMatrix::<f64, L, L>::from_diagonal(drive_mass);
    let w = SMatrix::<f64, L, L>::identity() - m_d * gradients * binv_gt;
    let b = m_d * (gradients * mass_factor.solve(rest) + centripetal);
    let rhs = w * driving - b;
    let (f, _) = unique_over_sign_patterns(0..(1usize << L), driving, |sigma| {
        // F = W (A − C Σ F) − b  ⇒  (I + W C Σ) F = W A − b.
        let system = SMatrix::<f64, L, L>::identity() + w * SMatrix::from_diagonal(&friction.component_mul(sigma));
        let f = solve(system, rhs)?;
        (0..L).all(|j| sigma[j] * f[j] >= -1e-9 * (1.0 + rhs[j].abs())).then_some((f, f))
    })?;
    let port = driving - friction.component_mul(&f.abs());
    Ok((f, port))
}

/// The one consistent solution over the sign patterns `patterns` (bit j set: link j's
/// thread force negative): `candidate(σ)` gives a pattern's (solution, thread forces)
/// if the solution's signs agree with σ. None is an error, as are two that differ.
fn unique_over_sign_patterns<const L: usize>(
    patterns: impl Iterator<Item = usize>,
    driving: &SVector<f64, L>,
    mut candidate: impl FnMut(&SVector<f64, L>) -> Option<(SVector<f64, L>, SVector<f64, L>)>,
) -> Result<(SVector<f64, L>, SVector<f64, L>), ThreadForceError> {
    let mut found: Option<(SVector<f64, L>, SVector<f64, L>)> = None;
    for pattern in patterns {
        let sigma = SVector::<f64, L>::from_fn(|j, _| if pattern >> j & 1 == 1 { -1.0 } else { 1.0 });
        let Some((x, f)) = candidate(&sigma) else { continue };
        match &found {
            None => found = Some((x, f)),
            Some((y, _)) if (y - x).norm() <= 1e-9 * (1.0 + x.norm()) => {}
            Some((_, g)) => {
                return Err(ThreadForceError::NotUnique { first: g.as_slice().to_vec(), second: f.as_slice().to_vec() })
            }
        }
    }
    found.ok_or_else(|| ThreadForceError::NoSolution { driving: driving.as_slice().to_vec() })
}

/// [`thread_forces_held`] with at least one link held (see there).
#[allow(clippy::too_many_arguments)]
fn held_thread_forces<const N: usize, const L: usize>(
    driving: &SVector<f64, L>,
    friction: &SVector<f64, L>,
    drive_mass: &SVector<f64, L>,
    mass_factor: &Cholesky<f64, Const<N>>,
    gradients: &SMatrix<f64, L, N>,
    rest: &SVector<f64, N>,
    centripetal: &SVector<f64, L>,
    held: &[Option<f64>; L],
) -> Result<(SVector<f64, L>, SVector<f64, L>), ThreadForceError> {
    let h = gradients * mass_factor.solve(&gradients.transpose());
    let a0 = gradients * mass_factor.solve(rest) + centripetal;
    let m_d = SMatrix::<f64, L, L>::from_diagonal(drive_mass);
    let w = SMatrix::<f64, L, L>::identity() - m_d * h;
    let b = m_d * a0;
    // Held links take no sign: only the patterns with their bits clear.
    let patterns = (0..(1usize << L)).filter(|pattern| (0..L).all(|j| held[j].is_none() || pattern >> j & 1 == 0));
    let (u, f) = unique_over_sign_patterns(patterns, driving, |sigma| {
        let mut system = SMatrix::<f64, L, L>::zeros();
        let mut rhs = SVector::<f64, L>::zeros();
        for j in 0..L {
            match held[j] {
                Some(acceleration) => {
                    system.set_row(j, &h.row(j));
                    rhs[j] = acceleration - a0[j];
                }
                None => {
                    let c = friction[j] * sigma[j];
                    system.set_row(j, &(w.row(j) * c));
                    system[(j, j)] += 1.0;
                    rhs[j] = driving[j] + c * b[j];
                }
            }
        }
        let u = solve(system, rhs)?;
        let f = w * u - b;
        (0..L)
            .all(|j| held[j].is_some() || sigma[j] * f[j] >= -1e-9 * (1.0 + driving[j].abs() + b[j].abs()))
            .then_some((u, f))
    })?;
    Ok((f, u))
}

/// Gaussian elimination with partial pivoting for a small dense system; `None` if singular.
fn solve<const L: usize>(mut a: SMatrix<f64, L, L>, mut b: SVector<f64, L>) -> Option<SVector<f64, L>> {
    let scale = a.abs().max().max(f64::MIN_POSITIVE);
    for col in 0..L {
        let pivot = (col..L).max_by(|&i, &j| a[(i, col)].abs().total_cmp(&a[(j, col)].abs()))?;
        if a[(pivot, col)].abs() <= 1e-14 * scale {
            return None;
        }
        a.swap_rows(col, pivot);
        b.swap_rows(col, pivot);
        for row in col + 1..L {
            let factor = a[(row, col)] / a[(col, col)];
            for k in col..L {
                a[(row, k)] -= factor * a[(col, k)];
            }
            b[row] -= factor * b[col];
        }
    }
    for col in (0..L).rev() {
        let tail: f64 = (col + 1..L).map(|k| a[(col, k)] * b[k]).sum();
        b[col] = (b[col] - tail) / a[(col, col)];
    }
    Some(b)
}
