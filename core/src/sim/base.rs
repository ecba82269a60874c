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

/// The load on its base of a crane at sea (`model.base`) at observation `o`, with
/// `tip_force` \[N\] the external force at the tip: the force \[N\] and the moment about
/// the crane's base point \[N m\], in the platform's axes. From the crane's own rows of
/// the nine-coordinate equations (the generated kinematics with the hull massless): the
/// platform must exert Q = B q̈ + Ḃ q̇ − ½ q̇ᵀ ∂B/∂η q̇ − τ_g − J_tip,ηᵀ F on the crane's
/// platform coordinates, so the crane exerts −Q on the platform; its translations' part
/// is the force, its Euler angles' part E(Θ)ᵀ M with ω = E(Θ) Θ̇ the moment about the
/// platform origin. On a base at rest at η = 0 this is [`base_load`].
pub fn sea_base_load(
    model: &CraneModel,
    o: &Observation,
    tip_force: Vector3<f64>,
) -> Result<BaseLoad, KinematicsError> {
    use crate::kinematics::registry::{PlatformKinematics, PlatformPose};
    use crate::spec::{at_sea, PLATFORM_DOF};
    use nalgebra::{Matrix3, SVector};
    let base = model.base.as_ref().expect("a crane at sea");
    let b = o.base.as_ref().expect("observed at sea");
    let mut q = PlatformPose::zeros();
    q.fixed_rows_mut::<6>(0).copy_from(&b.eta);
    q.fixed_rows_mut::<3>(PLATFORM_DOF).copy_from(&o.q);
    let mut k = PlatformKinematics::default();
    (at_sea().functions.evaluate)(&q, &base.platform.crane_parameters, &mut k)?;
    let mut q_dot = SVector::<f64, 9>::zeros();
    q_dot.fixed_rows_mut::<6>(0).copy_from(&b.eta_dot);
    q_dot.fixed_rows_mut::<3>(PLATFORM_DOF).copy_from(&o.q_dot);
    let mut q_ddot = SVector::<f64, 9>::zeros();
    q_ddot.fixed_rows_mut::<6>(0).copy_from(&b.eta_ddot);
    q_ddot.fixed_rows_mut::<3>(PLATFORM_DOF).copy_from(&o.q_ddot);
    let at_tip = tip_force + o.hoist.map_or(Vector3::zeros(), |h| h.tip_force);
    let mut rows = k.mass_matrix * q_ddot - k.gravity - k.point_jacobians[crate::spec::TIP].transpose() * at_tip;
    for (i, db) in k.dmass_dq.iter().enumerate() {
        let v = db * q_dot;
        rows += v * q_dot[i];
        rows[i] -= 0.5 * q_dot.dot(&v);
    }
    let force = -Vector3::new(rows[0], rows[1], rows[2]);
    let (roll, pitch, yaw) = (b.eta[3], b.eta[4], b.eta[5]);
    let rotation = crate::sim::crane::euler_zyx(roll, pitch, yaw);
    // ω = E Θ̇, the columns the earth-frame axes of roll, pitch and yaw.
    let rz = crate::sim::crane::euler_zyx(0.0, 0.0, yaw);
    let rzy = crate::sim::crane::euler_zyx(0.0, pitch, yaw);
    let e = Matrix3::from_columns(&[rzy.column(0).into(), rz.column(1).into(), Vector3::z()]);
    let generalized = -Vector3::new(rows[3], rows[4], rows[5]);
    let about_origin = e.transpose().lu().solve(&generalized).unwrap_or_else(|| Vector3::repeat(f64::NAN));
    let mount = rotation * Vector3::from(base.platform.vessel.crane_mount);
    let about_mount = about_origin - mount.cross(&force);
    Ok(BaseLoad { force: rotation.transpose() * force, moment: rotation.transpose() * about_mount })
}
