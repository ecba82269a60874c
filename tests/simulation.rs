//! The steppable simulation: a lab test advanced in 1 ms chunks against the one-call
//! run, saved and restored states that repeat bit for bit, inputs changed between
//! calls, and run failures as typed kinds.

use nalgebra::Vector3;

use knuckle::scenario::run::run;
use knuckle::scenario::Scenario;
use knuckle::sim::crane::SimulationError;
use knuckle::sim::integrator::IntegrationError;
use knuckle::sim::solver::SolverError;
use knuckle::sim::{Crane, CraneModel, CraneState, Motor, MotorCommand, Simulation};
use knuckle::spec::Configuration;
use knuckle::specs::knuckle_boom::param;

fn lab_test_1() -> (Scenario, Simulation) {
    let s = Scenario::built_in("lab-test-1").unwrap();
    let model = s.model(None, &[]).unwrap();
    let commands = s.commands(&model).unwrap();
    let sim = Simulation::new(model, commands, Vector3::from(s.initial_pose));
    (s, sim)
}

#[test]
fn lab_test_1_in_1_ms_chunks_equals_the_one_call_run() {
    let (s, mut sim) = lab_test_1();
    let whole = run(&s, &s.model(None, &[]).unwrap()).unwrap();
    let samples = &whole.samples;
    let stop_time = samples.last().unwrap().t;
    let mut max_diff: f64 = 0.0;
    let mut chunks = 0;
    let mut stopped = false;
    while !stopped {
        let t = (chunks + 1) as f64 * 1e-3;
        stopped = !sim
            .advance_observed(t, |crane: &mut Crane, _, _| {
                !crane.discrete_state().modes.is_some_and(|m| m[0].at_upper_stop)
            })
            .unwrap();
        chunks += 1;
        // The one-call run's angles, linearly interpolated at the chunk's end.
        let t = sim.time();
        let i = samples.partition_point(|x| x.t < t).clamp(1, samples.len() - 1);
        let (a, b) = (&samples[i - 1], &samples[i]);
        if t > b.t {
            break;
        }
        let w = if b.t > a.t { (t - a.t) / (b.t - a.t) } else { 0.0 };
        let q = sim.state().q();
        for k in 0..3 {
            let one_call = a.observation.q[k] * (1.0 - w) + b.observation.q[k] * w;
            max_diff = max_diff.max((q[k] - one_call).abs());
        }
    }
    eprintln!(
        "chunked: {chunks} chunks, stop at {:.6} s (one call {stop_time:.6} s), max |dtheta| {:.2e} deg",
        sim.time(),
        max_diff.to_degrees()
    );
    assert!(stopped, "the chunked run reached the upper stop");
    assert!(max_diff.to_degrees() < 0.01, "max |dtheta| = {} deg", max_diff.to_degrees());
    assert!((sim.time() - stop_time).abs() < 1e-3, "stop at {} s vs {stop_time} s", sim.time());
}

/// `advance_beyond` (the FMU's stepping: the solver steps past each communication point
/// and interpolates) against `advance_to` (landing on every point), on lab test 1 in
/// 1 ms chunks through the start-up hold (a breakpoint) and the stop switch's trip (an
/// event), and on the load swinging on the wire: the same states to the solver's
/// tolerance, the same discrete modes at every point, and an input change taking effect
/// from the point it is made.
#[test]
fn advancing_beyond_the_points_agrees_with_landing_on_them() {
    let (_, mut landing) = lab_test_1();
    let (_, mut beyond) = lab_test_1();
    let mut max_diff: f64 = 0.0;
    let mut tripped = None;
    for k in 1..=8000 {
        let t = k as f64 * 1e-3;
        if k == 3000 {
            // The upper actuator starts too, from this point on.
            for sim in [&mut landing, &mut beyond] {
                sim.set_command(Motor::Upper, MotorCommand::constant(0.5)).unwrap();
            }
        }
        landing.advance_to(t).unwrap();
        beyond.advance_beyond(t).unwrap();
        assert_eq!(beyond.time(), t);
        // The joint angles: the other states include stiff ones (currents, the current
        // limiter's, the momenta when a stop cuts a motor) whose transients the two step
        // sequences resolve differently.
        let (a, b) = (landing.state().q(), beyond.state().q());
        max_diff = max_diff.max((a - b).abs().max());
        let modes = |s: &Simulation| s.crane().discrete_state().modes;
        assert_eq!(modes(&landing), modes(&beyond), "stop modes at t = {t} s");
        if tripped.is_none() && modes(&beyond).is_some_and(|m| m[0].at_upper_stop) {
            tripped = Some(t);
        }
    }
    eprintln!("beyond vs landing: max |dtheta| {max_diff:.2e} rad, steps {} vs {}", beyond.steps(), landing.steps());
    // Two runs of a relative tolerance of 1e-6 with different steps, over 8 s of travel:
    // the difference is θ2's, growing while both arms travel at constant speed, when the
    // run that steps past the points takes steps of up to 0.1 s (twelve times fewer
    // than landing on each); 2.3e-5 rad measured (8e-6 before the threads had their
    // stick mode, with more steps); bound 5e-5 rad (0.003°, a third of the FMU's
    // acceptance).
    assert!(max_diff < 5e-5, "max |dtheta| {max_diff:e} rad");
    assert!(tripped.is_some_and(|t| t > 5.0), "the stop tripped in both at the same point: {tripped:?}");
    assert!(beyond.steps() < landing.steps(), "stepping past the points takes fewer steps");

    // The load swinging on 1 m of wire (the winch held, the brake holding).
    let mut model = CraneModel::thesis("short", 16.0).unwrap().with_wire().unwrap();
    model.set("sigma", 10.0).unwrap();
    let q0 = Vector3::new(0.0, 45f64.to_radians(), -60f64.to_radians());
    let start =
        knuckle::sim::hoist::HoistStart { wire_length: 1.0, wire_on_reel: 150.0, offset: Vector3::new(0.05, 0.0, 0.0) };
    let make = || {
        Simulation::hoisted(
            model.clone(),
            [0.0; 3].map(MotorCommand::constant),
            knuckle::sim::hoist::HoistCommand::hold(),
            q0,
            &start,
        )
        .unwrap()
    };
    let (mut landing, mut beyond) = (make(), make());
    let mut max_diff: f64 = 0.0;
    for k in 1..=1000 {
        let t = k as f64 * 1e-3;
        landing.advance_to(t).unwrap();
        beyond.advance_beyond(t).unwrap();
        // The load's position [m] and the angles [rad].
        let load = |s: &mut Simulation| s.observe().unwrap().hoist.unwrap().load_position;
        let (a, b) = (load(&mut landing), load(&mut beyond));
        max_diff = max_diff.max((a - b).abs().max()).max((landing.state().q() - beyond.state().q()).abs().max());
    }
    eprintln!("wire: max |d| {max_diff:.2e}");
    // The two take different steps, so they differ by the integration error: 4.3e-6
    // measured with the wire runs' tolerances (1e-6 on the positions, 1e-5 on the
    // rates), below 1e-6 (this test's bound then) with 1e-6 on every state; bound 1e-5
    // (m, rad).
    assert!(max_diff < 1e-5, "wire: max difference {max_diff:e}");
}

#[test]
fn a_restored_simulation_repeats_bit_for_bit() {
    let (_, mut sim) = lab_test_1();
    for k in 1..=2000 {
        sim.advance_to(k as f64 * 1e-3).unwrap();
    }
    let snapshot = sim.save().unwrap();
    assert_eq!(snapshot.t, 2.0);
    let mut first = Vec::new();
    for k in 2001..=3500 {
        sim.advance_to(k as f64 * 1e-3).unwrap();
        first.push(sim.state().to_vec());
    }
    let end = (sim.time(), sim.state().to_vec(), sim.crane().discrete_state());
    // Back to 2 s, the same chunks again: identical to the last bit.
    sim.restore(&snapshot);
    assert_eq!((sim.time(), sim.state()), (snapshot.t, snapshot.x.as_slice()));
    for (i, k) in (2001..=3500).enumerate() {
        sim.advance_to(k as f64 * 1e-3).unwrap();
        assert_eq!(sim.state(), first[i].as_slice(), "at chunk {k}");
    }
    assert_eq!((sim.time(), sim.state().to_vec(), sim.crane().discrete_state()), end);
    // A second simulation restored from the snapshot does the same.
    let (_, mut other) = lab_test_1();
    other.restore(&snapshot);
    other.advance_to(3.5).unwrap();
    let (_, mut reference) = lab_test_1();
    reference.restore(&snapshot);
    for k in 2001..=3500 {
        reference.advance_to(k as f64 * 1e-3).unwrap();
    }
    assert_eq!(reference.state(), end.1.as_slice());
    // One long advance differs from chunks only at the solver's tolerance.
    assert!((other.state().q() - end.1.q()).amax() < 1e-5);
}

#[test]
fn inputs_change_between_calls_and_hold_within_one() {
    let (_, mut sim) = lab_test_1();
    sim.advance_to(3.0).unwrap();
    let moving = sim.observe().unwrap().link_rates[0];
    assert!(moving > 0.03, "the lower actuator runs at full speed: {moving} m/s");
    // Set-point 0 from 3 s: the speed controller stops the motor.
    sim.set_command(Motor::Lower, MotorCommand::constant(0.0)).unwrap();
    sim.advance_to(3.5).unwrap();
    let o = sim.observe().unwrap();
    assert_eq!(o.set_points[0], 0.0);
    assert!(o.link_rates[0].abs() < 1e-3, "stopped: {} m/s", o.link_rates[0]);
    // Full speed down from 3.5 s.
    sim.set_command(Motor::Lower, MotorCommand::constant(-1.0)).unwrap();
    sim.advance_to(4.5).unwrap();
    assert!(sim.observe().unwrap().link_rates[0] < -0.03);
    // A force on the tip's port: 500 N down pulls on the held arm's thread.
    let held = sim.observe().unwrap().thread_forces[0];
    sim.set_tip_force(Vector3::new(0.0, 0.0, -500.0)).unwrap();
    sim.advance_to(4.6).unwrap();
    assert!(sim.observe().unwrap().thread_forces[0] > held + 100.0);
}

#[test]
fn a_failing_run_is_a_typed_error_with_its_time() {
    // A negative arm mass (not validated: built from the parameters directly) makes B
    // indefinite at the start pose.
    let c = Configuration::from_name("short").unwrap();
    let mut values = c.info().values.to_vec();
    values[param::m2] = -5000.0;
    let model = CraneModel::from_parameters(c, values, knuckle::sim::parameters::DriveValues::defaults());
    let mut sim = Simulation::new(model, [0.0; 3].map(MotorCommand::constant), Vector3::new(0.0, 0.8, -1.2));
    match sim.advance_to(1.0) {
        Err(SolverError::Integration(IntegrationError::System { t, source: SimulationError::MassMatrix(q) })) => {
            assert_eq!(t, 0.0);
            assert_eq!(q, vec![0.0, 0.8, -1.2]);
        }
        other => panic!("expected a mass-matrix failure, got {:?}", other.err()),
    }
}

#[test]
fn tolerances_changed_mid_run_apply_from_then_on() {
    use knuckle::sim::simulation::TOLERANCES;
    use knuckle::sim::solver::{Method, Tolerances};
    let (_, mut reference) = lab_test_1();
    let (_, mut sim) = lab_test_1();
    assert_eq!(sim.tolerances(), TOLERANCES);
    reference.advance_to(4.0).unwrap();
    sim.advance_to(2.0).unwrap();
    let before = sim.statistics();
    // From 2 s on: ESDIRK34 at a 100 times tighter tolerance.
    let tight = Tolerances { relative: 1e-8, absolute: 1e-8, absolute_rates: None, method: Method::Esdirk34 };
    sim.set_tolerances(tight).unwrap();
    assert_eq!((sim.tolerances(), sim.method(), sim.time()), (tight, Method::Esdirk34, 2.0));
    sim.advance_to(4.0).unwrap();
    let after = sim.statistics();
    // A new segment began at 2 s, on the other method: BDF solves one implicit system
    // a step (about two Newton iterations), ESDIRK34 three, one a stage.
    assert_eq!(after.segments, before.segments + 1, "{before:?} then {after:?}");
    let per_step = |iterations: u64, steps: u64| iterations as f64 / steps as f64;
    let bdf = per_step(before.newton_iterations, before.steps);
    let esdirk = per_step(after.newton_iterations - before.newton_iterations, after.steps - before.steps);
    assert!(bdf < 3.0 && esdirk >= 3.0, "Newton iterations a step: {bdf} before, {esdirk} after");
    // Both runs are solutions of the same problem: the angles agree within the looser
    // run's accuracy (lab test 1 against RK4: 0.008°).
    let (a, b) = (sim.state().q(), reference.state().q());
    for k in 0..3 {
        assert!((a[k] - b[k]).abs().to_degrees() < 0.01, "theta{}: {} vs {} rad", k + 1, a[k], b[k]);
    }
}

/// One streamed run of built-in `name` at `interval`: its solver instants and its rows
/// as (t, a state's worth of positions and velocities), and the solver's counts.
fn sampled_run(name: &str, interval: Option<f64>) -> (Vec<[f64; 4]>, Vec<[f64; 4]>, knuckle::scenario::run::RunStats) {
    use knuckle::scenario::run::{run_streamed, RunOptions};
    let s = Scenario::built_in(name).unwrap();
    let model = s.model(None, &[]).unwrap();
    let (mut steps, mut rows) = (Vec::new(), Vec::new());
    let options = RunOptions { output_interval: interval, ..RunOptions::default() };
    let stats = run_streamed(&s, &model, options, |x, recorded| {
        // The load's height and vertical speed on the wire, else the lower arm's angle
        // and rate: what moves in each run.
        let o = &x.observation;
        let (p, v) = match &o.hoist {
            Some(h) => (h.load_position.z, h.load_velocity.z),
            None => (o.q[1], o.q_dot[1]),
        };
        let sample = [x.t, p, v, o.q[0]];
        if recorded.is_step() {
            steps.push(sample);
        }
        if recorded.is_row() {
            rows.push(sample);
        }
        Ok(())
    })
    .unwrap();
    (steps, rows, stats)
}

/// Issue 29, item 4: rows at an output interval come from the solver's dense output, so
/// a run at any interval takes the same steps as without one, and its rows agree at the
/// times two intervals share; checked on a rigid run and one on the wire. The rows are
/// checked against an independent interpolation of the steps too: the cubic Hermite
/// through the neighbouring steps' positions and velocities.
#[test]
fn rows_at_an_output_interval_leave_the_solution_alone() {
    // Tolerances: the Hermite's own error over the steps (rad on the lower arm, m on the load).
    for (name, tolerance) in [("lab-test-1", 5e-7), ("pendulum-release", 2e-8)] {
        let (steps, all_rows, plain) = sampled_run(name, None);
        assert_eq!(steps, all_rows, "{name}: without an interval every step is a row");
        let (steps_10, rows_10, at_10) = sampled_run(name, Some(0.01));
        let (steps_20, rows_20, at_20) = sampled_run(name, Some(0.02));
        for (interval, at, s) in [("0.01", &at_10, &steps_10), ("0.02", &at_20, &steps_20)] {
            assert_eq!(at.solver, plain.solver, "{name} at {interval} s: the solver's counts are the plain run's");
            assert_eq!(*s, steps, "{name} at {interval} s: the same steps, bit for bit");
        }
        // Rows on the grid (and at the start and the stop switches' events).
        let duration = steps.last().unwrap()[0];
        let on_grid: Vec<_> = rows_10.iter().filter(|r| ((r[0] / 0.01).round() * 0.01 - r[0]).abs() < 1e-12).collect();
        assert!(on_grid.len() as f64 >= (duration / 0.01).floor(), "{name}: {} rows on the grid", on_grid.len());
        // The times both intervals share: the same state (to rounding).
        let mut shared = 0;
        for r in &rows_20 {
            let twin =
                rows_10.iter().find(|q| q[0] == r[0]).unwrap_or_else(|| panic!("{name}: no 0.01 s row at {}", r[0]));
            for k in 1..4 {
                assert!(
                    (twin[k] - r[k]).abs() <= 1e-12 * (1.0 + r[k].abs()),
                    "{name} at {} s: {twin:?} vs {r:?}",
                    r[0]
                );
            }
            shared += 1;
        }
        assert!(shared as f64 > duration / 0.02, "{name}: {shared} shared rows");
        // Against the cubic Hermite of the bracketing steps.
        let mut worst: f64 = 0.0;
        for r in &rows_10 {
            let i = steps.partition_point(|s| s[0] < r[0]).clamp(1, steps.len() - 1);
            let (a, b) = (steps[i - 1], steps[i]);
            let h = b[0] - a[0];
            if h <= 0.0 {
                continue;
            }
            let u = (r[0] - a[0]) / h;
            let (h00, h10, h01, h11) = (
                2.0 * u.powi(3) - 3.0 * u * u + 1.0,
                u.powi(3) - 2.0 * u * u + u,
                -2.0 * u.powi(3) + 3.0 * u * u,
                u.powi(3) - u * u,
            );
            let hermite = h00 * a[1] + h10 * h * a[2] + h01 * b[1] + h11 * h * b[2];
            worst = worst.max((hermite - r[1]).abs());
        }
        eprintln!(
            "{name}: {} steps, {} rows at 0.01 s, worst |row - Hermite of the steps| {worst:.2e}",
            steps.len(),
            rows_10.len()
        );
        assert!(worst < tolerance, "{name}: a row {worst:.2e} off the steps' Hermite interpolant");
    }
}
