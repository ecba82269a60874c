//! The drive and controller parameters that are not part of the kinematics spec: one
//! table, by the thesis's names (appendix E.1 for the motor and gearboxes, tables 6.2 and
//! 6.3 for the final friction, tables 4.1 and 4.2 for the controllers), each with its
//! unit, meaning, default and admissible range. Together with the spec's parameters
//! (`knuckle_boom::PARAMETERS`) they are every value a [`crate::simulator::CraneModel`]
//! is built from, and every one of them can be overridden by name.

use crate::actuator::Friction;
use crate::controller::{CurrentLimiter, SpeedControllerParameters};
use crate::motor::DcMotor;
use crate::slew_drive::SlewDrive;

/// One drive or controller parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveParameter {
    /// Name, as the thesis writes it.
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// What it is and where the thesis gives it.
    pub description: &'static str,
    /// The thesis's value.
    pub default: f64,
    /// Admissible values `[min, max]`, inclusive.
    pub range: [f64; 2],
}

const POSITIVE: [f64; 2] = [f64::MIN_POSITIVE, f64::INFINITY];
const NON_NEGATIVE: [f64; 2] = [0.0, f64::INFINITY];
const EFFICIENCY: [f64; 2] = [f64::MIN_POSITIVE, 1.0];

/// 36 V: the ESCON controllers' supply (section 6.1.6).
const SUPPLY: f64 = 36.0;

macro_rules! table {
    ($($name:literal, $unit:literal, $range:expr, $default:expr, $description:literal;)*) => {
        /// Every drive and controller parameter, in the order of [`DriveValues`].
        pub const DRIVE_PARAMETERS: &[DriveParameter] = &[
            $(DriveParameter { name: $name, unit: $unit, description: $description, default: $default, range: $range },)*
        ];
    };
}

table! {
    "RE50TI", "H", POSITIVE, DcMotor::RE50.inductance, "RE50 terminal inductance (E.1)";
    "RE50TR", "ohm", POSITIVE, DcMotor::RE50.resistance, "RE50 terminal resistance (E.1; table 5.16 prints 0.244)";
    "RE50TC", "N m/A", POSITIVE, DcMotor::RE50.torque_constant, "RE50 torque constant (E.1)";
    "RE50SC", "rpm/V", POSITIVE, DcMotor::RE50.speed_constant_rpm_per_volt, "RE50 speed constant (E.1)";
    "LAGE", "1", EFFICIENCY, 0.83, "lower actuator gearbox efficiency (E.1)";
    "UAGE", "1", EFFICIENCY, 0.83, "upper actuator gearbox efficiency (E.1)";
    "BGE", "1", EFFICIENCY, SlewDrive::LAB_CRANE.gear_efficiency, "base gearbox efficiency (E.1)";
    "Supply", "V", POSITIVE, SUPPLY, "motor supply voltage: the controllers' minimum/maximum (section 6.1.6)";
    "TS_mu_s", "1", NON_NEGATIVE, Friction::SCREW_TABLE_6_2.static_coefficient, "trapezoidal screw static friction coefficient (table 6.2)";
    "TS_mu_c", "1", NON_NEGATIVE, Friction::SCREW_TABLE_6_2.coulomb_coefficient, "trapezoidal screw Coulomb friction coefficient (table 6.2)";
    "TS_mu_v", "N m s/rad", NON_NEGATIVE, Friction::SCREW_TABLE_6_2.viscous_coefficient, "trapezoidal screw viscous friction coefficient (table 6.2)";
    "TS_s", "s/rad", POSITIVE, Friction::SCREW_TABLE_6_2.slope, "trapezoidal screw friction slope s (table 6.2)";
    "SR_mu_s", "1", NON_NEGATIVE, Friction::SLEWING_RING_TABLE_6_3.static_coefficient, "slewing ring static friction coefficient (table 6.3)";
    "SR_mu_c", "1", NON_NEGATIVE, Friction::SLEWING_RING_TABLE_6_3.coulomb_coefficient, "slewing ring Coulomb friction coefficient (table 6.3)";
    "SR_mu_v", "N m s/rad", NON_NEGATIVE, Friction::SLEWING_RING_TABLE_6_3.viscous_coefficient, "slewing ring viscous friction coefficient (table 6.3)";
    "SR_s", "s/rad", POSITIVE, Friction::SLEWING_RING_TABLE_6_3.slope, "slewing ring friction slope s (table 6.3)";
    "SR_FN", "N", NON_NEGATIVE, SlewDrive::LAB_CRANE.normal_force, "slewing ring friction normal force F_N (table 6.3)";
    "K", "V", POSITIVE, 80.0, "speed controller gain per unit of normalized speed error (table 4.2)";
    "Ti", "s", POSITIVE, 0.01, "speed controller integral time (table 4.2)";
    "Td", "s", POSITIVE, 1.0, "speed controller derivative time (table 4.2)";
    "N", "1", POSITIVE, 1.0, "speed controller derivative filter factor (table 4.2)";
    "CL_Gain", "1", NON_NEGATIVE, CurrentLimiter::TABLE_4_1.gain, "current limiter gain (table 4.1)";
    "CL_Incline", "1/A", POSITIVE, CurrentLimiter::TABLE_4_1.incline, "current limiter incline (table 4.1)";
    "C_Limit", "A", POSITIVE, CurrentLimiter::TABLE_4_1.limit, "motor current limit (table 4.1, fig. 4.19)";
    "HoldTime", "s", NON_NEGATIVE, 0.99, "start-up hold: the speed error is zero before this time (section 4.3.1)";
}

/// Number of drive and controller parameters.
pub const NDRIVE: usize = 25;

const _: () = assert!(DRIVE_PARAMETERS.len() == NDRIVE);

/// Values of every drive and controller parameter, by [`DRIVE_PARAMETERS`] index.
pub type DriveValues = [f64; NDRIVE];

/// The thesis's values.
pub fn default_drive_values() -> DriveValues {
    std::array::from_fn(|i| DRIVE_PARAMETERS[i].default)
}

/// Index of a drive parameter by name.
pub fn drive_parameter_index(name: &str) -> Option<usize> {
    DRIVE_PARAMETERS.iter().position(|p| p.name == name)
}

/// Reads drive values by name.
pub(crate) struct Drive<'a>(pub &'a DriveValues);

impl Drive<'_> {
    pub(crate) fn get(&self, name: &str) -> f64 {
        self.0[drive_parameter_index(name).unwrap_or_else(|| panic!("the drive table declares `{name}`"))]
    }

    /// The RE50 motor.
    pub(crate) fn motor(&self) -> DcMotor {
        DcMotor {
            inductance: self.get("RE50TI"),
            resistance: self.get("RE50TR"),
            torque_constant: self.get("RE50TC"),
            speed_constant_rpm_per_volt: self.get("RE50SC"),
        }
    }

    /// Friction by the prefix `TS` (screw) or `SR` (slewing ring).
    pub(crate) fn friction(&self, prefix: &str) -> Friction {
        Friction {
            static_coefficient: self.get(&format!("{prefix}_mu_s")),
            coulomb_coefficient: self.get(&format!("{prefix}_mu_c")),
            viscous_coefficient: self.get(&format!("{prefix}_mu_v")),
            slope: self.get(&format!("{prefix}_s")),
        }
    }

    /// The speed controller of table 4.2 with the limiter of table 4.1.
    pub(crate) fn speed_controller(&self, motor: &DcMotor) -> SpeedControllerParameters {
        let supply = self.get("Supply");
        SpeedControllerParameters {
            gain: self.get("K"),
            integral_time: self.get("Ti"),
            derivative_time: self.get("Td"),
            derivative_filter: self.get("N"),
            min_voltage: -supply,
            max_voltage: supply,
            max_rpm: motor.no_load_rpm(supply),
            current_limiter: CurrentLimiter {
                gain: self.get("CL_Gain"),
                incline: self.get("CL_Incline"),
                limit: self.get("C_Limit"),
            },
            hold_time: self.get("HoldTime"),
        }
    }
}
