//! The crane assembled from its parts and how it is integrated: the [`parts`] shape,
//! the [`topology`] table, the state [`layout`], the drive and controller [`parameters`]
//! table, the assembly and right-hand side ([`crane`]), the fixed-step reference
//! [`integrator`], the adaptive [`solver`] with its difference [`jacobian`] (its LU on
//! the wire is the `knuckle-sparse-lu` crate's), and the steppable [`simulation`].

pub mod base;
pub mod crane;
pub mod hoist;
pub mod integrator;
pub mod jacobian;
pub mod layout;
pub mod parameters;
pub mod parts;
pub mod simulation;
// The solver shares its system with diffsol's closures through an `Rc` and is sent
// between threads as a whole (an FMU's importer steps it from a thread pool): one
// `unsafe impl Send`, justified where it stands.
#[allow(unsafe_code)]
pub mod solver;
pub mod topology;

pub use crane::{Crane, CraneModel, ModelError, MotorCommand, Observation, SimulationError, STATE_DIM};
pub use layout::{CraneState, PartId, StateVector};
pub use simulation::{Simulation, Snapshot};
pub use topology::Motor;
