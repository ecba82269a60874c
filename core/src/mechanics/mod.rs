//! Rigid-body mechanics of a spec in the thesis's state-space (IC-field) form,
//! sections 2.3.2 and 4.1.6: the state is the pose q and the generalized momentum
//! p = B(q) q̇, and
//!
//! ```text
//! q̇ = B(q)⁻¹ p
//! ṗ = ½ q̇ᵀ (∂B/∂qₖ) q̇ + τ_g + Σᵢ (∂ℓᵢ/∂q)ᵀ Fᵢ + τ + J_tipᵀ F_tip
//! ```
//!
//! with τ_g = −∂V/∂q, Fᵢ the axial force of link i (positive pushing its pins apart),
//! τ efforts acting directly on the coordinates (the slew torque on θ1) and F_tip a
//! force at a named point. The ports are bond-graph style: [`Efforts`] in, [`Flows`]
//! (q̇, link length rates, point velocity) out. B is factorised by Cholesky once per
//! evaluation; nothing here allocates. The lumped hoisting [`wire`] hangs from a point
//! of the crane and acts on it through that point's port.

pub mod wire;

use nalgebra::{SMatrix, SVector, Vector3};

use crate::kinematics::Kinematics;

/// Why the mechanics cannot be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MechanicsError {
    /// B(q) is not positive definite (masses or inertias overridden to nonsense).
    #[error("the mass matrix is not positive definite at q = {q:?} rad")]
    MassMatrixNotPositiveDefinite {
        /// The pose \[rad\].
        q: Vec<f64>,
    },
}

/// Efforts applied at the ports of the mechanics, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Efforts<const N: usize, const L: usize> {
    /// Axial force of each link \[N\], positive pushing its pins apart.
    pub link_forces: SVector<f64, L>,
    /// Efforts acting directly on the coordinates [N m] (for example the slew torque on θ1).
    pub coordinate_torques: SVector<f64, N>,
    /// Force at the chosen point (the tip) in world axes \[N\].
    pub point_force: Vector3<f64>,
}

impl<const N: usize, const L: usize> Default for Efforts<N, L> {
    fn default() -> Self {
        Efforts { link_forces: SVector::zeros(), coordinate_torques: SVector::zeros(), point_force: Vector3::zeros() }
    }
}

/// Flows at the ports and the state derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flows<const N: usize, const L: usize> {
    /// Generalized velocity q̇ = B⁻¹ p [rad/s].
    pub q_dot: SVector<f64, N>,
    /// ṗ [N m].
    pub p_dot: SVector<f64, N>,
    /// Length rate of each link ℓ̇ = (∂ℓ/∂q) q̇ [m/s].
    pub link_rates: SVector<f64, L>,
    /// Velocity of the chosen point [m/s].
    pub point_velocity: Vector3<f64>,
}

/// Evaluates q̇ and ṗ from the kinematics `k` at the current pose, the momentum `p`
/// and the `efforts`; `point` selects the named point that carries `point_force`.
pub fn flows<const N: usize, const L: usize, const P: usize>(
    k: &Kinematics<N, L, P>,
    p: &SVector<f64, N>,
    efforts: &Efforts<N, L>,
    point: usize,
    q: &SVector<f64, N>,
) -> Result<Flows<N, L>, MechanicsError> {
    let chol = k
        .mass_matrix
        .cholesky()
        .ok_or_else(|| MechanicsError::MassMatrixNotPositiveDefinite { q: q.as_slice().to_vec() })?;
    let q_dot = chol.solve(p);
    Ok(Flows {
        q_dot,
        p_dot: momentum_rate(k, &q_dot, efforts, point),
        link_rates: k.link_length_gradients * q_dot,
        point_velocity: k.point_jacobians[point] * q_dot,
    })
}

/// ṗ = ½ q̇ᵀ (∂B/∂qₖ) q̇ + τ_g + Σᵢ (∂ℓᵢ/∂q)ᵀ Fᵢ + τ + J_pointᵀ F_point at velocity `q_dot`
/// (eq. 2.21 with the efforts at the ports) [N m].
pub fn momentum_rate<const N: usize, const L: usize, const P: usize>(
    k: &Kinematics<N, L, P>,
    q_dot: &SVector<f64, N>,
    efforts: &Efforts<N, L>,
    point: usize,
) -> SVector<f64, N> {
    let mut p_dot = k.gravity
        + k.link_length_gradients.transpose() * efforts.link_forces
        + efforts.coordinate_torques
        + k.point_jacobians[point].transpose() * efforts.point_force;
    for (i, db) in k.dmass_dq.iter().enumerate() {
        p_dot[i] += 0.5 * q_dot.dot(&(db * q_dot));
    }
    p_dot
}

/// Kinetic energy ½ pᵀ q̇ \[J\], including the reflected drive inertias that are part of B.
pub fn kinetic_energy<const N: usize, const L: usize>(p: &SVector<f64, N>, flows: &Flows<N, L>) -> f64 {
    0.5 * p.dot(&flows.q_dot)
}

/// The generalized momentum p = B q̇ of a velocity [N m s].
pub fn momentum<const N: usize, const L: usize, const P: usize>(
    k: &Kinematics<N, L, P>,
    q_dot: &SVector<f64, N>,
) -> SVector<f64, N> {
    k.mass_matrix * q_dot
}

/// Link forces that hold the arms still against `tau` (gravity and load), solving
/// (∂ℓ/∂q)ᵀ F = −τ over the coordinates the links drive, in the least-squares sense
/// when the links do not span every coordinate. Returns `None` if the links cannot
/// balance the load (singular geometry).
pub fn static_link_forces<const N: usize, const L: usize>(
    link_length_gradients: &SMatrix<f64, L, N>,
    tau: &SVector<f64, N>,
) -> Option<SVector<f64, L>> {
    let a = link_length_gradients * link_length_gradients.transpose();
    a.cholesky().map(|c| c.solve(&(link_length_gradients * -tau)))
}
