//! The tip position controller of section 4.3: the 20-sim library PID ([`Pid`]),
//! unaltered as the thesis says, turning the error between a position reference
//! ([`Reference`]) and the measured tip coordinate into a speed set-point in [−1, 1] for
//! one motor's speed controller (the upper actuator for the wave of fig. 5.39, the slew
//! drive for the pendulum of fig. 5.52). The thesis gives no gains for it; the defaults
//! here are documented in [`PositionGains::DEFAULT`].

use crate::control::speed::{Pid, PidState, PID_STATES};
use crate::scenario::signal::Reference;
use crate::sim::parts::{Part, StateDef};

/// The tip coordinate a position controller acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackedQuantity {
    /// The tip's height z \[m\].
    TipZ,
    /// The tip's horizontal position x \[m\] (perpendicular to the arm plane at θ1 = 0).
    TipX,
    /// The height z of the load on the wire \[m\] (the winch's controller).
    LoadZ,
}

impl TrackedQuantity {
    /// Index into the tip position vector.
    pub fn axis(self) -> usize {
        match self {
            TrackedQuantity::TipX => 0,
            TrackedQuantity::TipZ | TrackedQuantity::LoadZ => 2,
        }
    }

    /// Name as scenario files and CSV columns write it.
    pub fn name(self) -> &'static str {
        match self {
            TrackedQuantity::TipX => "tip_x",
            TrackedQuantity::TipZ => "tip_z",
            TrackedQuantity::LoadZ => "load_z",
        }
    }
}

/// PID gains of a position controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionGains {
    /// K [1/m]: set-point per metre of error.
    pub gain: f64,
    /// Ti \[s\].
    pub integral_time: f64,
    /// Td \[s\].
    pub derivative_time: f64,
    /// N \[1\].
    pub derivative_filter: f64,
}

impl PositionGains {
    /// K = 100 /m (full speed at 1 cm of error), Ti = 0.5 s, Td = 0.05 s, N = 1: chosen
    /// here, as the thesis gives none. With the upper drive's free tip speed of about
    /// 0.3 m/s per unit set-point the proportional loop alone has a time constant of
    /// ≈ 1/(K·0.3 m/s) ≈ 0.03 s, well below the wave's 2.8 s period and well above the
    /// speed loop's few milliseconds; K = 200 /m already limit-cycles on the speed loop.
    pub const DEFAULT: PositionGains =
        PositionGains { gain: 100.0, integral_time: 0.5, derivative_time: 0.05, derivative_filter: 1.0 };

    /// The winch's position loop on the load's height, with the reference's rate fed
    /// forward ([`PositionController::feedforward`]): K = 15 /m, Ti = 0.2 s, Td = 1 ms,
    /// N = 1, chosen here (the thesis gives none). The load hangs on an elastic wire
    /// that bounces at about 31 Hz with 0.2 % damping, measured at the far end of it, so
    /// the loop's crossover K·v (v ≈ 0.23 m/s of line per unit set-point) is kept near
    /// 3.5 rad/s, far below the bounce, and the derivative, which would pass the bounce
    /// at up to twice K, is kept out of its band (Td = 1 ms); the feedforward does the
    /// following, the loop only corrects. K = 100 /m without feedforward limit-cycles
    /// on the bounce (docs/physics.md, "The winch's position loop").
    pub const WINCH: PositionGains =
        PositionGains { gain: 15.0, integral_time: 0.2, derivative_time: 1e-3, derivative_filter: 1.0 };
}

/// A position controller on one motor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionController {
    /// What it controls.
    pub quantity: TrackedQuantity,
    /// The reference, relative to the quantity's initial value.
    pub reference: Reference,
    /// Its gains.
    pub gains: PositionGains,
    /// The quantity's initial value \[m\]: the reference's origin.
    pub origin: f64,
    /// +1 if a positive set-point increases the quantity, −1 if it decreases it (from the
    /// kinematics at the initial pose).
    pub direction: f64,
    /// Whether the reference's rate is fed forward: the set-point that would move the
    /// quantity at that rate ([`PositionInputs::rate_per_set_point`]) is added to the
    /// PID's output and the sum limited to [−1, 1]. The PID keeps its own limits
    /// (limits that moved with the feedforward made its limited integral chatter
    /// against a moving bound, and the solver stalled on it).
    pub feedforward: bool,
}

/// What one evaluation gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionControllerOutput {
    /// Speed set-point \[1\], in [−1, 1].
    pub set_point: f64,
    /// Reference value \[m\].
    pub reference: f64,
    /// Tracking error, reference − measured \[m\].
    pub error: f64,
    /// State rates.
    pub rates: PidState,
}

impl PositionController {
    /// The reference at `t` \[s\] \[m\].
    pub fn reference_at(&self, t: f64) -> f64 {
        self.origin + self.reference.offset(t)
    }

    /// The controller at `t` \[s\] for the measured quantity `measured` \[m\], which
    /// moves at `rate_per_set_point` [m/s] per unit set-point (used only with
    /// [`PositionController::feedforward`]).
    pub fn evaluate(
        &self,
        t: f64,
        measured: f64,
        rate_per_set_point: f64,
        state: &PidState,
    ) -> PositionControllerOutput {
        let reference = self.reference_at(t);
        let error = reference - measured;
        let feedforward = if self.feedforward {
            (self.direction * self.reference.rate(t) / rate_per_set_point).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let g = &self.gains;
        let pid = Pid {
            gain: g.gain,
            integral_time: g.integral_time,
            derivative_time: g.derivative_time,
            derivative_filter: g.derivative_filter,
            min: -1.0,
            max: 1.0,
        };
        let (output, rates) = pid.evaluate(self.direction * error, state);
        PositionControllerOutput { set_point: (output + feedforward).clamp(-1.0, 1.0), reference, error, rates }
    }
}

/// What arrives at a position controller's ports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionInputs {
    /// Time \[s\].
    pub t: f64,
    /// The measured quantity \[m\].
    pub measured: f64,
    /// How fast the quantity moves per unit set-point at no load [m/s] (for the
    /// feedforward; any value without it).
    pub rate_per_set_point: f64,
}

impl Part for PositionController {
    const STATES: &'static [StateDef] = PID_STATES;
    /// None: its gains come with the scenario (see [`PositionGains`]).
    const PARAMETERS: &'static [crate::sim::parts::ParameterDef] = &[];
    type Inputs = PositionInputs;
    type Outputs = PositionControllerOutput;

    fn evaluate(&self, i: &PositionInputs, state: &[f64], rates: &mut [f64]) -> PositionControllerOutput {
        let state = PidState { integral: state[0], derivative_state: state[1] };
        let out = PositionController::evaluate(self, i.t, i.measured, i.rate_per_set_point, &state);
        (rates[0], rates[1]) = (out.rates.integral, out.rates.derivative_state);
        out
    }
}
