//! The drive and controller parameter table: the concatenation of the parts' own tables
//! ([`ParameterDef`] rows declared in each part's file: the motor's, the screw
//! actuators', the slew drive's, the speed controllers', the hoisting wire's, the
//! winch's, the brake's and the brake controller's), each row with its unit,
//! meaning, default and admissible range. Together with the spec's parameters
//! (`crane().info.parameters`) they are every value a [`crate::sim::CraneModel`] is
//! built from, and every one of them can be overridden by name.

use crate::control::{speed, winch as winch_control};
use crate::drives::{actuator, brake, motor, slew_drive, winch};
use crate::mechanics::wire;
use crate::sim::parts::ParameterDef;

/// The groups of the drive table: one per part file that declares parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// The RE50 motor ([`motor::PARAMETERS`]).
    Motor,
    /// The screw actuators ([`actuator::PARAMETERS`]).
    Screw,
    /// The slew drive ([`slew_drive::PARAMETERS`]).
    Slew,
    /// The speed controllers and the supply ([`speed::PARAMETERS`]).
    SpeedControl,
    /// The hoisting wire ([`wire::PARAMETERS`]).
    Wire,
    /// The winch: EC60, gearbox, belt, reel ([`winch::PARAMETERS`]).
    Winch,
    /// The winch's brake ([`brake::PARAMETERS`]).
    Brake,
    /// The brake controller ([`winch_control::PARAMETERS`]).
    BrakeControl,
}

/// The groups' tables, in [`Group`] order: adding a part with parameters is a line here.
const GROUPS: [&[ParameterDef]; 8] = [
    motor::PARAMETERS,
    actuator::PARAMETERS,
    slew_drive::PARAMETERS,
    speed::PARAMETERS,
    wire::PARAMETERS,
    winch::PARAMETERS,
    brake::PARAMETERS,
    winch_control::PARAMETERS,
];

impl Group {
    /// Every group, in table order.
    pub const ALL: [Group; 8] = [
        Group::Motor,
        Group::Screw,
        Group::Slew,
        Group::SpeedControl,
        Group::Wire,
        Group::Winch,
        Group::Brake,
        Group::BrakeControl,
    ];

    /// The group's table.
    pub const fn table(self) -> &'static [ParameterDef] {
        GROUPS[self as usize]
    }

    /// Index of the group's first row in the drive table.
    pub const fn offset(self) -> usize {
        let mut offset = 0;
        let mut i = 0;
        while i < self as usize {
            offset += GROUPS[i].len();
            i += 1;
        }
        offset
    }
}

/// Number of drive and controller parameters.
pub const NDRIVE: usize = Group::BrakeControl.offset() + Group::BrakeControl.table().len();

/// Every drive and controller parameter, in the order of [`DriveValues`].
pub const DRIVE_PARAMETERS: [ParameterDef; NDRIVE] = {
    let mut out = [GROUPS[0][0]; NDRIVE];
    let (mut k, mut g) = (0, 0);
    while g < GROUPS.len() {
        let mut i = 0;
        while i < GROUPS[g].len() {
            out[k] = GROUPS[g][i];
            (k, i) = (k + 1, i + 1);
        }
        g += 1;
    }
    out
};

/// Values of every drive and controller parameter \[SI\], by [`DRIVE_PARAMETERS`] index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveValues(pub [f64; NDRIVE]);

impl DriveValues {
    /// The thesis's values.
    pub fn defaults() -> DriveValues {
        DriveValues(std::array::from_fn(|i| DRIVE_PARAMETERS[i].default))
    }

    /// The values of one group, in the order of its table (index them with the group's
    /// `param` constants).
    pub fn group(&self, group: Group) -> &[f64] {
        &self.0[group.offset()..group.offset() + group.table().len()]
    }
}

/// Index of a drive parameter by name.
pub fn drive_parameter_index(name: &str) -> Option<usize> {
    DRIVE_PARAMETERS.iter().position(|p| p.name == name)
}

/// The admissible range `[min, max]` of the spec or drive parameter `name`, if it is one.
pub fn parameter_range(name: &str) -> Option<[f64; 2]> {
    let spec = crate::spec::crane().info;
    spec.parameter_index(name)
        .map(|i| spec.parameters[i].range)
        .or_else(|| drive_parameter_index(name).map(|i| DRIVE_PARAMETERS[i].range))
}

/// The unit of the spec or drive parameter `name`, if it is one.
pub fn parameter_unit(name: &str) -> Option<&'static str> {
    let spec = crate::spec::crane().info;
    spec.parameter_index(name)
        .map(|i| spec.parameters[i].unit)
        .or_else(|| drive_parameter_index(name).map(|i| DRIVE_PARAMETERS[i].unit))
}
