//! The crane's topology as one table: which motor drives which drive, which link a screw
//! drive acts on, which coordinate each motor moves, which spec and drive parameters
//! each drive takes, which joystick channel of appendix F commands it and whether it has
//! a position controller. Code that needs "the lower motor's link" asks here, never an
//! array order.

use crate::control::joystick::Channel;
use crate::drives::actuator;
use crate::spec::{coordinate, link};

/// The three motors of the lab crane (the long arm's two lower motors run as one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Motor {
    /// The lower actuator's motor(s), on the lower arm.
    Lower,
    /// The upper actuator's motor, on the upper arm.
    Upper,
    /// The slew drive's motor, on the base.
    Slew,
}

impl Motor {
    /// Every motor, in the order of the per-motor arrays of observations and outputs.
    pub const ALL: [Motor; 3] = [Motor::Lower, Motor::Upper, Motor::Slew];

    /// Position in [`Motor::ALL`] and in every per-motor array.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Name, as scenario files (`[lower]`), CSV columns and messages write it.
    pub const fn name(self) -> &'static str {
        TOPOLOGY[self.index()].name
    }

    /// Its row of the topology table.
    pub const fn topology(self) -> &'static MotorTopology {
        &TOPOLOGY[self.index()]
    }

    /// The motor named `name`, if any.
    pub fn from_name(name: &str) -> Option<Motor> {
        Motor::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// A screw drive's connections.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScrewConnection {
    /// The spec link it acts on ([`crate::spec::link`]).
    pub link: usize,
    /// Spec parameter of its gearbox ratio, by name.
    pub gear_ratio: &'static str,
    /// Drive-table parameter of its gearbox efficiency ([`actuator::param`]).
    pub gear_efficiency: usize,
    /// Spec parameter of the number of actuators in parallel, if more than one can be,
    /// by name.
    pub count: Option<&'static str>,
}

/// What kind of drive a motor runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveConnection {
    /// A screw actuator on a link ([`crate::drives::actuator`]).
    Screw(ScrewConnection),
    /// The slew drive on its coordinate ([`crate::drives::slew_drive`]).
    Slew,
}

/// One motor's row of the topology.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MotorTopology {
    /// The motor.
    pub motor: Motor,
    /// Its name.
    pub name: &'static str,
    /// The drive it runs.
    pub drive: DriveConnection,
    /// The coordinate it moves ([`crate::spec::coordinate`]).
    pub coordinate: usize,
    /// The joystick channel of appendix F that commands it.
    pub joystick: Channel,
    /// Whether the crane has a position controller on it.
    pub position_controller: bool,
}

impl MotorTopology {
    /// The link its screw acts on, if it runs a screw.
    pub const fn link(&self) -> Option<usize> {
        match self.drive {
            DriveConnection::Screw(s) => Some(s.link),
            DriveConnection::Slew => None,
        }
    }
}

/// The lab crane's topology (sections 4.2.2-4.2.3, appendix F).
pub const TOPOLOGY: [MotorTopology; 3] = [
    MotorTopology {
        motor: Motor::Lower,
        name: "lower",
        drive: DriveConnection::Screw(ScrewConnection {
            link: link::lower_actuator,
            gear_ratio: "LAGR",
            gear_efficiency: actuator::param::LAGE,
            count: Some("n_lower"),
        }),
        coordinate: coordinate::theta2,
        joystick: Channel::A1,
        position_controller: true,
    },
    MotorTopology {
        motor: Motor::Upper,
        name: "upper",
        drive: DriveConnection::Screw(ScrewConnection {
            link: link::upper_actuator,
            gear_ratio: "UAGR",
            gear_efficiency: actuator::param::UAGE,
            count: None,
        }),
        coordinate: coordinate::theta3,
        joystick: Channel::A2,
        position_controller: true,
    },
    MotorTopology {
        motor: Motor::Slew,
        name: "slew",
        drive: DriveConnection::Slew,
        coordinate: coordinate::theta1,
        joystick: Channel::B1,
        position_controller: true,
    },
];

const _: () = {
    let mut i = 0;
    while i < TOPOLOGY.len() {
        assert!(TOPOLOGY[i].motor as usize == i, "TOPOLOGY is in Motor order");
        i += 1;
    }
};

/// The motor whose screw acts on spec link `link`.
pub fn motor_of_link(link: usize) -> Option<Motor> {
    TOPOLOGY.iter().find(|t| t.link() == Some(link)).map(|t| t.motor)
}
