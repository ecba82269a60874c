//! knuckle: modelling, simulation and design of marine knuckle-boom cranes.
//!
//! The layers, bottom up (`ARCHITECTURE.md` draws the flow):
//!
//! - [`specs`]: the kinematics of each spec in `kinematics-spec/`, derived symbolically
//!   at build time by the `knuckle-codegen` crate (the `knuckle-specs` crate);
//!   [`kinematics`] holds the run-time types the generated code fills, the sines and
//!   cosines it takes ([`kinematics::trig`]) and the registry through which the
//!   simulator finds its crane spec ([`kinematics::registry`], [`spec`]);
//! - [`mechanics`]: the state-space equations of motion of a spec;
//! - [`drives`]: the DC motor, the screw actuator with its thread-force loop and the slew
//!   drive; [`control`]: the speed controllers with their current limiter, the position
//!   controller, the limit switches and the lab program's joystick mode;
//! - [`sim`]: the crane assembled from its parts (one state layout, one topology table,
//!   one parameter table), the integrators and the steppable [`sim::Simulation`];
//! - [`scenario`]: scenario files, their signals and their runs; [`io`]: the output table
//!   that drives the CSV, the SVG figure and the summary; [`cli`]: the `knuckle` command;
//! - [`study`]: design studies (`knuckle sweep`); [`fmi`]: knuckle as an FMI 2.0
//!   co-simulation FMU (the C functions are the `knuckle-fmu` crate's).
//!
//! ```
//! use knuckle::scenario::run::run;
//! use knuckle::scenario::Scenario;
//! use knuckle::sim::{CraneModel, Motor, MotorCommand, Simulation};
//!
//! // A scenario as `knuckle simulate` runs it, with an override by name.
//! let s = Scenario::built_in("lab-test-1").unwrap();
//! let model = s.model(None, &[("LAGR".into(), 30.0)]).unwrap();
//! let result = run(&s, &model).unwrap();
//! assert!(result.samples.last().unwrap().observation.stops[0].at_upper_stop);
//!
//! // Or by hand: a model, what drives each motor, a simulation advanced in steps.
//! let mut model = CraneModel::thesis("short", 16.0).unwrap();
//! model.set("C_Limit", 5.0).unwrap();
//! let q0 = [0.0, 30.2f64.to_radians(), -90.5f64.to_radians()];
//! let mut sim = Simulation::new(model, [1.0, 0.0, 0.0].map(MotorCommand::constant), q0.into());
//! sim.advance_to(1.5).unwrap();
//! sim.set_command(Motor::Upper, MotorCommand::constant(0.5)).unwrap();
//! sim.advance_to(2.0).unwrap();
//! assert_eq!(sim.time(), 2.0);
//! assert!(sim.state()[1] > q0[1], "the lower arm rises");
//! ```

//!
//! The simulator is the `knuckle-core` crate, compiled apart from the generated code
//! (a spec edit rebuilds `knuckle-specs` and this crate only); this crate links the two
//! and re-exports both.

pub use knuckle_core::*;
pub use knuckle_specs::specs;
