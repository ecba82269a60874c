//! The drives of the crane, each a part ([`crate::sim::parts::Part`]) with its own
//! parameter table: the DC [`motor`] (a component of every drive), the screw
//! [`actuator`] of the two arms with its thread-force loop, the [`slew_drive`], the
//! hoisting [`winch`] (EC60, gearbox, belt, reel) with its [`brake`], and the
//! [`friction`] law they share. The winch and the brake are parts on their own: their
//! coupling into the crane's state (with the wire of [`crate::mechanics::wire`]) is
//! the next step of the hoisting system.

pub mod actuator;
pub mod brake;
pub mod friction;
pub mod motor;
pub mod slew_drive;
pub mod winch;
