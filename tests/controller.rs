//! The speed controller, current limiter, limit switches and DC motor against closed
//! forms: eq. 4.30's values, the PID's integral and derivative responses to a constant
//! error, and a motor driven by its controller (the pulse response of fig. 4.20).

use nalgebra::SVector;

use knuckle::control::limit_switches::stop_signals;
use knuckle::control::speed::{
    corrected_set_point, CurrentLimiter, PidState, SpeedController, SpeedControllerParameters,
};
use knuckle::drives::motor::DcMotor;
use knuckle::sim::integrator::{Rk4, System};

#[test]
fn current_limiter_follows_eq_4_30() {
    let cl = CurrentLimiter::TABLE_4_1;
    assert_eq!(cl.correction(7.1), 0.5);
    assert_eq!(cl.correction(-7.1), -0.5);
    assert!((cl.correction(8.0) - 1.0 / (1.0 + (-18.0f64).exp())).abs() < 1e-15);
    assert!(cl.correction(0.0) < 1e-60);
    // |i| is clamped to 10 A before the logistic function.
    assert_eq!(cl.correction(25.0), cl.correction(10.0));
    assert!(cl.correction(6.9) < 0.02 && cl.correction(7.3) > 0.98);
}

#[test]
fn set_point_correction_lets_only_motion_back_into_the_stroke_pass() {
    assert_eq!(corrected_set_point(-0.7, false, false), -0.7);
    assert_eq!(corrected_set_point(-0.7, true, false), 0.0);
    assert_eq!(corrected_set_point(0.7, true, false), 0.7);
    assert_eq!(corrected_set_point(0.7, false, true), 0.0);
    assert_eq!(corrected_set_point(-0.7, false, true), -0.7);
    let stroke = [0.7095, 0.946];
    assert!(stop_signals(0.7095, stroke).at_lower_stop && !stop_signals(0.7095, stroke).at_upper_stop);
    assert!(stop_signals(0.95, stroke).at_upper_stop);
    assert_eq!(stop_signals(0.8, stroke), Default::default());
}

#[test]
fn motor_constants_are_consistent() {
    let m = DcMotor::RE50;
    // In SI units the back-EMF constant equals the torque constant (to the datasheet's rounding).
    assert!((m.back_emf_constant() - m.torque_constant).abs() / m.torque_constant < 1e-3);
    assert!((m.no_load_rpm(36.0) - 5688.0).abs() < 1e-9);
    // The screw speeds of section 5.5.2 at that motor speed: 218.5 rpm (lower, 26:1) and 374.5 rpm (upper, 15.17:1).
    assert!((m.no_load_rpm(36.0) / 26.0 - 218.5).abs() < 0.5);
    assert!((m.no_load_rpm(36.0) / 15.17 - 374.5).abs() < 0.5);
    // No current flows at the no-load speed.
    let omega = 36.0 / m.back_emf_constant();
    assert!(m.current_rate(36.0, 0.0, omega).abs() < 1e-9);
    assert!((m.electrical_time_constant() - 0.000177 / 0.224).abs() < 1e-15);
}

/// The controller alone with a frozen plant: constant speed error.
struct FrozenPlant {
    controller: SpeedController,
    set_point: f64,
}

impl System<2> for FrozenPlant {
    type Error = std::convert::Infallible;
    fn derivative(&mut self, t: f64, x: &SVector<f64, 2>) -> Result<SVector<f64, 2>, Self::Error> {
        let state = PidState { integral: x[0], derivative_state: x[1] };
        let out = self.controller.evaluate(t, self.set_point, 0.0, 0.0, &state);
        Ok(SVector::from([out.rates.integral, out.rates.derivative_state]))
    }
}

#[test]
fn pid_responds_to_a_constant_error_as_its_closed_form() {
    let p = SpeedControllerParameters::table_4_2(36.0, 5688.0);
    let controller = SpeedController { parameters: p };
    let e = 0.01;
    let mut plant = FrozenPlant { controller, set_point: e };
    // Before the hold time nothing moves.
    let out = controller.evaluate(0.5, e, 0.0, 0.0, &PidState::default());
    assert_eq!((out.voltage, out.error, out.rates), (0.0, 0.0, PidState::default()));
    // From t0 = 1 s: uI = K e (t − t0)/Ti until it reaches 36 V; uD = K e N exp(−N (t − t0)/Td).
    let t0 = 1.0;
    let mut worst: f64 = 0.0;
    Rk4 { step: 1e-4 }
        .integrate(&mut plant, t0, SVector::zeros(), t0 + 1.0, |t, x| {
            let s = t - t0;
            let integral = (p.gain * e * s / p.integral_time).min(p.max_voltage);
            let derivative = p.gain * e * p.derivative_filter * (-p.derivative_filter * s / p.derivative_time).exp();
            let state = PidState { integral: x[0], derivative_state: x[1] };
            let got = controller.evaluate(t, e, 0.0, 0.0, &state);
            let want = (p.gain * e + integral + derivative).clamp(p.min_voltage, p.max_voltage);
            worst = worst.max((got.voltage - want).abs());
            // Away from the kink where the integral saturates, the states match too.
            // (A solver step may carry the state past the bound by one increment; the
            // controller uses the clamped value, and so does this check.)
            if (s - 36.0 * p.integral_time / (p.gain * e)).abs() > 1e-3 {
                let effective = x[0].clamp(p.min_voltage, p.max_voltage);
                assert!((effective - integral).abs() < 1e-6, "uI {effective} vs {integral} at {s}");
                assert!(x[0] - p.max_voltage < 1e-2, "uI ran away: {}", x[0]);
            }
        })
        .unwrap();
    assert!(worst < 1e-6, "voltage off by {worst}");
}

/// A motor on a pure inertia, run by its speed controller.
struct MotorOnInertia {
    motor: DcMotor,
    controller: SpeedController,
    inertia: f64,
    set_point: f64,
}

impl System<4> for MotorOnInertia {
    type Error = std::convert::Infallible;
    fn derivative(&mut self, t: f64, x: &SVector<f64, 4>) -> Result<SVector<f64, 4>, Self::Error> {
        let (current, speed) = (x[0], x[1]);
        let state = PidState { integral: x[2], derivative_state: x[3] };
        let out = self.controller.evaluate(t, self.set_point, speed, current, &state);
        Ok(SVector::from([
            self.motor.current_rate(out.voltage, current, speed),
            self.motor.torque(current) / self.inertia,
            out.rates.integral,
            out.rates.derivative_state,
        ]))
    }
}

#[test]
fn motor_accelerates_at_the_current_limit_and_settles_on_the_set_point() {
    let motor = DcMotor::RE50;
    let controller =
        SpeedController { parameters: SpeedControllerParameters::table_4_2(36.0, motor.no_load_rpm(36.0)) };
    // Rotor, gearbox and screw of a lower actuator seen from the motor [kg m²].
    let inertia = 5.6e-5 + 9.1e-7 + 0.00011 / 26.0f64.powi(2);
    let mut sys = MotorOnInertia { motor, controller, inertia, set_point: 0.5 };
    let h = 1e-5;
    let (mut peak, mut over_limit_time, mut last) = (0.0f64, 0.0f64, SVector::<f64, 4>::zeros());
    Rk4 { step: h }
        .integrate(&mut sys, 0.0, SVector::zeros(), 1.5, |_, x| {
            peak = peak.max(x[0].abs());
            if x[0].abs() > 7.1 * 1.1 {
                over_limit_time += h;
            }
            last = *x;
        })
        .unwrap();
    let normalized = last[1] / (2.0 * std::f64::consts::PI) * 60.0 / motor.no_load_rpm(36.0);
    assert!((normalized - 0.5).abs() < 5e-3, "settled at {normalized}");
    // The limiter holds the current at about 7.1 A while the motor accelerates.
    assert!(peak > 6.5, "peak current {peak} A: the limiter never came into play");
    assert!(over_limit_time < 0.05, "{over_limit_time} s above 7.1 A + 10 %");
}

#[test]
fn reference_rates_are_the_derivatives_of_the_references() {
    use knuckle::scenario::signal::Reference;
    let references = [
        Reference::Wave { amplitude: 0.1, period: 2.8, start: 1.0 },
        Reference::Pendulum { length: 1.0, max_angle: 0.2, gravity: 9.81, start: 0.5 },
    ];
    for r in references {
        assert_eq!(r.rate(0.4), 0.0, "{r:?}: at rest before the start");
        for k in 0..40 {
            let t = 1.05 + 0.137 * k as f64;
            let h = 1e-5;
            let numeric = (r.offset(t + h) - r.offset(t - h)) / (2.0 * h);
            assert!((r.rate(t) - numeric).abs() < 1e-8, "{r:?} at {t} s: {} vs {numeric}", r.rate(t));
        }
    }
}

#[test]
fn feedforward_adds_the_set_point_of_the_reference_rate_and_the_sum_is_limited() {
    use knuckle::control::position::{PositionController, PositionGains, TrackedQuantity};
    use knuckle::control::speed::PidState;
    use knuckle::scenario::signal::Reference;
    let reference = Reference::Wave { amplitude: 0.1, period: 2.8, start: 0.0 };
    let mut pc = PositionController {
        quantity: TrackedQuantity::LoadZ,
        reference,
        gains: PositionGains::WINCH,
        origin: 3.0,
        direction: -1.0,
        feedforward: true,
    };
    let state = PidState { integral: 0.0, derivative_state: 0.0 };
    // On the reference, with the PID at rest, the set-point is the reference's rate over
    // the line speed per set-point, paying out (positive) as the load goes down.
    let (t, per_set_point) = (0.7, 0.234);
    let measured = pc.reference_at(t);
    let out = pc.evaluate(t, measured, per_set_point, &state);
    let want = 0.1 * 2.0 * std::f64::consts::PI / 2.8 * (2.0 * std::f64::consts::PI * t / 2.8).sin() / per_set_point;
    assert!((out.set_point - want).abs() < 1e-12, "{} vs {want}", out.set_point);
    assert!(out.set_point > 0.9);
    // 1 cm behind (the load too high): the PID adds K·e on top, the sum limited to 1.
    let out = pc.evaluate(t, measured + 0.01, per_set_point, &state);
    assert_eq!(out.set_point, 1.0);
    assert!((out.rates.integral - 15.0 * 0.01 / 0.2).abs() < 1e-12, "the PID's integral rises at K e / Ti");
    // Without feedforward the PID alone.
    pc.feedforward = false;
    let out = pc.evaluate(t, measured + 0.001, per_set_point, &state);
    assert!(
        (out.set_point - 15.0 * 0.001 * 2.0).abs() < 1e-9,
        "P and the unfiltered D at the start: {}",
        out.set_point
    );
}
