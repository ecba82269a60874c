//! The crane assembled from its parts and how it is integrated: the [`parts`] shape,
//! the [`topology`] table, the state [`layout`], the drive and controller [`parameters`]
//! table, the assembly and right-hand side ([`crane`]), the fixed-step reference
//! [`integrator`], the adaptive [`solver`] with its difference [`jacobian`] and its
//! [`linear_solver`], and the steppable [`simulation`].

pub mod base;
pub mod crane;
pub mod hoist;
pub mod integrator;
pub mod jacobian;
pub mod layout;
// AVX2 intrinsics and raw pointers checked once per factorization in the LU's
// refactorization and solves (its module documentation measures why).
#[allow(unsafe_code)]
pub mod linear_solver;
pub mod parameters;
pub mod parts;
pub mod simulation;
// The solver owns its problem and the diffsol solver that borrows it: one lifetime
// extension and the `Send` it implies, justified where they stand.
#[allow(unsafe_code)]
pub mod solver;
pub mod topology;

pub use crane::{Crane, CraneModel, ModelError, MotorCommand, Observation, SimulationError, STATE_DIM};
pub use layout::{CraneState, PartId, StateVector};
pub use simulation::{Simulation, Snapshot};
pub use topology::Motor;
