//! The load the crane puts on its base (the FMU's `craneForce` and `craneMoment`)
//! against an independent oracle: the rate of the crane's momentum by central
//! differences in time of the reference model's momentum (tests/common, finite-difference
//! Jacobians of nalgebra frames), and the weight of crane and load at rest.

mod common;

use nalgebra::{SVector, Vector3};

use knuckle::scenario::run::run;
use knuckle::scenario::Scenario;
use knuckle::sim::base::base_load;
use knuckle::sim::{CraneModel, MotorCommand, Simulation};

/// The reference's linear and angular momentum rate at (q, q̇, q̈): fourth-order central
/// differences of the momentum along the quadratic q(t) = q + t q̇ + t²/2 q̈.
fn momentum_rate(p: &common::Crane, q: Vector3<f64>, qd: Vector3<f64>, qdd: Vector3<f64>) -> SVector<f64, 6> {
    let h = 1e-3;
    let at = |t: f64| {
        let x = q + qd * t + qdd * (t * t / 2.0);
        common::momentum_matrix(p, &x.into()) * (qd + qdd * t)
    };
    (at(-2.0 * h) - at(2.0 * h) + (at(h) - at(-h)) * 8.0) / (12.0 * h)
}

fn weight_and_moment(p: &common::Crane, q: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let g = Vector3::new(0.0, 0.0, -p.g);
    let (bodies, points) = common::masses(p, &q.into());
    let total: f64 = bodies.iter().chain(&points).map(|(m, _)| m).sum();
    let moment: Vector3<f64> = bodies.iter().chain(&points).map(|(m, r)| r * *m).sum();
    (total * g, moment.cross(&g))
}

#[test]
fn crane_force_and_moment_are_weight_minus_the_momentum_rate_along_lab_test_1() {
    let s = Scenario::built_in("lab-test-1").unwrap();
    let model = s.model(None, &[]).unwrap();
    let p = common::Params(model.mechanics_parameters().to_vec()).crane();
    let result = run(&s, &model).unwrap();
    let mut checked = 0;
    let mut largest: f64 = 0.0;
    for sample in result.samples.iter().step_by(7) {
        let o = &sample.observation;
        let load = base_load(&model, o, Vector3::zeros()).unwrap();
        let rate = momentum_rate(&p, o.q, o.q_dot, o.q_ddot);
        let (weight, weight_moment) = weight_and_moment(&p, o.q);
        let (lin, ang) = (rate.fixed_rows::<3>(0).into_owned(), rate.fixed_rows::<3>(3).into_owned());
        if lin.norm() < 1.0 {
            continue;
        }
        largest = largest.max(lin.norm());
        let dynamic = weight - load.force;
        assert!(
            (dynamic - lin).norm() <= 1e-6 * lin.norm(),
            "t = {}: force's momentum rate {dynamic:?} vs the reference's {lin:?}",
            sample.t
        );
        let dynamic = weight_moment - load.moment;
        assert!(
            (dynamic - ang).norm() <= 1e-6 * ang.norm(),
            "t = {}: moment's momentum rate {dynamic:?} vs the reference's {ang:?}",
            sample.t
        );
        checked += 1;
    }
    assert!(checked > 20, "only {checked} samples with a momentum rate above 1 N");
    assert!(largest > 10.0, "the run accelerates the arms: largest momentum rate {largest} N");
}

#[test]
fn at_rest_the_crane_force_is_the_weight_of_crane_and_load() {
    let model = CraneModel::thesis("short", 16.0).unwrap();
    let p = common::Params(model.mechanics_parameters().to_vec()).crane();
    let q0 = Vector3::new(0.3, 45f64.to_radians(), -60f64.to_radians());
    let mut sim = Simulation::new(model.clone(), [0.0; 3].map(MotorCommand::constant), q0);
    sim.advance_to(1.0).unwrap();
    let o = sim.observe().unwrap();
    // Held by its motors the crane creeps (the screws' tanh friction holds only in
    // motion, about 0.3 mm/s at the tip): the weight to 1e-4, the rest is the momentum
    // rate the test above checks (here 2e-5 of the weight).
    let load = base_load(&model, &o, Vector3::zeros()).unwrap();
    let (weight, moment) = weight_and_moment(&p, o.q);
    let total: f64 = p.m.iter().sum::<f64>() + p.point_masses.iter().sum::<f64>();
    assert!((weight.z + total * p.g).abs() < 1e-9, "the reference's weight");
    assert!((load.force - weight).norm() <= 1e-4 * weight.norm(), "{:?} vs the weight {weight:?}", load.force);
    assert!((load.moment - moment).norm() <= 1e-4 * moment.norm(), "{:?} vs the weight's {moment:?}", load.moment);
    // Exactly at rest (q̇ = q̈ = 0), exactly the weight.
    let still = knuckle::sim::Observation { q_dot: Vector3::zeros(), q_ddot: Vector3::zeros(), ..o };
    let rest = base_load(&model, &still, Vector3::zeros()).unwrap();
    assert!((rest.force - weight).norm() <= 1e-12 * weight.norm(), "{:?} vs {weight:?}", rest.force);
    assert!((rest.moment - moment).norm() <= 1e-12 * moment.norm(), "{:?} vs {moment:?}", rest.moment);
    // An external force at the tip reaches the base whole, with its moment.
    let f = Vector3::new(10.0, -20.0, -30.0);
    let pushed = base_load(&model, &o, f).unwrap();
    assert!((pushed.force - load.force - f).norm() < 1e-9);
    assert!((pushed.moment - load.moment - o.tip.cross(&f)).norm() < 1e-9);
}
