//! What the crane exerts on its base (the deck or foundation under the slewing ring):
//! the force and moment a vessel model needs, from Newton's and Euler's laws for the
//! whole crane. With P and L the linear and angular momentum (about the world origin) of
//! every body, link and point mass of the spec, W = M g its weight and F the forces at the
//! tip (the external tip force and the wire's pull),
//!
//! ```text
//! Ṗ = F_base + W + F            →  F_crane = −F_base = W + F − Ṗ
//! L̇ = M_base + c×W + r_tip×F    →  M_crane = −M_base = (Σ m r)×g + r_tip×F − L̇
//! ```
//!
//! Ṗ and L̇ come from the generated momentum matrix A(q) and its derivatives
//! (`knuckle_boom::parametric::momentum`): (Ṗ, L̇) = A q̈ + Σₖ (∂A/∂qₖ) q̇ₖ q̇. The slew
//! drive's torque and the ring's friction act between the base and the crane, so they are
//! in M_crane's z part. Left out: the spin of the motor rotors and screws (the drive
//! inertias of B, whose axes the spec does not give): at most J ω̇ ≈ 5.6·10⁻⁵ kg m² ·
//! 5500 rad/s² ≈ 0.3 N m (the RE50 rotor at its fastest in lab test 1), against a
//! weight moment of about 800 N m.

use nalgebra::Vector3;

use crate::kinematics::registry::CRANE_COORDINATES;
use crate::kinematics::{KinematicsError, Momentum};
use crate::sim::crane::{CraneModel, Observation};
use crate::spec::{crane, param};

/// The force \[N\] and moment \[N m\] the crane exerts on its base, world axes, the moment
/// about the world origin (the slewing ring's centre on the deck).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseLoad {
    /// Force on the base \[N\]: at rest, the weight of crane and load (negative z).
    pub force: Vector3<f64>,
    /// Moment on the base about the world origin \[N m\].
    pub moment: Vector3<f64>,
}

/// The load on the base at observation `o` of `model`, with `tip_force` \[N\] the
/// external force at the tip (the wire's pull is taken from `o`).
pub fn base_load(model: &CraneModel, o: &Observation, tip_force: Vector3<f64>) -> Result<BaseLoad, KinematicsError> {
    let mut m = Momentum::<{ CRANE_COORDINATES }>::default();
    let values = model.mechanics_parameters();
    (crane().functions.momentum)(&o.q, values, &mut m)?;
    let rate = m.rate(&o.q_dot, &o.q_ddot);
    let gravity = Vector3::new(0.0, 0.0, -values[param().g]);
    let at_tip = tip_force + o.hoist.map_or(Vector3::zeros(), |h| h.tip_force);
    Ok(BaseLoad {
        force: m.total_mass * gravity + at_tip - rate.fixed_rows::<3>(0),
        moment: m.mass_moment.cross(&gravity) + o.tip.cross(&at_tip) - rate.fixed_rows::<3>(3),
    })
}
