//! The assembled simulator's right-hand side against its physics: the power at the
//! mechanical ports (links, slew, a force at the tip) equals the rate of the crane's energy, a self-locking screw holds
//! the unpowered arm, and the start of the lab test 1 step keeps the motor current at
//! the limiter's 7.1 A.

use nalgebra::Vector3;

use knuckle::kinematics::KinematicModel;
use knuckle::sim::integrator::Rk4;
use knuckle::sim::{Crane, CraneModel, CraneState, Motor, MotorCommand, StateVector};
use knuckle::specs::knuckle_boom;

fn hamiltonian(model: &CraneModel, x: &StateVector) -> f64 {
    let (q, p) = (x.q(), x.p());
    let k = knuckle_boom::parametric::Parametric { values: model.parameters.clone().try_into().unwrap() }
        .kinematics(&q)
        .unwrap();
    0.5 * p.dot(&k.mass_matrix.cholesky().unwrap().solve(&p)) + k.potential_energy
}

#[test]
fn port_power_is_the_rate_of_the_crane_energy() {
    let model = CraneModel::thesis("long", 16.0).unwrap();
    let mut crane = Crane::new(&model, [0.4, -0.3, 0.2].map(MotorCommand::constant));
    // A force at the tip's port, as the wire will apply.
    crane.tip_force = nalgebra::Vector3::new(30.0, -20.0, -150.0);
    let q = Vector3::new(0.2, 60f64.to_radians(), -50f64.to_radians());
    let mut x = model.initial_state(q);
    // Some momentum and motor currents, mid-motion.
    let k = knuckle_boom::parametric::Parametric { values: model.parameters.clone().try_into().unwrap() }
        .kinematics(&q)
        .unwrap();
    let p = k.mass_matrix * Vector3::new(0.05, 0.01, -0.02);
    x.set_p(&p);
    x.set_motor_current(Motor::Lower, 4.0);
    x.set_motor_current(Motor::Upper, -2.0);
    x.set_motor_current(Motor::Slew, 3.0);
    let (obs, dx) = crane.observe(1.5, &x).unwrap();
    let port_power = obs.link_forces[0] * obs.link_rates[0]
        + obs.link_forces[1] * obs.link_rates[1]
        + obs.slew_torque * obs.q_dot[0]
        + crane.tip_force.dot(&obs.tip_velocity);
    // dH/dt along the mechanical part of the flow, by central differences.
    let h = 1e-7;
    let mut step = StateVector::zeros();
    step.set_q(&dx.q());
    step.set_p(&dx.p());
    let rate = (hamiltonian(&model, &(x + h * step)) - hamiltonian(&model, &(x - h * step))) / (2.0 * h);
    assert!(
        (rate - port_power).abs() <= 1e-5 * port_power.abs().max(1.0),
        "dH/dt {rate} W vs port power {port_power} W"
    );
    // The port forces are the drives' and the thread forces are consistent with them.
    for j in 0..2 {
        let drive = if j == 0 { &model.lower } else { &model.upper };
        let want = drive.port_force(x.motor_current(Motor::ALL[j]), obs.link_rates[j], obs.thread_forces[j]);
        assert!((obs.link_forces[j] - want).abs() <= 1e-9 * want.abs().max(1.0));
    }
}

#[test]
fn the_self_locking_screws_hold_the_unpowered_arms() {
    // Before the controllers' 0.99 s hold ends, the motors get 0 V: the arms may only creep.
    let model = CraneModel::thesis("short", 16.0).unwrap();
    let mut crane = Crane::new(&model, [0.0; 3].map(MotorCommand::constant));
    let x0 = model.initial_state(Vector3::new(0.0, 45f64.to_radians(), -45f64.to_radians()));
    let x = Rk4 { step: 2e-6 }.integrate_dyn(&mut crane, 0.0, x0.as_slice(), 0.02, |_, _| {}).unwrap();
    let x = StateVector::from_column_slice(&x);
    let (obs, _) = crane.observe(0.02, &x).unwrap();
    assert!(obs.link_rates[0].abs() < 1e-4 && obs.link_rates[1].abs() < 1e-4, "rates {:?} m/s", obs.link_rates);
    let (q, q0) = (x.q(), x0.q());
    assert!((q[1] - q0[1]).abs() < 1e-5 && (q[2] - q0[2]).abs() < 1e-5, "the arms moved: {x:?}");
    // Held by friction, not by the motors: the thread carries the load's weight.
    assert!(obs.thread_forces[0] > 500.0, "lower thread force {} N", obs.thread_forces[0]);
    assert!(obs.currents.iter().all(|i| i.abs() < 0.5), "currents {:?}", obs.currents);
}

#[test]
fn lab_test_1_starts_at_the_current_limit() {
    // Section 7.3: short arm, 16 kg, θ = (0, 30.2°, −90.5°), full power on the lower actuator.
    let model = CraneModel::thesis("short", 16.0).unwrap();
    let mut crane = Crane::new(&model, [1.0, 0.0, 0.0].map(MotorCommand::constant));
    let x0 = model.initial_state(Vector3::new(0.0, 30.2f64.to_radians(), -90.5f64.to_radians()));
    // Until the hold ends at 0.99 s the motors are off and the screws hold the arm (see
    // the test above), so the run starts at rest at 0.98 s, with a step inside the
    // current limiter's time constant (L / (K · dCL/di) ≈ 0.4 µs · 2.8 for RK4).
    let mut peak: f64 = 0.0;
    let mut last_rate = 0.0;
    let x = Rk4 { step: 5e-7 }
        .integrate_dyn(&mut crane, 0.98, x0.as_slice(), 1.03, |_, x| {
            peak = peak.max(x.motor_current(Motor::Lower).abs());
            last_rate = x.motor_current(Motor::Lower);
        })
        .unwrap();
    let x = StateVector::from_column_slice(&x);
    let (obs, _) = crane.observe(1.03, &x).unwrap();
    assert!(peak <= 7.1 * 1.1, "peak current {peak} A");
    assert!(obs.currents[0] > 6.0, "the lower motor should accelerate at the limit: {} A", obs.currents[0]);
    assert!(obs.link_rates[0] > 0.0 && obs.voltages[0] > 0.0, "{obs:?} {last_rate}");
}

#[test]
fn tip_acceleration_is_the_rate_of_the_tip_velocity_along_the_flow() {
    let model = CraneModel::thesis("long", 16.0).unwrap();
    let mut crane = Crane::new(&model, [0.4, -0.3, 0.2].map(MotorCommand::constant));
    let q = Vector3::new(0.2, 60f64.to_radians(), -50f64.to_radians());
    let mut x = model.initial_state(q);
    let k = knuckle_boom::parametric::Parametric { values: model.parameters.clone().try_into().unwrap() }
        .kinematics(&q)
        .unwrap();
    x.set_p(&(k.mass_matrix * Vector3::new(0.3, 0.1, -0.2)));
    x.set_motor_current(Motor::Lower, 4.0);
    x.set_motor_current(Motor::Upper, -2.0);
    x.set_motor_current(Motor::Slew, 3.0);
    let (_, a) = crane.observe_with_tip_acceleration(1.5, x.as_slice()).unwrap();
    // d/dt of the observed tip velocity along ẋ, by central differences of the state.
    let (_, dx) = crane.observe(1.5, &x).unwrap();
    let h = 1e-6;
    let v = |crane: &mut Crane, x: &StateVector| crane.observe(1.5, x).unwrap().0.tip_velocity;
    let want = (v(&mut crane, &(x + h * dx)) - v(&mut crane, &(x - h * dx))) / (2.0 * h);
    assert!((a - want).norm() <= 1e-5 * want.norm(), "{a:?} vs {want:?}");
}
