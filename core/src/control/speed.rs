//! The motor speed controllers of section 4.3.1: a PID on normalized motor speed with a
//! limited integral and a filtered derivative (20-sim's library PID, as listed in the
//! thesis), the logistic current limiter of eq. 4.30 (table 4.1), the start-up hold
//! and the set-point correction by the stop signals of the limit switches.
//!
//! The controller is continuous: its two states (the limited integral uI and the
//! derivative filter state) are integrated by the simulator's solver with the rest of
//! the state, through [`SpeedController::evaluate`], which returns their rates.

pub use crate::control::current_limiter::CurrentLimiter;
use crate::drives::motor::DcMotor;
use crate::sim::parts::{defaults, parameter_table, Part, StateDef};

parameter_table! {
    /// The speed controllers' parameters (table 4.2), their current limiter's (table 4.1)
    /// and the supply they run on; the same for every motor. The upper bounds keep the
    /// loops' time constants within what an adaptive solver resolves in seconds (a gain
    /// of 1e9 V or an incline of 1e12/A would make the current loop femtoseconds fast).
    pub const PARAMETERS; pub mod param;
    Supply, "V", [f64::MIN_POSITIVE, 1000.0], 36.0, "motor supply voltage: the controllers' minimum/maximum (section 6.1.6)";
    K, "V", [f64::MIN_POSITIVE, 1000.0], 80.0, "speed controller gain per unit of normalized speed error (table 4.2)";
    Ti, "s", [1e-4, 1000.0], 0.01, "speed controller integral time (table 4.2)";
    Td, "s", [1e-4, 1000.0], 1.0, "speed controller derivative time (table 4.2)";
    N, "1", [f64::MIN_POSITIVE, 100.0], 1.0, "speed controller derivative filter factor (table 4.2)";
    CL_Gain, "1", [0.0, 10.0], 1.0, "current limiter gain (table 4.1)";
    CL_Incline, "1/A", [f64::MIN_POSITIVE, 1000.0], 20.0, "current limiter incline (table 4.1)";
    C_Limit, "A", [f64::MIN_POSITIVE, 100.0], 7.1, "motor current limit (table 4.1, fig. 4.19)";
    HoldTime, "s", [0.0, 1000.0], 0.99, "start-up hold: the speed error is zero before this time (section 4.3.1)";
}

/// The thesis's values of [`PARAMETERS`].
pub(crate) const SPEED_DEFAULTS: [f64; 9] = defaults::<9>(PARAMETERS);

/// Parameters of one motor's speed controller (table 4.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedControllerParameters {
    /// Proportional gain K [V per unit of normalized speed error].
    pub gain: f64,
    /// Integral time Ti \[s\].
    pub integral_time: f64,
    /// Derivative time Td \[s\].
    pub derivative_time: f64,
    /// Derivative filter factor N \[1\].
    pub derivative_filter: f64,
    /// Lowest output voltage \[V\] (`minimum`).
    pub min_voltage: f64,
    /// Highest output voltage \[V\] (`maximum`).
    pub max_voltage: f64,
    /// Motor speed that normalized speed 1 stands for \[rpm\] (`MaxRpm`).
    pub max_rpm: f64,
    /// The current limiter.
    pub current_limiter: CurrentLimiter,
    /// Until this time the error is held at zero (the thesis's 0.99 s) \[s\].
    pub hold_time: f64,
}

impl SpeedControllerParameters {
    /// Table 4.2 for a motor supplied with `supply` volts whose no-load speed there is
    /// `max_rpm`, with the limiter of table 4.1 and the 0.99 s start-up hold.
    pub fn table_4_2(supply: f64, max_rpm: f64) -> Self {
        let mut v = SPEED_DEFAULTS;
        v[param::Supply] = supply;
        SpeedControllerParameters { max_rpm, ..Self::from_table(&v, &DcMotor::RE50) }
    }

    /// The controller of `motor` for the values `v` of [`PARAMETERS`]: `MaxRpm` is the
    /// motor's no-load speed at the supply voltage.
    pub fn from_table(v: &[f64], motor: &DcMotor) -> Self {
        let supply = v[param::Supply];
        SpeedControllerParameters {
            gain: v[param::K],
            integral_time: v[param::Ti],
            derivative_time: v[param::Td],
            derivative_filter: v[param::N],
            min_voltage: -supply,
            max_voltage: supply,
            max_rpm: motor.no_load_rpm(supply),
            current_limiter: CurrentLimiter {
                gain: v[param::CL_Gain],
                incline: v[param::CL_Incline],
                limit: v[param::C_Limit],
            },
            hold_time: v[param::HoldTime],
        }
    }
}

/// The two continuous states of a [`Pid`] (of a speed or a position controller).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PidState {
    /// The limited integral uI \[V\].
    pub integral: f64,
    /// The derivative filter's state uDstate \[V\].
    pub derivative_state: f64,
}

/// What one evaluation of a speed controller gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedControllerOutput {
    /// Motor voltage \[V\], clamped to the supply.
    pub voltage: f64,
    /// The error the PID acted on \[1\].
    pub error: f64,
    /// The motor speed, normalized by `MaxRpm` \[1\].
    pub normalized_speed: f64,
    /// Rates of the controller's states.
    pub rates: PidState,
}

/// A speed controller with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedController {
    /// Its parameters.
    pub parameters: SpeedControllerParameters,
}

/// Set-point correction by the stop signals of one actuator (section 4.3.1): at the
/// lower stop only extension (SP ≥ 0) passes, at the upper stop only retraction.
pub fn corrected_set_point(set_point: f64, at_lower_stop: bool, at_upper_stop: bool) -> f64 {
    let mut sp = set_point;
    if at_lower_stop {
        sp = sp.clamp(0.0, 1.0);
    }
    if at_upper_stop {
        sp = sp.clamp(-1.0, 0.0);
    }
    sp
}

impl SpeedController {
    /// The controller at time `t` \[s\], for the corrected set-point `set_point`
    /// (normalized speed in [−1, 1]), the motor speed `motor_speed` [rad/s], the motor
    /// current `current` \[A\] and the controller state.
    pub fn evaluate(
        &self,
        t: f64,
        set_point: f64,
        motor_speed: f64,
        current: f64,
        state: &PidState,
    ) -> SpeedControllerOutput {
        let p = &self.parameters;
        let normalized_speed = motor_speed / (2.0 * std::f64::consts::PI) * 60.0 / p.max_rpm;
        let error =
            if t < p.hold_time { 0.0 } else { set_point - normalized_speed - p.current_limiter.correction(current) };
        let pid = Pid {
            gain: p.gain,
            integral_time: p.integral_time,
            derivative_time: p.derivative_time,
            derivative_filter: p.derivative_filter,
            min: p.min_voltage,
            max: p.max_voltage,
        };
        let (voltage, rates) = pid.evaluate(error, state);
        SpeedControllerOutput { voltage, error, normalized_speed, rates }
    }
}

/// What arrives at a speed controller's ports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedInputs {
    /// Time the controller sees \[s\] (the segment start during the start-up hold).
    pub t: f64,
    /// The corrected set-point \[1\].
    pub set_point: f64,
    /// Motor speed [rad/s].
    pub motor_speed: f64,
    /// Motor current \[A\].
    pub current: f64,
}

/// The two states of a PID (a speed or a position controller).
pub const PID_STATES: &[StateDef] = &[
    StateDef { name: "integral", unit: "1", description: "limited integral uI, in the controller's output unit" },
    StateDef { name: "derivative_state", unit: "1", description: "derivative filter state uDstate" },
];

impl Part for SpeedController {
    const STATES: &'static [StateDef] = PID_STATES;
    const PARAMETERS: &'static [crate::sim::parts::ParameterDef] = PARAMETERS;
    type Inputs = SpeedInputs;
    type Outputs = SpeedControllerOutput;

    fn evaluate(&self, i: &SpeedInputs, state: &[f64], rates: &mut [f64]) -> SpeedControllerOutput {
        let state = PidState { integral: state[0], derivative_state: state[1] };
        let out = SpeedController::evaluate(self, i.t, i.set_point, i.motor_speed, i.current, &state);
        (rates[0], rates[1]) = (out.rates.integral, out.rates.derivative_state);
        out
    }
}

/// The 20-sim library PID of section 4.3 (the speed controllers' core and the position
/// controller): uP = K e, uI = limint(K e / Ti, min, max), uD = K e N − uDstate with
/// d(uDstate)/dt = uD N / Td, output limit(uP + uI + uD, min, max).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid {
    /// Proportional gain K [output unit per error unit].
    pub gain: f64,
    /// Integral time Ti \[s\].
    pub integral_time: f64,
    /// Derivative time Td \[s\].
    pub derivative_time: f64,
    /// Derivative filter factor N \[1\].
    pub derivative_filter: f64,
    /// Lowest output.
    pub min: f64,
    /// Highest output.
    pub max: f64,
}

impl Pid {
    /// Output and state rates at error `error` and state `state`.
    pub fn evaluate(&self, error: f64, state: &PidState) -> (f64, PidState) {
        let proportional = self.gain * error;
        // limint: the integral stays in [min, max]; at a bound it only moves inwards.
        // A solver step may carry the state past a bound by one increment; the output
        // uses the clamped value, so the overshoot has no effect.
        let mut integral_rate = self.gain * error / self.integral_time;
        if (state.integral >= self.max && integral_rate > 0.0) || (state.integral <= self.min && integral_rate < 0.0) {
            integral_rate = 0.0;
        }
        let integral = state.integral.clamp(self.min, self.max);
        let derivative = self.gain * error * self.derivative_filter - state.derivative_state;
        let derivative_rate = derivative * self.derivative_filter / self.derivative_time;
        let output = (proportional + integral + derivative).clamp(self.min, self.max);
        (output, PidState { integral: integral_rate, derivative_state: derivative_rate })
    }
}
