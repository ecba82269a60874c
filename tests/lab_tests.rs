//! The adaptive solver against a closed form, and the thesis's lab test 1 (section 7.3)
//! run on it: the lower actuator's travel time and the lower arm's acceleration.

use nalgebra::{SVector, Vector3};

use knuckle::integrator::System;
use knuckle::simulator::{Crane, CraneModel, SetPoints};
use knuckle::solver::{integrate_adaptive, Tolerances};

struct Oscillator;

impl System<2> for Oscillator {
    type Error = std::convert::Infallible;
    fn derivative(&mut self, _t: f64, x: &SVector<f64, 2>) -> Result<SVector<f64, 2>, Self::Error> {
        Ok(SVector::from([x[1], -x[0]]))
    }
}

#[test]
fn adaptive_solver_follows_a_harmonic_oscillator() {
    let tol = Tolerances { relative: 1e-8, absolute: 1e-10 };
    let (t, x) = integrate_adaptive(&mut Oscillator, 0.0, SVector::from([1.0, 0.0]), 3.0, tol, |_, _| true).unwrap();
    assert!((t - 3.0).abs() < 1e-12);
    assert!((x[0] - 3f64.cos()).abs() < 1e-5 && (x[1] + 3f64.sin()).abs() < 1e-5, "{x:?}");
}

#[test]
fn lab_test_1_lower_arm_travel() {
    // Short arm, 16 kg, θ = (0, 30.2°, −90.5°), full power on the lower actuator from
    // t = 0 (the controllers hold until 0.99 s) until its upper stop trips.
    let model = CraneModel::thesis("short", 16.0).unwrap();
    let mut crane = Crane::new(&model, |_| SetPoints { lower: 1.0, upper: 0.0, slew: 0.0 });
    let x0 = model.initial_state(Vector3::new(0.0, 30.2f64.to_radians(), -90.5f64.to_radians()));
    let start = crane.observe(0.0, &x0).unwrap().0.link_lengths[0];
    let (mut left, mut stopped, mut peak_acc, mut peak_current, mut over) = (None, None, 0.0f64, 0.0f64, 0.0);
    let mut last_t = 0.0;
    let mut sim = Crane::new(&model, |_| SetPoints { lower: 1.0, upper: 0.0, slew: 0.0 });
    let tol = Tolerances { relative: 1e-6, absolute: 1e-9 };
    integrate_adaptive(&mut sim, 0.0, x0, 10.0, tol, |t, x| {
        let (obs, _) = crane.observe(t, x).unwrap();
        if left.is_none() && obs.link_lengths[0] >= start + 0.5e-3 {
            left = Some(t);
        }
        peak_acc = peak_acc.max(obs.q_ddot[1].abs());
        peak_current = peak_current.max(obs.currents[0].abs());
        if obs.currents[0].abs() > 7.1 * 1.1 {
            over += t - last_t;
        }
        last_t = t;
        if obs.stops[0].at_upper_stop {
            stopped = Some(t);
            return false;
        }
        true
    })
    .unwrap();
    let (left, stopped) = (left.expect("the actuator moved"), stopped.expect("the upper stop tripped"));
    let travel = stopped - left;
    eprintln!(
        "lab test 1: travel {travel:.3} s (left at {left:.3} s, stop at {stopped:.3} s), peak lower-arm acceleration {:.1} deg/s², peak current {peak_current:.2} A, {over:.4} s above 7.81 A",
        peak_acc.to_degrees()
    );
    assert!((6.5..=7.0).contains(&travel), "travel {travel} s");
    assert!(peak_acc.to_degrees() > 20.0, "peak acceleration {} deg/s²", peak_acc.to_degrees());
    assert!(over < 0.05, "{over} s above the limiter band");
}
