//! The logistic current limiter of eq. 4.30 (table 4.1): the correction the speed
//! controllers subtract from their speed error as the motor current nears its limit.
//! Its parameters are rows of the speed controller's table ([`crate::control::speed`]).

use crate::control::speed::{param, SPEED_DEFAULTS};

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
    pub const TABLE_4_1: CurrentLimiter = CurrentLimiter {
        gain: SPEED_DEFAULTS[param::CL_Gain],
        incline: SPEED_DEFAULTS[param::CL_Incline],
        limit: SPEED_DEFAULTS[param::C_Limit],
    };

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
