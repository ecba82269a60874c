//! The thesis's lab tests 1 and 2 (sections 7.3-7.4) on the adaptive solver: the
//! actuators' travel times, the arms' accelerations and the motor currents.

use nalgebra::Vector3;

use knuckle::simulator::{Crane, CraneModel, SetPoints};
use knuckle::solver::{integrate_adaptive, Tolerances};

/// Runs a full-power step on link `link` (0 lower, 1 upper) of the short arm with 16 kg
/// from θ = (0, 30.2°, −90.5°) until its upper stop trips. Returns the travel time
/// (from leaving the start length by 0.5 mm to the stop), the peak angular acceleration
/// of the arm the link drives [deg/s²], and the time the motor current spent above the
/// limiter's band (7.1 A + 10 %).
fn full_power_step(link: usize) -> (f64, f64, f64) {
    let model = CraneModel::thesis("short", 16.0).unwrap();
    let set_points = move |_| {
        if link == 0 {
            SetPoints { lower: 1.0, upper: 0.0, slew: 0.0 }
        } else {
            SetPoints { lower: 0.0, upper: 1.0, slew: 0.0 }
        }
    };
    let mut crane = Crane::new(&model, set_points);
    let x0 = model.initial_state(Vector3::new(0.0, 30.2f64.to_radians(), -90.5f64.to_radians()));
    let start = crane.observe(0.0, &x0).unwrap().0.link_lengths[link];
    let (mut left, mut stopped, mut peak_acc, mut over, mut last_t) = (None, None, 0.0f64, 0.0, 0.0);
    let mut sim = Crane::new(&model, set_points);
    let tol = Tolerances { relative: 1e-6, absolute: 1e-9 };
    integrate_adaptive(&mut sim, 0.0, x0, 12.0, tol, |t, x| {
        let (obs, _) = crane.observe(t, x).unwrap();
        if left.is_none() && obs.link_lengths[link] >= start + 0.5e-3 {
            left = Some(t);
        }
        peak_acc = peak_acc.max(obs.q_ddot[1 + link].abs());
        if obs.currents[link].abs() > 7.1 * 1.1 {
            over += t - last_t;
        }
        last_t = t;
        if obs.stops[link].at_upper_stop {
            stopped = Some(t);
            return false;
        }
        true
    })
    .unwrap();
    let (left, stopped) = (left.expect("the actuator moved"), stopped.expect("the upper stop tripped"));
    (stopped - left, peak_acc.to_degrees(), over)
}

#[test]
fn lab_test_1_lower_arm_travel() {
    // Section 7.3: "under 7 s" from the lower to the upper position; 6.5 s is the
    // free-speed bound (36.4 mm/s over the 236.5 mm stroke); over 20 deg/s².
    let (travel, acc, over) = full_power_step(0);
    eprintln!(
        "lab test 1: travel {travel:.3} s, peak lower-arm acceleration {acc:.1} deg/s², {over:.4} s above 7.81 A"
    );
    assert!((6.5..=7.0).contains(&travel), "travel {travel} s");
    assert!(acc > 20.0, "peak acceleration {acc} deg/s²");
    assert!(over < 0.05, "{over} s above the limiter band");
}

#[test]
fn lab_test_2_upper_arm_travel() {
    // Section 7.4: the upper actuator from its lower to its upper stop in 3.85-4.5 s;
    // the thesis reports over 70 deg/s² from its approximate actuator kinematics.
    let (travel, acc, over) = full_power_step(1);
    eprintln!(
        "lab test 2: travel {travel:.3} s, peak upper-arm acceleration {acc:.1} deg/s², {over:.4} s above 7.81 A"
    );
    assert!((3.85..=4.5).contains(&travel), "travel {travel} s");
    assert!(acc > 60.0, "peak acceleration {acc} deg/s²");
    assert!(over < 0.05, "{over} s above the limiter band");
}
