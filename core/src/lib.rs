//! knuckle's simulator, compiled apart from the generated kinematics: the mechanics,
//! the drives and controllers, the crane assembled from its parts, scenarios, design
//! studies, the FMI model and the command line. It finds the crane spec it runs
//! (`knuckle_boom`) at run time in the registry of the linked specs ([`spec`],
//! [`kinematics::registry`]), so a spec edit does not recompile it. Use it through
//! the `knuckle` crate, which links the generated code (`knuckle-specs`) to it and
//! documents the layers.

#![warn(missing_docs)]
// No unsafe code but in the module that says why (`sim::solver`); the LU's AVX2 code is
// the `knuckle-sparse-lu` crate's.
#![deny(unsafe_code)]

pub mod calibration;
pub mod cli;
pub mod control;
pub mod drives;
pub mod fmi;
pub mod io;
pub mod mechanics;
pub mod naming;
pub mod replay;
pub mod scenario;
pub mod sea;
pub mod sim;
pub mod spec;
pub mod study;

// The unit tests run the crane: link the generated kinematics into them.
#[cfg(test)]
use knuckle_specs as _;

/// The run-time types of the generated kinematics and the registry of the linked specs
/// (the `knuckle-kinematics` crate).
pub use knuckle_kinematics as kinematics;
