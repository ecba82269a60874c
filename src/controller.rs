//! The motor speed controllers of section 4.3.1: a PID on normalized motor speed with a
//! limited integral and a filtered derivative (20-sim's library PID, as listed in the
//! thesis), the logistic current limiter of eq. 4.30 (table 4.1), the start-up hold
//! and the set-point correction by the stop signals of the limit switches.
//!
//! The controller is continuous: its two states (the limited integral uI and the
//! derivative filter state) are integrated by the simulator's solver with the rest of
//! the state, through [`SpeedController::evaluate`], which returns their rates.

/// The logistic current limiter, eq. 4.30: CL = sign(i)·gain / (1 + exp(−incline (|i| − limit))),
/// with |i| clamped to [0, 10] A as in the thesis's listing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentLimiter {
    /// CL_Gain \[1\].
    pub gain: f64,
    /// CL_Incline [1/A].
    pub incline: f64,
    /// C_Limit, the motor's current limit \[A\].
    pub limit: f64,
}

impl CurrentLimiter {
    /// Table 4.1 with the 7.1 A limit of fig. 4.19.
    pub const TABLE_4_1: CurrentLimiter = CurrentLimiter { gain: 1.0, incline: 20.0, limit: 7.1 };

    /// The correction subtracted from the speed error at motor current `current` \[A\].
    pub fn correction(&self, current: f64) -> f64 {
        let magnitude = self.gain / (1.0 + (-self.incline * (current.abs().clamp(0.0, 10.0) - self.limit)).exp());
        if current >= 0.0 {
            magnitude
        } else {
            -magnitude
        }
    }
}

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
        SpeedControllerParameters {
            gain: 80.0,
            integral_time: 0.01,
            derivative_time: 1.0,
            derivative_filter: 1.0,
            min_voltage: -supply,
            max_voltage: supply,
            max_rpm,
            current_limiter: CurrentLimiter::TABLE_4_1,
            hold_time: 0.99,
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
