//! Brushed DC motor, the gyrator of the actuator and slew-drive bond graphs (section
//! 4.2.2, fig. 4.10): the armature circuit L di/dt = V − R i − kₑ ω on the electrical
//! port and the torque τ = k_t i on the mechanical port. The rotor inertia is not here:
//! it is reflected into B(q) by the spec (`RE50RI` in the drive inertias).

use crate::sim::parts::parameter_table;

parameter_table! {
    /// The RE50's parameters (appendix E.1), shared by every drive of the lab crane. The
    /// ranges span the DC motors such a crane could carry (a few watts to a few
    /// kilowatts), so that a run stays numerically tractable.
    pub const PARAMETERS; pub mod param;
    RE50TI, "H", [1e-6, 0.1], 0.000177, "RE50 terminal inductance (E.1)";
    RE50TR, "ohm", [1e-3, 100.0], 0.224, "RE50 terminal resistance (E.1; table 5.16 prints 0.244)";
    RE50TC, "N m/A", [1e-3, 1.0], 0.0604, "RE50 torque constant (E.1)";
    RE50SC, "rpm/V", [1.0, 10000.0], 158.0, "RE50 speed constant (E.1)";
}

/// Parameters of a DC motor, as appendix E.1 names them for the Maxon RE50.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcMotor {
    /// Terminal inductance L \[H\] (`RE50TI`).
    pub inductance: f64,
    /// Terminal resistance R \[Ω\] (`RE50TR`; E.1's 0.224, table 5.16 prints 0.244).
    pub resistance: f64,
    /// Torque constant k_t [N m/A] (`RE50TC`).
    pub torque_constant: f64,
    /// Speed constant [rpm/V] (`RE50SC`).
    pub speed_constant_rpm_per_volt: f64,
}

impl DcMotor {
    /// The Maxon RE50 of every drive of the lab crane, appendix E.1.
    pub const RE50: DcMotor = DcMotor::from_table(&crate::sim::parts::defaults::<4>(PARAMETERS));

    /// The motor of the values `v` of [`PARAMETERS`], in its order.
    pub const fn from_table(v: &[f64]) -> DcMotor {
        DcMotor {
            inductance: v[param::RE50TI],
            resistance: v[param::RE50TR],
            torque_constant: v[param::RE50TC],
            speed_constant_rpm_per_volt: v[param::RE50SC],
        }
    }

    /// Back-EMF constant kₑ [V s/rad] from the speed constant.
    pub fn back_emf_constant(&self) -> f64 {
        60.0 / (2.0 * std::f64::consts::PI * self.speed_constant_rpm_per_volt)
    }

    /// di/dt [A/s] of the armature circuit at `voltage` \[V\], `current` \[A\] and rotor
    /// speed `speed` [rad/s].
    pub fn current_rate(&self, voltage: f64, current: f64, speed: f64) -> f64 {
        (voltage - self.resistance * current - self.back_emf_constant() * speed) / self.inductance
    }

    /// Torque on the rotor [N m] at `current` \[A\].
    pub fn torque(&self, current: f64) -> f64 {
        self.torque_constant * current
    }

    /// Speed at `voltage` \[V\] without load \[rpm\]: the `MaxRpm` of the speed controllers
    /// (table 4.2) at the supply voltage.
    pub fn no_load_rpm(&self, voltage: f64) -> f64 {
        self.speed_constant_rpm_per_volt * voltage
    }

    /// Electrical time constant L/R \[s\].
    pub fn electrical_time_constant(&self) -> f64 {
        self.inductance / self.resistance
    }
}
