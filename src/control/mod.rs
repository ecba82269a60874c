//! The controllers of the crane: the motor [`speed`] controllers (parts with their own
//! parameter table) with their [`current_limiter`], the tip [`position`] controller, the
//! actuator [`limit_switches`] and the lab program's [`joystick`] mode.

pub mod current_limiter;
pub mod joystick;
pub mod limit_switches;
pub mod position;
pub mod speed;
