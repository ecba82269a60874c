//! The platform's linear motion response to a regular wave of unit amplitude (its
//! motion RAO), in the frequency domain:
//!
//! H(ω, β) = [−ω² (M + A) + iω (B + B_v + D_m) + (C + K_m)]⁻¹ X(ω, β)
//!
//! with M the rigid-body mass matrix of hull, crane and load (the crane held), A and B
//! the added mass and radiation damping, B_v the viscous damping, C the hydrostatic
//! restoring, K_m and D_m the mooring, X the excitation per metre of wave amplitude
//! (`crate::sea::database`'s phase convention: η_j(t) = a |H_j| cos(ωt + arg H_j)).

use nalgebra::{Matrix6, Vector6};

use crate::sea::database::Complex64;
use crate::sea::vessel::Vessel;

/// The motion RAO of `vessel` with rigid-body mass matrix `m` at frequency `omega`
/// \[rad/s\] and heading `heading` \[rad\], with added mass and radiation damping `ab`
/// (the vessel's own at `omega`, symmetrised, when `None`); `None` outside the database or where the
/// system is singular.
pub fn motion_rao(
    vessel: &Vessel,
    m: &Matrix6<f64>,
    omega: f64,
    heading: f64,
    g: f64,
    ab: Option<(Matrix6<f64>, Matrix6<f64>)>,
) -> Option<Vector6<Complex64>> {
    let (a, b) = match ab {
        Some(ab) => ab,
        None => vessel.radiation_at(omega)?,
    };
    let x = vessel.database.excitation_at(omega, heading)?;
    let damping = b + vessel.other_damping();
    let stiffness = vessel.hydrostatic_stiffness(g) + vessel.mooring_stiffness_matrix();
    let system = Matrix6::from_fn(|i, j| {
        Complex64::new(-omega * omega * (m[(i, j)] + a[(i, j)]) + stiffness[(i, j)], omega * damping[(i, j)])
    });
    system.lu().solve(&Vector6::from_iterator(x))
}
