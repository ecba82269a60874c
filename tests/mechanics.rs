//! The state-space mechanics against independent oracles: Hamilton's equations by
//! finite differences of H(q, p), energy conservation without drives; the convergence
//! order of the RK4 reference integrator and the adaptive solver on a closed form.

use nalgebra::{SVector, Vector3, Vector6};

use knuckle::kinematics::{KinematicModel, KinematicsError};
use knuckle::mechanics::{self, Efforts, MechanicsError};
use knuckle::sim::integrator::{Rk4, System};
use knuckle::specs::knuckle_boom;

type Output = knuckle_boom::Output;

/// The short crane with a 16 kg load at the tip, every parameter otherwise from E.1.
fn loaded_short() -> knuckle_boom::parametric::Parametric {
    let info = knuckle_boom::SPEC.configuration("short").unwrap();
    let mut values: [f64; knuckle_boom::NPARAM] = info.values.try_into().unwrap();
    values[knuckle_boom::SPEC.parameter_index("m0").unwrap()] = 16.0;
    knuckle_boom::parametric::Parametric { values }
}

fn tip() -> usize {
    knuckle_boom::SPEC.point_index("tip").unwrap()
}

/// H(q, p) = ½ pᵀ B(q)⁻¹ p + V(q).
fn hamiltonian(model: &impl KinematicModel<3, 2, 5>, q: &SVector<f64, 3>, p: &SVector<f64, 3>) -> f64 {
    let k = model.kinematics(q).unwrap();
    0.5 * p.dot(&k.mass_matrix.cholesky().unwrap().solve(p)) + k.potential_energy
}

#[test]
fn momentum_rate_follows_hamiltons_equations() {
    let model = loaded_short();
    let q = SVector::from([0.3, 50f64.to_radians(), -60f64.to_radians()]);
    let mut k = Output::default();
    model.evaluate(&q, &mut k).unwrap();
    let q_dot_given = SVector::from([0.2, -0.15, 0.3]);
    let p = mechanics::momentum(&k, &q_dot_given);
    let efforts = Efforts {
        link_forces: SVector::from([1200.0, -300.0]),
        coordinate_torques: SVector::from([25.0, 0.0, 0.0]),
        point_force: Vector3::new(5.0, -3.0, 40.0),
    };
    let f = mechanics::flows(&k, &p, &efforts, tip(), &q).unwrap();
    assert!((f.q_dot - q_dot_given).norm() <= 1e-12);
    // ṗ = −∂H/∂q + (∂ℓ/∂q)ᵀ F + τ + J_tipᵀ F_tip, with ∂H/∂q by central differences.
    let h = 1e-6;
    for i in 0..3 {
        let (mut qp, mut qm) = (q, q);
        qp[i] += h;
        qm[i] -= h;
        let dh = (hamiltonian(&model, &qp, &p) - hamiltonian(&model, &qm, &p)) / (2.0 * h);
        let mut port = 0.0;
        for j in 0..2 {
            port += k.link_length_gradients[(j, i)] * efforts.link_forces[j];
        }
        port += efforts.coordinate_torques[i];
        port += k.point_jacobians[tip()].column(i).dot(&efforts.point_force);
        let want = -dh + port;
        assert!((f.p_dot[i] - want).abs() <= 1e-6 * want.abs().max(1.0), "p_dot[{i}] {} vs {want}", f.p_dot[i]);
    }
    // Flows at the ports: link rates and tip velocity by differences along q̇.
    let step = 1e-6;
    let ahead = model.kinematics(&(q + step * q_dot_given)).unwrap();
    let behind = model.kinematics(&(q - step * q_dot_given)).unwrap();
    let rates = (ahead.link_lengths - behind.link_lengths) / (2.0 * step);
    assert!((f.link_rates - rates).norm() <= 1e-8);
    let v = (ahead.point_positions[tip()] - behind.point_positions[tip()]) / (2.0 * step);
    assert!((f.point_velocity - v).norm() <= 1e-8);
}

/// The crane without drives or friction: ẋ = (q̇, ṗ) with x = (q, p).
struct Unactuated {
    model: knuckle_boom::parametric::Parametric,
    k: Output,
}

impl System<6> for Unactuated {
    type Error = KinematicsOrMechanics;
    fn derivative(&mut self, _t: f64, x: &Vector6<f64>) -> Result<Vector6<f64>, Self::Error> {
        let q = x.fixed_rows::<3>(0).into_owned();
        let p = x.fixed_rows::<3>(3).into_owned();
        self.model.evaluate(&q, &mut self.k)?;
        let f = mechanics::flows(&self.k, &p, &Efforts::default(), tip(), &q)?;
        Ok(Vector6::from_iterator(f.q_dot.iter().chain(f.p_dot.iter()).copied()))
    }
}

#[derive(Debug, thiserror::Error)]
enum KinematicsOrMechanics {
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error(transparent)]
    Mechanics(#[from] MechanicsError),
}

fn energy(model: &impl KinematicModel<3, 2, 5>, x: &Vector6<f64>) -> (f64, f64) {
    let q = x.fixed_rows::<3>(0).into_owned();
    let p = x.fixed_rows::<3>(3).into_owned();
    let k = model.kinematics(&q).unwrap();
    (0.5 * p.dot(&k.mass_matrix.cholesky().unwrap().solve(&p)), k.potential_energy)
}

#[test]
fn energy_is_conserved_without_drives_and_friction() {
    // Released from rest below the horizontal, the arms swing about the hanging
    // equilibrium while the base turns: potential and kinetic energy trade places.
    let model = loaded_short();
    let q0 = SVector::from([0.0, -60f64.to_radians(), -30f64.to_radians()]);
    let k0 = model.kinematics(&q0).unwrap();
    let p0 = mechanics::momentum(&k0, &SVector::from([0.5, 0.0, 0.0]));
    let x0 = Vector6::from_iterator(q0.iter().chain(p0.iter()).copied());
    let (t0, v0) = energy(&model, &x0);
    let e0 = t0 + v0;
    let mut sys = Unactuated { model, k: Output::default() };
    let (mut worst, mut exchanged, mut kinetic_max) = (0.0f64, 0.0f64, 0.0f64);
    Rk4 { step: 1e-3 }
        .integrate(&mut sys, 0.0, x0, 5.0, |_, x| {
            let (t, v) = energy(&model, x);
            worst = worst.max((t + v - e0).abs());
            exchanged = exchanged.max((v - v0).abs());
            kinetic_max = kinetic_max.max(t);
        })
        .unwrap();
    // The test means something only if energy actually moved between the forms.
    assert!(exchanged > 10.0, "only {exchanged} J exchanged");
    let scale = exchanged.max(kinetic_max);
    assert!(worst <= 1e-6 * scale, "energy drift {worst:e} J of {scale} J exchanged");
}

struct Oscillator;

impl System<2> for Oscillator {
    type Error = std::convert::Infallible;
    fn derivative(&mut self, _t: f64, x: &SVector<f64, 2>) -> Result<SVector<f64, 2>, Self::Error> {
        Ok(SVector::from([x[1], -x[0]]))
    }
}

#[test]
fn adaptive_solver_follows_a_harmonic_oscillator() {
    let tol = knuckle::sim::solver::Tolerances { relative: 1e-8, absolute: 1e-10, ..Default::default() };
    let (t, x) =
        knuckle::sim::solver::integrate_adaptive(&mut Oscillator, 0.0, SVector::from([1.0, 0.0]), 3.0, tol, |_, _| {
            true
        })
        .unwrap();
    assert!((t - 3.0).abs() < 1e-12);
    assert!((x[0] - 3f64.cos()).abs() < 1e-5 && (x[1] + 3f64.sin()).abs() < 1e-5, "{x:?}");
}

#[test]
fn rk4_converges_with_fourth_order() {
    let err = |h: f64| {
        let x = Rk4 { step: h }.integrate(&mut Oscillator, 0.0, SVector::from([1.0, 0.0]), 2.0, |_, _| {}).unwrap();
        ((x[0] - 2f64.cos()).powi(2) + (x[1] + 2f64.sin()).powi(2)).sqrt()
    };
    let ratio = err(0.02) / err(0.01);
    assert!((ratio - 16.0).abs() < 1.0, "error ratio {ratio}, expected 16 for fourth order");
}

#[test]
fn divergence_and_bad_steps_are_errors() {
    struct Blowup;
    impl System<1> for Blowup {
        type Error = std::convert::Infallible;
        fn derivative(&mut self, _t: f64, x: &SVector<f64, 1>) -> Result<SVector<f64, 1>, Self::Error> {
            Ok(SVector::from([x[0] * x[0]]))
        }
    }
    let err = Rk4 { step: 0.1 }.integrate(&mut Blowup, 0.0, SVector::from([1.0]), 50.0, |_, _| {}).unwrap_err();
    let message = err.to_string();
    assert!(message.contains("diverged at t = "), "{message}");
    assert!(Rk4 { step: 0.0 }.integrate(&mut Oscillator, 0.0, SVector::zeros(), 1.0, |_, _| {}).is_err());
}

#[test]
fn static_link_forces_balance_gravity() {
    // Long arm, dual lower actuator: the static force balances τ_g + the load exactly.
    let info = knuckle_boom::SPEC.configuration("long").unwrap();
    let mut values: [f64; knuckle_boom::NPARAM] = info.values.try_into().unwrap();
    values[knuckle_boom::SPEC.parameter_index("m0").unwrap()] = 16.0;
    let model = knuckle_boom::parametric::Parametric { values };
    let q = SVector::from([0.0, 60f64.to_radians(), -45f64.to_radians()]);
    let k = model.kinematics(&q).unwrap();
    let f = mechanics::static_link_forces(&k.link_length_gradients, &k.gravity).unwrap();
    let residual = k.gravity + k.link_length_gradients.transpose() * f;
    assert!(residual.norm() <= 1e-9 * k.gravity.norm(), "residual {residual}");
    assert!(f[0] > 0.0, "the lower actuators push: {f}");
    // At rest and held by those forces, nothing accelerates.
    let flows =
        mechanics::flows(&k, &SVector::zeros(), &Efforts { link_forces: f, ..Efforts::default() }, tip(), &q).unwrap();
    assert!(flows.p_dot.norm() <= 1e-9 * k.gravity.norm());
}
