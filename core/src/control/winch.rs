//! The winch motor and brake controller of section 4.3.1 (L1193, L1258-1279, table
//! 4.2): the winch's speed loop is the common speed controller
//! ([`crate::control::speed::SpeedController`], with the EC60's `MaxRpm` and its 5.5 A
//! limit); this file adds the set-point correction by wire length and stored wire and
//! the brake controller, a PID on the "brake condition" whose output in [0, 1] is the
//! brake signal ([`crate::drives::brake::Brake::torque`]).

use crate::control::speed::{Pid, PidState, PID_STATES};
use crate::sim::parts::{defaults, parameter_table, ParameterDef, Part, StateDef};

parameter_table! {
    /// The brake controller's parameters (table 4.2).
    pub const PARAMETERS; pub mod param;
    K_B, "1", [f64::MIN_POSITIVE, 1000.0], 80.0, "brake controller gain per unit of brake condition (table 4.2)";
    Ti_B, "s", [1e-4, 1000.0], 0.01, "brake controller integral time (table 4.2)";
    Td_B, "s", [1e-4, 1000.0], 1.0, "brake controller derivative time (table 4.2)";
    N_B, "1", [f64::MIN_POSITIVE, 100.0], 1.0, "brake controller derivative filter factor (table 4.2)";
}

/// The shortest wire the controller lets out: below it only paying out passes \[m\]
/// (L1258: `if (WireLenght<=0.1)`).
pub const MIN_WIRE_LENGTH: f64 = 0.1;

/// Set-point correction of the winch (L1258-1267): with `wire_length` at or below
/// [`MIN_WIRE_LENGTH`] only paying out (SP ≥ 0) passes; with the reel at or below its
/// empty diameter (`reel_diameter` ≤ `empty_diameter`) only hauling in (SP ≤ 0).
pub fn corrected_winch_set_point(set_point: f64, wire_length: f64, reel_diameter: f64, empty_diameter: f64) -> f64 {
    let mut sp = set_point;
    if wire_length <= MIN_WIRE_LENGTH {
        sp = sp.clamp(0.0, 1.0);
    }
    if reel_diameter <= empty_diameter {
        sp = sp.clamp(-1.0, 0.0);
    }
    sp
}

/// The brake controller (L1269-1279): BrakeCondition = |MVCorr| − |SPCorr|, positive
/// when the winch turns faster than it is asked to (a deceleration request or an
/// overspeed), through the common PID limited to [0, 1]. The thesis's derivative state
/// integrates the motor PID's `uD`; a typo for the brake's own `uD_B`, which is used
/// here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeController {
    /// The PID, output limited to [`minimum_B`, `maximum_B`] = [0, 1].
    pub pid: Pid,
}

/// The thesis's values of [`PARAMETERS`].
pub const BRAKE_CONTROLLER_DEFAULTS: [f64; 4] = defaults::<4>(PARAMETERS);

/// What one evaluation of the brake controller gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeControllerOutput {
    /// The brake signal in [0, 1].
    pub signal: f64,
    /// The brake condition the PID acted on \[1\].
    pub condition: f64,
    /// Rates of the controller's states.
    pub rates: PidState,
}

impl BrakeController {
    /// The controller of the values `v` of [`PARAMETERS`], in its order.
    pub fn from_table(v: &[f64]) -> BrakeController {
        BrakeController {
            pid: Pid {
                gain: v[param::K_B],
                integral_time: v[param::Ti_B],
                derivative_time: v[param::Td_B],
                derivative_filter: v[param::N_B],
                min: 0.0,
                max: 1.0,
            },
        }
    }

    /// The controller for the motor's normalized speed `normalized_speed` (MVCorr) and
    /// the corrected set-point `set_point` (SPCorr), at its `state`.
    pub fn evaluate(&self, normalized_speed: f64, set_point: f64, state: &PidState) -> BrakeControllerOutput {
        let condition = normalized_speed.abs() - set_point.abs();
        let (signal, rates) = self.pid.evaluate(condition, state);
        BrakeControllerOutput { signal, condition, rates }
    }
}

/// What arrives at the brake controller's ports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeInputs {
    /// The winch motor's speed normalized by `MaxRpm` \[1\].
    pub normalized_speed: f64,
    /// The corrected set-point \[1\].
    pub set_point: f64,
}

impl Part for BrakeController {
    const STATES: &'static [StateDef] = PID_STATES;
    const PARAMETERS: &'static [ParameterDef] = PARAMETERS;
    type Inputs = BrakeInputs;
    type Outputs = BrakeControllerOutput;

    fn evaluate(&self, i: &BrakeInputs, state: &[f64], rates: &mut [f64]) -> BrakeControllerOutput {
        let state = PidState { integral: state[0], derivative_state: state[1] };
        let out = BrakeController::evaluate(self, i.normalized_speed, i.set_point, &state);
        (rates[0], rates[1]) = (out.rates.integral, out.rates.derivative_state);
        out
    }
}
