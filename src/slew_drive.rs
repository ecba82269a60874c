//! The base rotation drive of section 4.2.3 (fig. 4.12) as a two-port on θ1: motor
//! ([`DcMotor`]) → gearbox (`BGR`, efficiency `BGE` on the effort, eq. 4.23) → pinion
//! (`SRSGT` teeth) → slewing ring (`SRLGT` teeth), with the ring's friction by eq. 4.24
//! at a constant normal force (table 6.3), as the thesis models it. The rotor, gearbox
//! and pinion inertias are reflected into B(q) by the spec.

use crate::actuator::Friction;
use crate::motor::DcMotor;

/// The slew drive's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewDrive {
    /// The motor.
    pub motor: DcMotor,
    /// Gearbox reduction (`BGR`).
    pub gear_ratio: f64,
    /// Gearbox efficiency on the effort (`BGE`).
    pub gear_efficiency: f64,
    /// Teeth of the pinion on the gearbox (`SRSGT`).
    pub pinion_teeth: f64,
    /// Teeth of the slewing ring (`SRLGT`; E.1's 74, table 5.25 prints 76).
    pub ring_teeth: f64,
    /// Ring friction, eq. 4.24, at speed θ̇1.
    pub friction: Friction,
    /// Constant normal force of the ring friction \[N\] (table 6.3: 1000 N).
    pub normal_force: f64,
}

impl SlewDrive {
    /// The lab crane's slew drive: appendix E.1 and table 6.3.
    pub const LAB_CRANE: SlewDrive = SlewDrive {
        motor: DcMotor::RE50,
        gear_ratio: 186.0,
        gear_efficiency: 0.68,
        pinion_teeth: 13.0,
        ring_teeth: 74.0,
        friction: Friction::SLEWING_RING_TABLE_6_3,
        normal_force: 1000.0,
    };

    /// Motor revolutions per revolution of the base \[1\].
    pub fn total_ratio(&self) -> f64 {
        self.gear_ratio * self.ring_teeth / self.pinion_teeth
    }

    /// Motor speed [rad/s] at slew rate `slew_rate` = θ̇1 [rad/s].
    pub fn motor_speed(&self, slew_rate: f64) -> f64 {
        self.total_ratio() * slew_rate
    }

    /// Torque on θ1 [N m]: the motor's through gearbox and ring less the ring friction.
    pub fn slew_torque(&self, current: f64, slew_rate: f64) -> f64 {
        self.gear_efficiency * self.total_ratio() * self.motor.torque(current)
            - self.friction.torque(self.normal_force, slew_rate)
    }

    /// di/dt of the motor [A/s] at `voltage` \[V\].
    pub fn current_rate(&self, voltage: f64, current: f64, slew_rate: f64) -> f64 {
        self.motor.current_rate(voltage, current, self.motor_speed(slew_rate))
    }
}
