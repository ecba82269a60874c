//! Per-step cost of the mechanics (kinematics, Cholesky, port efforts) and of the whole
//! simulator (with thread forces, drives and controllers): one right-hand side and one
//! RK4 step, for the loaded short crane and for the crane with its load on the wire;
//! every built-in scenario end to end, those with the wire also at looser tolerances.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::{SVector, Vector6};

use knuckle::kinematics::KinematicModel;
use knuckle::mechanics::{self, Efforts};
use knuckle::sim::integrator::{DynSystem, Rk4, Rk4Workspace, System};
use knuckle::sim::{CraneState, Motor};
use knuckle::specs::knuckle_boom;

struct Crane {
    model: knuckle_boom::parametric::Parametric,
    k: knuckle_boom::Output,
    efforts: Efforts<3, 2>,
}

impl System<6> for Crane {
    type Error = knuckle::kinematics::KinematicsError;
    fn derivative(&mut self, _t: f64, x: &Vector6<f64>) -> Result<Vector6<f64>, Self::Error> {
        let q = x.fixed_rows::<3>(0).into_owned();
        let p = x.fixed_rows::<3>(3).into_owned();
        self.model.evaluate(&q, &mut self.k)?;
        let f = mechanics::flows(&self.k, &p, &self.efforts, 4, &q).expect("B positive definite");
        Ok(Vector6::from_iterator(f.q_dot.iter().chain(f.p_dot.iter()).copied()))
    }
}

/// The generated mechanics alone, on the short configuration with 16 kg.
fn mechanics_group(c: &mut Criterion) {
    let info = knuckle_boom::SPEC.configuration("short").unwrap();
    let mut values: [f64; knuckle_boom::NPARAM] = info.values.try_into().unwrap();
    values[knuckle_boom::SPEC.parameter_index("m0").unwrap()] = 16.0;
    let efforts = Efforts {
        link_forces: SVector::from([900.0, 300.0]),
        coordinate_torques: SVector::from([5.0, 0.0, 0.0]),
        ..Efforts::default()
    };
    let mut crane = Crane { model: knuckle_boom::parametric::Parametric { values }, k: Default::default(), efforts };
    let x = Vector6::new(0.1, 0.9, -1.0, 0.3, -0.2, 0.1);
    let mut group = c.benchmark_group("mechanics");
    group.bench_function("right_hand_side_short_loaded", |b| {
        b.iter(|| black_box(crane.derivative(0.0, black_box(&x)).unwrap()))
    });
    group.bench_function("rk4_step_short_loaded", |b| {
        b.iter(|| black_box(Rk4::step(&mut crane, 0.0, black_box(&x), 1e-3).unwrap()))
    });
    group.finish();
}

/// The whole simulator: kinematics, thread forces, drives and controllers.
fn simulator_group(c: &mut Criterion) {
    let model = knuckle::sim::crane::CraneModel::thesis("short", 16.0).unwrap();
    let mut sim = knuckle::sim::Crane::new(&model, [1.0, 0.0, 0.0].map(knuckle::sim::MotorCommand::constant));
    let mut state = model.initial_state(nalgebra::Vector3::new(0.0, 0.8, -1.2));
    state.set_p(&nalgebra::Vector3::new(5.0, 0.0, 0.0));
    state.set_motor_current(Motor::Lower, 6.0);
    let mut group = c.benchmark_group("simulator");
    // A pool of poses, so that the workspace never holds the kinematics of the pose asked
    // for (the simulator skips re-evaluating an unchanged pose).
    let pool: Vec<_> = (0..64)
        .map(|i| {
            let mut x = state;
            x.set_q(&(x.q() + nalgebra::Vector3::new(0.0, 1e-3, -1e-3) * i as f64));
            x
        })
        .collect();
    let mut next = 0;
    let mut dx = [0.0; knuckle::sim::STATE_DIM];
    // Before its first segment the crane has not decided its screws' stick modes: each
    // right-hand side decides them, holding every slow thread hypothetically (up to
    // five thread-force solves). `begin_segment` and the event functions evaluate this
    // path, once per segment and per located event.
    let mut undecided = sim.clone();
    group.bench_function("right_hand_side_lab_test_1_modes_undecided", |b| {
        b.iter(|| {
            next = (next + 1) % pool.len();
            DynSystem::derivative(&mut undecided, 1.5, black_box(pool[next].as_slice()), &mut dx).unwrap();
            black_box(&dx);
        })
    });
    // Every right-hand side the solver asks for is inside a segment, with the modes
    // decided (here the lower thread sliding, the upper one stuck: one solve with one
    // held row).
    knuckle::sim::integrator::DynHybrid::begin_segment(&mut sim, 1.5, state.as_slice()).unwrap();
    assert_eq!(sim.discrete_state().threads_stuck, Some([false, true]), "the modes this benchmark names");
    group.bench_function("right_hand_side_lab_test_1", |b| {
        b.iter(|| {
            next = (next + 1) % pool.len();
            DynSystem::derivative(&mut sim, 1.5, black_box(pool[next].as_slice()), &mut dx).unwrap();
            black_box(&dx);
        })
    });
    let mut work = Rk4Workspace::new(knuckle::sim::STATE_DIM);
    group.bench_function("rk4_step_lab_test_1", |b| {
        b.iter(|| {
            Rk4::step_into(&mut sim, 1.5, black_box(state.as_slice()), 5e-7, &mut dx, &mut work).unwrap();
            black_box(&dx);
        })
    });
    group.finish();
}

/// The crane with its load on 5 wire elements (the hoist's tail of 38 states on the
/// crane's 21): one right-hand side at the hanging equilibrium of load-follow-wave.
fn hoist_group(c: &mut Criterion) {
    let scenario = knuckle::scenario::Scenario::built_in("load-follow-wave").unwrap();
    let model = scenario.model(None, &[]).unwrap();
    let sim = scenario.simulation(&model).unwrap();
    let x = sim.state().to_vec();
    let mut hoisted = sim.crane().clone();
    let mut dx = vec![0.0; x.len()];
    let mut group = c.benchmark_group("hoist");
    group.bench_function("right_hand_side_crane_and_5_wire_elements", |b| {
        b.iter(|| {
            DynSystem::derivative(&mut hoisted, 1.5, black_box(&x), &mut dx).unwrap();
            black_box(&dx);
        })
    });
    // One step of the 1 µs RK4 the tests take as their reference on the wire (four
    // right-hand sides).
    let mut work = Rk4Workspace::new(x.len());
    group.bench_function("rk4_step_crane_and_5_wire_elements", |b| {
        b.iter(|| {
            Rk4::step_into(&mut hoisted, 1.5, black_box(&x), 1e-6, &mut dx, &mut work).unwrap();
            black_box(&dx);
        })
    });
    let hoist = model.hoist.unwrap();
    let wire = hoist.wire;
    let tail = hoist.wire_state(&x[knuckle::sim::STATE_DIM..]);
    let inputs = knuckle::mechanics::wire::WireInputs {
        tip: wire.position(tail, 0) + nalgebra::Vector3::new(0.0, 0.0, 0.2),
        tip_velocity: nalgebra::Vector3::zeros(),
        paid_out: 1.0,
        payout_rate: 0.0,
        load: 16.0,
        gravity: 9.81,
    };
    let mut rates = vec![0.0; wire.state_len()];
    group.bench_function("wire_5_elements", |b| {
        b.iter(|| black_box(wire.evaluate(&inputs, black_box(tail), &mut rates)))
    });
    group.finish();
}

/// The crane on the floating lab barge (the crane's 21 states and the platform's 12): one
/// right-hand side, the nine-coordinate kinematics (parametric), the platform's forces
/// and the Schur complement, released 3 deg heeled (barge-roll-decay's start), and the
/// same in a JONSWAP sea of 200 components (the excitation evaluated afresh each time).
fn sea_group(c: &mut Criterion) {
    let mut group = c.benchmark_group("sea");
    for (name, seconds) in [("barge-roll-decay", 1.5), ("barge-jonswap-lift", 1.5)] {
        let scenario = knuckle::scenario::Scenario::built_in(name).unwrap();
        let model = scenario.model(None, &[]).unwrap();
        let sim = scenario.simulation(&model).unwrap();
        let x = sim.state().to_vec();
        let mut crane = sim.crane().clone();
        let mut dx = vec![0.0; x.len()];
        let mut t = seconds;
        group.bench_function(format!("right_hand_side_{}", name.replace('-', "_")), |b| {
            b.iter(|| {
                // A new time each call: no cached excitation.
                t += 1e-9;
                DynSystem::derivative(&mut crane, t, black_box(&x), &mut dx).unwrap();
                black_box(&dx);
            })
        });
    }
    group.finish();
}

/// Every built-in scenario end to end on the adaptive solver, as `knuckle simulate`
/// runs it (integration and the observations of every recorded state).
fn scenario_group(c: &mut Criterion) {
    let mut group = c.benchmark_group("scenario");
    group.sample_size(10);
    for (name, _) in knuckle::scenario::Scenario::list() {
        let scenario = knuckle::scenario::Scenario::built_in(&name).unwrap();
        let model = scenario.model(None, &[]).unwrap();
        group.bench_function(name.as_str(), |b| {
            b.iter(|| black_box(knuckle::scenario::run::run(&scenario, &model).unwrap()))
        });
    }
    group.finish();
}

/// The scenarios with the wire at looser tolerances (`--rtol 1e-6 --atol 1e-5`,
/// `--rtol 1e-5 --atol 1e-4`), the trade users can make for speed.
fn scenario_loose_group(c: &mut Criterion) {
    let mut group = c.benchmark_group("scenario_loose");
    group.sample_size(10);
    for (name, _) in knuckle::scenario::Scenario::list() {
        let scenario = knuckle::scenario::Scenario::built_in(&name).unwrap();
        if scenario.hoist.is_none() {
            continue;
        }
        let model = scenario.model(None, &[]).unwrap();
        for (rtol, atol) in [(1e-6, 1e-5), (1e-5, 1e-4)] {
            let mut loose = scenario.clone();
            loose.solver.relative_tolerance = Some(rtol);
            loose.solver.absolute_tolerance = Some(atol);
            group.bench_function(format!("{name}_rtol_{rtol:e}"), |b| {
                b.iter(|| black_box(knuckle::scenario::run::run(&loose, &model).unwrap()))
            });
        }
    }
    group.finish();
}

/// Lab test 1 advanced in 1 ms chunks, as an FMU at a 1 ms communication step would
/// drive it, until its stop switch trips.
fn simulation_group(c: &mut Criterion) {
    let mut group = c.benchmark_group("simulation");
    group.sample_size(10);
    let scenario = knuckle::scenario::Scenario::built_in("lab-test-1").unwrap();
    let model = scenario.model(None, &[]).unwrap();
    let commands = scenario.commands(&model).unwrap();
    group.bench_function("lab-test-1_in_1ms_chunks", |b| {
        b.iter(|| {
            let q0 = nalgebra::Vector3::from(scenario.initial_pose);
            let mut sim = knuckle::sim::Simulation::new(model.clone(), commands.clone(), q0);
            let mut k = 1;
            while sim
                .advance_observed(k as f64 * 1e-3, |crane, _, _| {
                    !crane.discrete_state().modes.is_some_and(|m| m[0].at_upper_stop)
                })
                .unwrap()
            {
                k += 1;
            }
            black_box(sim.time())
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    mechanics_group,
    simulator_group,
    hoist_group,
    sea_group,
    scenario_group,
    scenario_loose_group,
    simulation_group
);
criterion_main!(benches);
