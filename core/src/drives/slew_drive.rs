//! The base rotation drive of section 4.2.3 (fig. 4.12) as a two-port on θ1: motor
//! ([`DcMotor`]) → gearbox (`BGR`, efficiency `BGE` on the effort, eq. 4.23) → pinion
//! (`SRSGT` teeth) → slewing ring (`SRLGT` teeth), with the ring's friction by eq. 4.24
//! at a constant normal force (table 6.3), as the thesis models it. The rotor, gearbox
//! and pinion inertias are reflected into B(q) by the spec.

use crate::drives::friction::Friction;
use crate::drives::motor::DcMotor;
use crate::sim::parts::{defaults, parameter_table, Part, StateDef, EFFICIENCY};
use crate::spec::{crane, param};

parameter_table! {
    /// The slew drive's parameters besides the spec's (`BGR`, `SRSGT`, `SRLGT`): the base
    /// gearbox efficiency (E.1) and the final slewing-ring friction of table 6.3.
    pub const PARAMETERS; pub mod param;
    BGE, "1", EFFICIENCY, 0.68, "base gearbox efficiency (E.1)";
    SR_mu_s, "1", [0.0, 1.0], 0.06, "slewing ring static friction coefficient (table 6.3)";
    SR_mu_c, "1", [0.0, 1.0], 0.06, "slewing ring Coulomb friction coefficient (table 6.3)";
    SR_mu_v, "N m s/rad", [0.0, 1000.0], 0.0, "slewing ring viscous friction coefficient (table 6.3)";
    SR_s, "s/rad", [1.0, 100000.0], 1000.0, "slewing ring friction slope s (table 6.3)";
    SR_FN, "N", [0.0, 1e6], 1000.0, "slewing ring friction normal force F_N (table 6.3)";
}

impl Friction {
    /// The final slewing-ring friction of table 6.3 (Coulomb only, μ = 0.06, s = 1000).
    pub const SLEWING_RING_TABLE_6_3: Friction =
        Friction::from_table(defaults::<6>(PARAMETERS).split_at(param::SR_mu_s).1);
}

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
    pub fn lab_crane() -> SlewDrive {
        SlewDrive::new(DcMotor::RE50, crane().info.configurations[0].values, &defaults::<6>(PARAMETERS))
    }

    /// The slew drive of `motor`, the spec's parameter values `spec` (by
    /// [`crate::spec::crane`]'s parameter order) and the values `v` of [`PARAMETERS`].
    pub fn new(motor: DcMotor, spec: &[f64], v: &[f64]) -> SlewDrive {
        SlewDrive {
            motor,
            gear_ratio: spec[param().BGR],
            gear_efficiency: v[param::BGE],
            pinion_teeth: spec[param().SRSGT],
            ring_teeth: spec[param().SRLGT],
            friction: Friction::from_table(v.split_at(param::SR_mu_s).1),
            normal_force: v[param::SR_FN],
        }
    }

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

/// What arrives at the slew drive's ports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewInputs {
    /// Motor voltage from the speed controller \[V\].
    pub voltage: f64,
    /// Slew rate θ̇1 from the mechanics [rad/s].
    pub slew_rate: f64,
}

/// What the slew drive gives at its ports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlewOutputs {
    /// Torque on θ1, friction included [N m].
    pub torque: f64,
    /// Motor speed [rad/s].
    pub motor_speed: f64,
}

impl Part for SlewDrive {
    const STATES: &'static [StateDef] =
        &[StateDef { name: "motor_current", unit: "A", description: "armature current of the slew motor" }];
    const PARAMETERS: &'static [crate::sim::parts::ParameterDef] = PARAMETERS;
    type Inputs = SlewInputs;
    type Outputs = SlewOutputs;

    fn evaluate(&self, inputs: &SlewInputs, state: &[f64], rates: &mut [f64]) -> SlewOutputs {
        let current = state[0];
        rates[0] = self.current_rate(inputs.voltage, current, inputs.slew_rate);
        SlewOutputs {
            torque: self.slew_torque(current, inputs.slew_rate),
            motor_speed: self.motor_speed(inputs.slew_rate),
        }
    }
}
