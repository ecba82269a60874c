//! The winch's disc brake on the reel shaft (section 4.2.4, L1174; section 5.6.2, eq.
//! 5.12, table 5.33): the friction law of eq. 4.24 scaled by a brake signal in [0, 1],
//! "the amount of force supplied to the brake".
//!
//! Eq. 4.24 as printed is not odd in speed when μ_s ≠ μ_c (as here: 0.008 against
//! 0.006): it gives +5 N m at rest, a static peak only for positive speeds and a level
//! of ½(μ_s + μ_c) F_N = 35 N m. A brake opposes motion either way, so knuckle uses
//! the odd form of the same law ([`Friction::odd_torque`]): the Stribeck term is
//! mirrored, giving zero at rest, the static peak μ_s F_N (the 40 N m holding torque of
//! eq. 5.12) and the Coulomb level μ_c F_N (30 N m) in both directions. The viscous
//! term is scaled by the signal too: a released brake exerts nothing.
//!
//! The tanh of eq. 4.24 makes the law slide at every torque: a held reel would creep at
//! atanh(τ/(μ_s F_N))/s (1.8e-4 rad/s under the 16 kg load). A brake that holds sticks,
//! so the brake has a stick mode ([`crate::sim::hoist`] switches it by events): stuck,
//! it exerts the torque that brings the reel to rest within [`GRIP_TIME`], as long as
//! that is within its static capacity signal·μ_s F_N ([`Brake::static_capacity`]);
//! it sticks again when the reel turns slower than 1/s ([`Brake::stick_speed`]) and the
//! torque it would need is [`STICK_HYSTERESIS`] of the holding torque inside it.

use crate::drives::friction::Friction;
use crate::sim::parts::{defaults, parameter_table};

parameter_table! {
    /// The brake's friction (table 5.33): the coefficients include the disc radius, so
    /// μ_s F_N is the holding torque, 0.008·5000 = 40 N m (eq. 5.12: 0.1·5000 N·0.08 m).
    pub const PARAMETERS; pub mod param;
    BR_mu_s, "m", [0.0, 10.0], 0.008, "brake static friction coefficient times the disc radius (table 5.33)";
    BR_mu_c, "m", [0.0, 10.0], 0.006, "brake Coulomb friction coefficient times the disc radius (table 5.33)";
    BR_mu_v, "N m s/rad", [0.0, 1000.0], 0.0002, "brake viscous friction coefficient (table 5.33)";
    BR_s, "s/rad", [1.0, 100000.0], 1000.0, "brake friction slope s (table 5.33)";
    BR_FN, "N", [0.0, 1e6], 5000.0, "brake pad force at full signal (table 5.33; about 5 kN from the servo, L2261-2271)";
}

/// Time constant with which a stuck brake brings the reel to rest \[s\]: the pads' grip,
/// a tenth of the 10 ms the brake controller's `Ti_B` gives it.
pub const GRIP_TIME: f64 = 1e-3;

/// Fraction of the holding torque μ_s F_N by which the torque a stuck brake needs must
/// stay inside its capacity for it to stick again after it slipped (the mode's
/// hysteresis, so that breaking away and sticking cannot alternate at one instant).
pub const STICK_HYSTERESIS: f64 = 0.01;

/// The brake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Brake {
    /// Friction per unit of pad force, eq. 4.24 (odd form).
    pub friction: Friction,
    /// Pad force at signal 1 \[N\] (`BR_FN`).
    pub pad_force: f64,
}

impl Brake {
    /// The brake of table 5.33.
    pub const TABLE_5_33: Brake = Brake::from_table(&defaults::<5>(PARAMETERS));

    /// The brake of the values `v` of [`PARAMETERS`], in its order.
    pub const fn from_table(v: &[f64]) -> Brake {
        Brake { friction: Friction::from_table(v), pad_force: v[param::BR_FN] }
    }

    /// Brake torque [N m] at signal `signal` (clamped to [0, 1]) and reel speed
    /// `speed` [rad/s], against the motion: odd in `speed`.
    pub fn torque(&self, signal: f64, speed: f64) -> f64 {
        signal.clamp(0.0, 1.0) * self.friction.odd_torque(self.pad_force, speed)
    }

    /// The torque a stuck brake holds at signal `signal` (clamped to [0, 1]) [N m]:
    /// signal·μ_s F_N.
    pub fn static_capacity(&self, signal: f64) -> f64 {
        signal.clamp(0.0, 1.0) * self.friction.static_coefficient * self.pad_force
    }

    /// Speed below which a slipping brake may stick [rad/s]: 1/s, where the tanh of eq.
    /// 4.24 has fallen to 0.76 of its level.
    pub fn stick_speed(&self) -> f64 {
        1.0 / self.friction.slope
    }

    /// The largest torque the sliding law gives at full signal [N m]: the static peak
    /// of its friction, about μ_s F_N.
    pub fn holding_torque(&self) -> f64 {
        // The peak of μ_s tanh(s v) − …: at s v ≈ 3-4, where tanh is within 1e-3 of 1.
        (1..=800).map(|k| self.torque(1.0, k as f64 * 0.01 / self.friction.slope)).fold(0.0, f64::max)
    }
}
