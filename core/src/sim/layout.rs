//! The crane's state layout: each part's slice of the state vector, with offsets
//! computed from the parts' state sizes ([`Part::STATES`]) in the order the crane is
//! assembled ([`crate::sim::crane::PARTS`]), and named accessors ([`CraneState`]) so
//! that no code outside this file indexes the state by number.

use nalgebra::Vector3;

use crate::control::position::PositionController;
use crate::control::speed::{PidState, SpeedController};
use crate::drives::actuator::ScrewActuator;
use crate::drives::slew_drive::SlewDrive;
use crate::sim::crane::{LAYOUT, STATE_DIM};
use crate::sim::parts::{Part, StateDef};
use crate::sim::topology::{DriveConnection, Motor};

/// A part of the assembled crane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PartId {
    /// The rigid-body mechanics: q and p ([`crate::mechanics`]).
    Mechanics,
    /// A motor's drive: screw actuator or slew drive, by the topology.
    Drive(Motor),
    /// A motor's speed controller.
    SpeedController(Motor),
    /// A motor's position controller.
    PositionController(Motor),
}

/// The mechanics' states: the pose q and the generalized momentum p = B(q) q̇.
pub const MECHANICS_STATES: &[StateDef] = &[
    StateDef { name: "theta1", unit: "rad", description: "slew angle" },
    StateDef { name: "theta2", unit: "rad", description: "lower arm angle" },
    StateDef { name: "theta3", unit: "rad", description: "upper arm angle, relative to the lower arm" },
    StateDef { name: "p1", unit: "kg m^2/s", description: "generalized momentum of theta1" },
    StateDef { name: "p2", unit: "kg m^2/s", description: "generalized momentum of theta2" },
    StateDef { name: "p3", unit: "kg m^2/s", description: "generalized momentum of theta3" },
];

impl PartId {
    /// The part's states, from the part's own file.
    pub const fn states(self) -> &'static [StateDef] {
        match self {
            PartId::Mechanics => MECHANICS_STATES,
            PartId::Drive(m) => match m.topology().drive {
                DriveConnection::Screw(_) => <ScrewActuator as Part>::STATES,
                DriveConnection::Slew => <SlewDrive as Part>::STATES,
            },
            PartId::SpeedController(_) => <SpeedController as Part>::STATES,
            PartId::PositionController(_) => <PositionController as Part>::STATES,
        }
    }

    /// A readable name: `mechanics`, `lower drive`, `slew speed controller`, ...
    pub fn name(self) -> String {
        match self {
            PartId::Mechanics => "mechanics".into(),
            PartId::Drive(m) => format!("{} drive", m.name()),
            PartId::SpeedController(m) => format!("{} speed controller", m.name()),
            PartId::PositionController(m) => format!("{} position controller", m.name()),
        }
    }

    const fn same(self, other: PartId) -> bool {
        match (self, other) {
            (PartId::Mechanics, PartId::Mechanics) => true,
            (PartId::Drive(a), PartId::Drive(b))
            | (PartId::SpeedController(a), PartId::SpeedController(b))
            | (PartId::PositionController(a), PartId::PositionController(b)) => a as usize == b as usize,
            _ => false,
        }
    }
}

/// A part's slice of the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slot {
    /// The part.
    pub part: PartId,
    /// Index of its first state.
    pub offset: usize,
    /// Number of its states.
    pub len: usize,
}

impl Slot {
    /// The slice's range in the state vector.
    pub const fn range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.len
    }
}

/// The slots of `parts`, in order, each starting where the one before ends.
pub const fn layout<const N: usize>(parts: [PartId; N]) -> [Slot; N] {
    let mut slots = [Slot { part: PartId::Mechanics, offset: 0, len: 0 }; N];
    let mut offset = 0;
    let mut i = 0;
    while i < N {
        let len = parts[i].states().len();
        slots[i] = Slot { part: parts[i], offset, len };
        offset += len;
        i += 1;
    }
    slots
}

/// The state dimension of a layout.
pub const fn dimension(slots: &[Slot]) -> usize {
    match slots.last() {
        Some(s) => s.offset + s.len,
        None => 0,
    }
}

/// The slot of `part` in the crane's layout, if the crane has that part.
pub const fn find(part: PartId) -> Option<Slot> {
    let mut i = 0;
    while i < LAYOUT.len() {
        if LAYOUT[i].part.same(part) {
            return Some(LAYOUT[i]);
        }
        i += 1;
    }
    None
}

/// The slot of `part`; panics (at compile time where used in a constant) if the crane
/// has no such part.
pub const fn slot(part: PartId) -> Slot {
    match find(part) {
        Some(s) => s,
        None => panic!("the crane has no such part"),
    }
}

const MECHANICS: usize = slot(PartId::Mechanics).offset;
const CURRENT: [usize; 3] = [
    slot(PartId::Drive(Motor::Lower)).offset,
    slot(PartId::Drive(Motor::Upper)).offset,
    slot(PartId::Drive(Motor::Slew)).offset,
];

/// Name (`part.state`) and unit of every value of the crane's state, in order.
pub fn state_names() -> Vec<(String, &'static str)> {
    LAYOUT
        .iter()
        .flat_map(|s| s.part.states().iter().map(move |d| (format!("{}.{}", s.part.name(), d.name), d.unit)))
        .collect()
}

/// The crane's state vector.
pub type StateVector = nalgebra::SVector<f64, STATE_DIM>;

/// Named access to the crane's state vector (and to its rate, which has the same layout).
pub trait CraneState {
    /// The pose q \[rad\].
    fn q(&self) -> Vector3<f64>;
    /// The generalized momentum p [kg m²/s].
    fn p(&self) -> Vector3<f64>;
    /// Sets q.
    fn set_q(&mut self, q: &Vector3<f64>);
    /// Sets p.
    fn set_p(&mut self, p: &Vector3<f64>);
    /// The motor current of `motor` \[A\].
    fn motor_current(&self, motor: Motor) -> f64;
    /// Sets the motor current of `motor` \[A\].
    fn set_motor_current(&mut self, motor: Motor, current: f64);
    /// The states of `motor`'s speed controller.
    fn speed_controller(&self, motor: Motor) -> PidState;
    /// The states of `motor`'s position controller (zero when it is idle).
    fn position_controller(&self, motor: Motor) -> PidState;
    /// The slice of `part`.
    fn part(&self, part: PartId) -> &[f64];
    /// The slice of `part`, to write.
    fn part_mut(&mut self, part: PartId) -> &mut [f64];
}

impl CraneState for [f64] {
    fn q(&self) -> Vector3<f64> {
        Vector3::from_column_slice(&self[MECHANICS..MECHANICS + 3])
    }
    fn p(&self) -> Vector3<f64> {
        Vector3::from_column_slice(&self[MECHANICS + 3..MECHANICS + 6])
    }
    fn set_q(&mut self, q: &Vector3<f64>) {
        self[MECHANICS..MECHANICS + 3].copy_from_slice(q.as_slice());
    }
    fn set_p(&mut self, p: &Vector3<f64>) {
        self[MECHANICS + 3..MECHANICS + 6].copy_from_slice(p.as_slice());
    }
    fn motor_current(&self, motor: Motor) -> f64 {
        self[CURRENT[motor.index()]]
    }
    fn set_motor_current(&mut self, motor: Motor, current: f64) {
        self[CURRENT[motor.index()]] = current;
    }
    fn speed_controller(&self, motor: Motor) -> PidState {
        pid(self.part(PartId::SpeedController(motor)))
    }
    fn position_controller(&self, motor: Motor) -> PidState {
        find(PartId::PositionController(motor)).map_or_else(PidState::default, |s| pid(&self[s.range()]))
    }
    fn part(&self, part: PartId) -> &[f64] {
        &self[slot(part).range()]
    }
    fn part_mut(&mut self, part: PartId) -> &mut [f64] {
        &mut self[slot(part).range()]
    }
}

/// The same accessors on the crane's fixed-size state.
impl CraneState for StateVector {
    fn q(&self) -> Vector3<f64> {
        self.as_slice().q()
    }
    fn p(&self) -> Vector3<f64> {
        self.as_slice().p()
    }
    fn set_q(&mut self, q: &Vector3<f64>) {
        self.as_mut_slice().set_q(q)
    }
    fn set_p(&mut self, p: &Vector3<f64>) {
        self.as_mut_slice().set_p(p)
    }
    fn motor_current(&self, motor: Motor) -> f64 {
        self.as_slice().motor_current(motor)
    }
    fn set_motor_current(&mut self, motor: Motor, current: f64) {
        self.as_mut_slice().set_motor_current(motor, current)
    }
    fn speed_controller(&self, motor: Motor) -> PidState {
        self.as_slice().speed_controller(motor)
    }
    fn position_controller(&self, motor: Motor) -> PidState {
        self.as_slice().position_controller(motor)
    }
    fn part(&self, part: PartId) -> &[f64] {
        &self.as_slice()[slot(part).range()]
    }
    fn part_mut(&mut self, part: PartId) -> &mut [f64] {
        &mut self.as_mut_slice()[slot(part).range()]
    }
}

fn pid(s: &[f64]) -> PidState {
    PidState { integral: s[0], derivative_state: s[1] }
}
