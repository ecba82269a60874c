//! The drives of the crane, each a part ([`crate::sim::parts::Part`]) with its own
//! parameter table: the DC [`motor`] (a component of every drive), the screw
//! [`actuator`] of the two arms with its thread-force loop, the [`slew_drive`], and the
//! [`friction`] law they share. Next here: the winch and the brake.

pub mod actuator;
pub mod friction;
pub mod motor;
pub mod slew_drive;
