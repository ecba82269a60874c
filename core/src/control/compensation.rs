//! Active heave compensation by the winch (issue 32, the lab's purpose: L2614-2623): the
//! winch's set-point is the feedforward of the tip's vertical velocity in the earth
//! frame, as the motion reference unit ([`crate::sea::mru`]) and the crane's own
//! kinematics give it, plus the load-height feedback of the winch's position controller
//! ([`crate::control::position`]) holding the load at its initial height in the earth
//! frame.
//!
//! The estimate of the tip's velocity: with the MRU's point r (platform frame), its
//! measured velocity v_m, attitude R_m and angular velocity ω_m, the tip's position in
//! the platform frame r_tip and its velocity there u (the crane's encoders: the
//! three-coordinate tip Jacobian times θ̇),
//!
//! ```text
//! v_tip = v_m + ω_m × R_m (r_tip − r) + R_m u
//! ```
//!
//! which is the true velocity for an ideal unit. Paying out at v_tip,z keeps the load
//! still: the feedforward is v_tip,z over the line speed per unit set-point, and the sum
//! with the feedback is limited to [−1, 1], the winch's line-speed limit (reported in the
//! run's summary when it binds).
//!
//! Motion compensation by the arms ([`ArmCompensation`]), as an offshore gangway does it:
//! the tip is held at an earth-fixed point p₀ (its point at the start) in the axes asked
//! for. The tip's velocity if the crane stood still on the platform, v_c = v_m + ω_m ×
//! R_m (r_tip − r), and its position p = p_m + R_m (r_tip − r) come from the MRU; the
//! crane's own velocity in the earth frame is J θ̇ with J = R_m J_p, J_p the generated
//! three-coordinate tip Jacobian in the platform frame, so
//!
//! ```text
//! θ̇_ref = J⁻¹ u,   uₐ = −v_c,ₐ + K (p₀ₐ − pₐ) on a held axis a, 0 on the others
//! ```
//!
//! (on an axis not held the tip moves with the platform), and each motor's speed
//! set-point is the motor speed that drives θ̇_ref through its screw or the slew gear,
//! over its `MaxRpm`, limited to [−1, 1].

use nalgebra::{Matrix3, Vector3};

use crate::control::position::{PositionController, PositionGains, TrackedQuantity};
use crate::scenario::signal::Reference;
use crate::sea::mru::MotionSample;
use crate::sim::crane::euler_zyx;

/// What compensates the platform's motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CompensationMode {
    /// Nothing: the winch holds (the comparison run).
    #[default]
    Off,
    /// The winch: feedforward of the tip's heave rate and feedback of the load's height.
    Winch,
    /// The arms hold the tip at an earth-fixed point ([`ArmCompensation`]).
    Arms,
    /// The arms hold the tip's horizontal position, the winch the load's height.
    Both,
}

impl CompensationMode {
    /// Every mode, as scenario files name them.
    pub const NAMES: [(&'static str, CompensationMode); 4] = [
        ("off", CompensationMode::Off),
        ("winch", CompensationMode::Winch),
        ("arms", CompensationMode::Arms),
        ("both", CompensationMode::Both),
    ];

    /// Whether the winch compensates.
    pub fn winch(self) -> bool {
        matches!(self, CompensationMode::Winch | CompensationMode::Both)
    }

    /// Whether the arms compensate.
    pub fn arms(self) -> bool {
        matches!(self, CompensationMode::Arms | CompensationMode::Both)
    }

    /// Its name in scenario files.
    pub fn name(self) -> &'static str {
        CompensationMode::NAMES.iter().find(|(_, m)| *m == self).expect("every mode is named").0
    }

    /// The earth axes (x, y, z) the arms hold by default: all three when the arms
    /// compensate alone, x and y when the winch takes z.
    pub fn default_arm_axes(self) -> [bool; 3] {
        [true, true, self == CompensationMode::Arms]
    }
}

/// The winch's load-height controller under compensation: it holds the load's earth
/// height at `origin` \[m\] (NaN: where it starts) with `gains`. A positive set-point pays
/// out, so the load goes down: the direction is −1.
pub fn load_hold(gains: PositionGains, origin: f64) -> PositionController {
    PositionController {
        quantity: TrackedQuantity::LoadZ,
        reference: Reference::Hold,
        gains,
        origin,
        direction: -1.0,
        feedforward: false,
    }
}

/// The load-height feedback's gains under compensation: K = 3 /m, Ti = 2 s, Td = 1 ms,
/// N = 1, chosen here. The feedforward does the compensating; the feedback only takes
/// out the drift of the paid-out wire (the speed loop's lag, the wire's stretch), so its
/// crossover K·v ≈ 3 /m · 0.23 m/s ≈ 0.7 rad/s is kept below the waves' frequencies
/// (2-6 rad/s for the lab barge), where it would fight the feedforward's own residual.
pub const HEAVE_GAINS: PositionGains =
    PositionGains { gain: 3.0, integral_time: 2.0, derivative_time: 1e-3, derivative_filter: 1.0 };

/// The tip's motion in the earth frame as the MRU tells it, if the crane stood still on
/// the platform, with the measured attitude R_m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarriedTip {
    /// p = p_m + R_m (r_tip − r) \[m\].
    pub position: Vector3<f64>,
    /// v_m + ω_m × R_m (r_tip − r) [m/s].
    pub velocity: Vector3<f64>,
    /// R_m, the platform's measured attitude.
    pub attitude: Matrix3<f64>,
}

impl CarriedTip {
    /// From the MRU's `sample` at the platform point `mru_point` and the tip at `tip` in
    /// the platform frame \[m\].
    pub fn new(sample: &MotionSample, mru_point: &Vector3<f64>, tip: &Vector3<f64>) -> CarriedTip {
        let a = sample.attitude;
        let attitude = euler_zyx(a[0], a[1], a[2]);
        let arm = attitude * (tip - mru_point);
        CarriedTip {
            position: sample.position + arm,
            velocity: sample.velocity + sample.angular_velocity().cross(&arm),
            attitude,
        }
    }

    /// The tip's estimated earth-frame velocity [m/s] when it moves at `own` [m/s] in the
    /// platform frame: v_m + ω_m × R_m (r_tip − r) + R_m `own` (see the module
    /// documentation).
    pub fn tip_velocity(&self, own: &Vector3<f64>) -> Vector3<f64> {
        self.velocity + self.attitude * own
    }
}

/// The arms' default gain on the tip's earth-frame position error: 5 /s, chosen here
/// (the speed loops settle in a few milliseconds; the waves' 2-6 rad/s are met by the
/// feedforward of the carried velocity, the gain takes out the drift).
pub const ARM_GAIN: f64 = 5.0;

/// Motion compensation by the arms (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmCompensation {
    /// The earth axes held: x, y, z.
    pub axes: [bool; 3],
    /// K [1/s].
    pub gain: f64,
    /// p₀ \[m\]: the tip's earth-frame point at the start, as the MRU measures it.
    pub point: Vector3<f64>,
}

impl ArmCompensation {
    /// θ̇_ref [rad/s] for the tip measured at `tip` \[m\], carried at `carried` [m/s] (earth
    /// frame, [`CarriedTip`]), with `jacobian` the tip's earth-frame velocity per
    /// crane coordinate rate \[m\]; zero where the Jacobian is singular.
    pub fn coordinate_rates(
        &self,
        tip: &Vector3<f64>,
        carried: &Vector3<f64>,
        jacobian: &Matrix3<f64>,
    ) -> Vector3<f64> {
        let u = Vector3::from_fn(
            |a, _| {
                if self.axes[a] {
                    -carried[a] + self.gain * (self.point[a] - tip[a])
                } else {
                    0.0
                }
            },
        );
        jacobian.lu().solve(&u).unwrap_or_else(Vector3::zeros)
    }
}
