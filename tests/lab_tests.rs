//! The thesis's lab tests 1 and 2 (sections 7.3-7.4) on the adaptive solver: the
//! actuators' travel times, the arms' accelerations and the motor currents.

use knuckle::scenario::run::{run, travel_time};
use knuckle::scenario::{Scenario, StopAt};

/// Runs the built-in full-power step `name` on link `link` (0 lower, 1 upper): the short
/// arm with 16 kg from θ = (0, 30.2°, −90.5°) until the link's upper stop trips. Returns
/// the travel time (from leaving the start length by 0.5 mm to the stop), the peak
/// angular acceleration of the arm the link drives [deg/s²], and the time the motor
/// current spent above the limiter's band (7.1 A + 10 %).
fn full_power_step(name: &str, link: usize) -> (f64, f64, f64) {
    let s = Scenario::built_in(name).unwrap();
    let pose = s.initial_pose.map(f64::to_degrees);
    assert_eq!((s.configuration.as_str(), s.load), ("short", 16.0));
    assert!(pose.iter().zip([0.0, 30.2, -90.5]).all(|(a, b)| (a - b).abs() < 1e-12), "{pose:?}");
    assert_eq!(s.stop_at, Some(StopAt { link, upper: true }));
    let result = run(&s, &s.model(None, &[]).unwrap()).unwrap();
    let last = result.samples.last().unwrap().observation;
    assert!(last.stops[link].at_upper_stop, "the upper stop tripped");
    let travel = travel_time(&result, StopAt { link, upper: true }).expect("the actuator moved and stopped");
    let peak_acc = result.samples.iter().map(|s| s.observation.q_ddot[1 + link].abs()).fold(0.0, f64::max);
    let over = result
        .samples
        .windows(2)
        .filter(|w| w[1].observation.currents[link].abs() > 7.1 * 1.1)
        .map(|w| w[1].t - w[0].t)
        .fold(0.0, |a, b| a + b);
    (travel, peak_acc.to_degrees(), over)
}

#[test]
fn lab_test_1_lower_arm_travel() {
    // Section 7.3: "under 7 s" from the lower to the upper position; 6.5 s is the
    // free-speed bound (36.4 mm/s over the 236.5 mm stroke); over 20 deg/s².
    let (travel, acc, over) = full_power_step("lab-test-1", 0);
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
    let (travel, acc, over) = full_power_step("lab-test-2", 1);
    eprintln!(
        "lab test 2: travel {travel:.3} s, peak upper-arm acceleration {acc:.1} deg/s², {over:.4} s above 7.81 A"
    );
    assert!((3.85..=4.5).contains(&travel), "travel {travel} s");
    assert!(acc > 60.0, "peak acceleration {acc} deg/s²");
    assert!(over < 0.05, "{over} s above the limiter band");
}

#[test]
fn lab_test_3_slew_pulse() {
    // Section 7.5: a 0 -> 100 % slew pulse from 0 s to 2.1 s. After the 0.99 s hold the
    // base runs up to the drive's free speed, 158 rpm/V · 36 V through BGR = 186 and the
    // 13/74 pinion and ring: 5688 / (186 · 74/13) rpm = 32.2 deg/s; after the pulse it
    // stops (the self-braking ring friction and the speed controller at set-point 0).
    let s = Scenario::built_in("lab-test-3").unwrap();
    let result = run(&s, &s.model(None, &[]).unwrap()).unwrap();
    let free = 158.0 * 36.0 / (186.0 * 74.0 / 13.0) * 6.0;
    let peak = result.samples.iter().map(|x| x.observation.q_dot[0].to_degrees().abs()).fold(0.0, f64::max);
    let last = result.samples.last().unwrap().observation;
    eprintln!(
        "lab test 3: peak slew rate {peak:.2} deg/s (free speed {free:.2}), final theta1 {:.1} deg",
        last.q[0].to_degrees()
    );
    assert!(peak <= free * 1.001 && peak > 0.95 * free, "peak slew rate {peak} deg/s");
    assert!(last.q_dot[0].abs().to_degrees() < 0.01, "the base is still turning at 5 s");
    // It turned for about 2.1 - 0.99 s at close to the free speed.
    let turned = last.q[0].to_degrees();
    assert!((0.8 * free * 1.11..=free * 1.2).contains(&turned), "turned {turned} deg");
    let over = result
        .samples
        .windows(2)
        .filter(|w| w[1].observation.currents[2].abs() > 7.1 * 1.1)
        .map(|w| w[1].t - w[0].t)
        .sum::<f64>();
    assert!(over < 0.05, "{over} s above the limiter band");
}
