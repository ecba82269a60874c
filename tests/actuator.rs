//! The screw actuator and the thread-force loop against hand-worked values and the
//! defining equations: eq. 4.24, the 41 % of a self-locking screw when lifting, and the
//! consistency of the thread forces with the crane's dynamics.

use std::f64::consts::PI;

use nalgebra::{SMatrix, SVector};

use knuckle::drives::actuator::{thread_forces, thread_forces_held, Friction, ScrewActuator, ThreadForceError};
use knuckle::drives::motor::DcMotor;
use knuckle::kinematics::KinematicModel;
use knuckle::specs::knuckle_boom;

/// Lower actuators of the long arm, appendix E.1 (LAGR, LAGE, TSL) and table 6.2.
fn lower_long() -> ScrewActuator {
    ScrewActuator {
        motor: DcMotor::RE50,
        gear_ratio: 26.0,
        gear_efficiency: 0.83,
        lead: 0.01,
        friction: Friction::SCREW_TABLE_6_2,
        count: 2.0,
    }
}

fn upper() -> ScrewActuator {
    ScrewActuator { gear_ratio: 15.17, count: 1.0, ..lower_long() }
}

/// Drive inertia reflected onto a link's length rate [kg], from E.1's numbers.
fn drive_mass(count: f64, gearbox_inertia: f64, ratio: f64) -> f64 {
    count * ((5.6e-5 + gearbox_inertia) * ratio * ratio + 0.00011) * (2.0 * PI / 0.01f64).powi(2)
}

#[test]
fn friction_follows_eq_4_24() {
    let f = Friction::SCREW_TABLE_6_2;
    // Coulomb only: μ F_N tanh(s v).
    assert!((f.torque(1750.0, 1.0) - 1750.0 * 0.0023 * 100f64.tanh()).abs() < 1e-12);
    assert_eq!(f.torque(1750.0, 0.0), 0.0);
    assert!((f.torque(1750.0, -0.005) + 1750.0 * 0.0023 * 0.5f64.tanh()).abs() < 1e-12);
    // The design-phase parameters of table 5.15 exercise the Stribeck and viscous terms.
    let d = Friction { static_coefficient: 1.7e-3, coulomb_coefficient: 5e-4, viscous_coefficient: 1e-6, slope: 100.0 };
    let v = 0.065;
    let want = 1750.0 * (1.7e-3 * 6.5f64.tanh() - 0.5 * (1.7e-3 - 5e-4) * 0.0f64.tanh()) + 1e-6 * v;
    assert!((d.torque(1750.0, v) - want).abs() < 1e-12);
}

#[test]
fn drive_speeds_follow_the_lead_and_the_gearbox() {
    // Section 5.5.2: 36.4 mm/s of the lower actuator is 218.5 rpm of its screw.
    let a = lower_long();
    let rpm = a.screw_speed(0.0364) * 60.0 / (2.0 * PI);
    assert!((rpm - 218.4).abs() < 0.1, "{rpm}");
    assert!((a.motor_speed(0.0364) / a.screw_speed(0.0364) - 26.0).abs() < 1e-12);
    // Eq. 4.23: 7.1 A on each motor puts η n k_t i on each screw.
    assert!((a.screw_drive_torque(7.1) - 0.83 * 26.0 * 0.0604 * 7.1).abs() < 1e-12);
}

#[test]
fn a_self_locking_screw_needs_its_drive_inertia_for_a_unique_thread_force() {
    let a = upper();
    let (rate, current) = (0.03, 5.0);
    let driving = SVector::<f64, 1>::new(a.driving_force(current, rate));
    let friction = SVector::<f64, 1>::new(a.friction_factor(rate));
    // (2π/TSL) μ ≈ 1.445 > 1: self-locking.
    assert!((friction[0] - 2.0 * PI / 0.01 * 0.0023).abs() < 1e-9);
    // Without drive inertia (a massless screw) lifting has two consistent thread forces,
    // the driving one passing 41 % of the screw torque, and braking has none.
    let (b, g) = (SMatrix::<f64, 1, 1>::new(50.0), SMatrix::<f64, 1, 1>::new(1.0));
    let gravity = SVector::<f64, 1>::new(-50.0 * 9.81);
    let none = SVector::<f64, 1>::zeros();
    match thread_forces(&driving, &friction, &none, &b.cholesky().unwrap(), &g, &gravity, &none).unwrap_err() {
        ThreadForceError::NotUnique { first, second } => {
            let driving_branch = if first[0] > 0.0 { first[0] } else { second[0] };
            assert!((driving_branch / driving[0] - 0.409).abs() < 1e-3, "{}", driving_branch / driving[0]);
        }
        other => panic!("{other}"),
    }
    let braking = -driving;
    let err = thread_forces(&braking, &friction, &none, &b.cholesky().unwrap(), &g, &gravity, &none).unwrap_err();
    assert!(matches!(err, ThreadForceError::NoSolution { .. }), "{err}");
    // With the drive's inertia on the screw side (5 t against the 50 kg load), both
    // have exactly one solution, and it satisfies F = F_port − m_d ℓ̈.
    let m_d = SVector::<f64, 1>::new(5000.0);
    let total = SMatrix::<f64, 1, 1>::new(5050.0);
    for a_drive in [driving, braking] {
        let (f, port) =
            thread_forces(&a_drive, &friction, &m_d, &total.cholesky().unwrap(), &g, &gravity, &none).unwrap();
        let l_ddot = (gravity[0] + port[0]) / total[(0, 0)];
        assert!((f[0] - (port[0] - 5000.0 * l_ddot)).abs() < 1e-9 * f[0].abs().max(1.0));
        // The load side sees its weight plus its own acceleration.
        assert!((f[0] - 50.0 * (l_ddot + 9.81)).abs() < 1e-9 * f[0].abs().max(1.0));
    }
}

#[test]
fn thread_forces_satisfy_the_dynamics_of_the_crane() {
    let info = knuckle_boom::SPEC.configuration("long").unwrap();
    let mut values: [f64; knuckle_boom::NPARAM] = info.values.try_into().unwrap();
    values[knuckle_boom::SPEC.parameter_index("m0").unwrap()] = 16.0;
    let model = knuckle_boom::parametric::Parametric { values };
    let actuators = [lower_long(), upper()];
    let m_d = SVector::from([drive_mass(2.0, 9.1e-7, 26.0), drive_mass(1.0, 1.68e-6, 15.17)]);
    let mut rng = 0x2545_F491_4F6C_DD1Du64;
    let mut uniform = |lo: f64, hi: f64| {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        lo + (hi - lo) * ((rng >> 11) as f64 / (1u64 << 53) as f64)
    };
    for _ in 0..500 {
        let q = SVector::from([0.0, uniform(0.7, 1.5), uniform(-1.7, -0.5)]);
        let q_dot = SVector::from([uniform(-0.2, 0.2), uniform(-0.05, 0.05), uniform(-0.1, 0.1)]);
        let currents = [uniform(-8.0, 8.0), uniform(-8.0, 8.0)];
        let k = model.kinematics(&q).unwrap();
        let rates = k.link_length_gradients * q_dot;
        let driving = SVector::from_fn(|j, _| actuators[j].driving_force(currents[j], rates[j]));
        let friction = SVector::from_fn(|j, _| actuators[j].friction_factor(rates[j]));
        // r = ½ q̇ᵀ ∂B q̇ + τ_g − Ḃ q̇;  Ġ q̇ by central differences along q̇.
        let mut rest = k.gravity;
        let mut b_dot = SMatrix::<f64, 3, 3>::zeros();
        for i in 0..3 {
            rest[i] += 0.5 * q_dot.dot(&(k.dmass_dq[i] * q_dot));
            b_dot += k.dmass_dq[i] * q_dot[i];
        }
        rest -= b_dot * q_dot;
        let eps = 1e-6;
        let ahead = model.kinematics(&(q + eps * q_dot)).unwrap();
        let behind = model.kinematics(&(q - eps * q_dot)).unwrap();
        let centripetal = (ahead.link_length_gradients - behind.link_length_gradients) / (2.0 * eps) * q_dot;
        let (f, port) = thread_forces(
            &driving,
            &friction,
            &m_d,
            &k.mass_matrix.cholesky().unwrap(),
            &k.link_length_gradients,
            &rest,
            &centripetal,
        )
        .unwrap_or_else(|e| panic!("at q {q:?}, q̇ {q_dot:?}, i {currents:?}: {e}"));
        // The defining equations, substituted back.
        for j in 0..2 {
            assert!((port[j] - (driving[j] - friction[j] * f[j].abs())).abs() <= 1e-9 * driving[j].abs().max(1.0));
        }
        let q_ddot = k.mass_matrix.cholesky().unwrap().solve(&(rest + k.link_length_gradients.transpose() * port));
        let l_ddot = k.link_length_gradients * q_ddot + centripetal;
        let want = port - m_d.component_mul(&l_ddot);
        assert!((f - want).norm() <= 1e-6 * (1.0 + want.norm()), "F {f} vs {want}");

        // Stuck threads: a held link has the grip's acceleration, whatever port force it
        // takes; a sliding one still has F_port = A − C |F|; F = F_port − m_d ℓ̈ for all.
        for held in [[true, false], [false, true], [true, true]] {
            let grip = held.map(|h| h.then(|| uniform(-50.0, 50.0)));
            let (f, port) = thread_forces_held(
                &driving,
                &friction,
                &m_d,
                &k.mass_matrix.cholesky().unwrap(),
                &k.link_length_gradients,
                &rest,
                &centripetal,
                &grip,
            )
            .unwrap_or_else(|e| panic!("held {held:?} at q {q:?}, q̇ {q_dot:?}, i {currents:?}: {e}"));
            let q_ddot = k.mass_matrix.cholesky().unwrap().solve(&(rest + k.link_length_gradients.transpose() * port));
            let l_ddot = k.link_length_gradients * q_ddot + centripetal;
            for j in 0..2 {
                match grip[j] {
                    Some(a) => assert!((l_ddot[j] - a).abs() <= 1e-9 * (1.0 + a.abs()), "ℓ̈ {} vs {a}", l_ddot[j]),
                    None => assert!(
                        (port[j] - (driving[j] - friction[j] * f[j].abs())).abs() <= 1e-9 * driving[j].abs().max(1.0)
                    ),
                }
            }
            let want = port - m_d.component_mul(&l_ddot);
            assert!((f - want).norm() <= 1e-6 * (1.0 + want.norm()), "held {held:?}: F {f} vs {want}");
        }
    }
}

#[test]
fn a_stuck_self_locking_thread_holds_its_load_and_breaks_away_under_drive() {
    // One link, 50 kg on the upper actuator's thread: at rest and unpowered, the stuck
    // thread holds the weight with the friction (2π/TSL) μ_s |F| ≈ 1.45 |F| in reserve;
    // driven hard enough it needs more friction than it has and must break away.
    let a = upper();
    assert!((a.static_friction_factor() - 2.0 * PI / 0.01 * 0.0023).abs() < 1e-12);
    // The stick speed: the screw at 1/s = 1/TS_s.
    assert!((a.screw_speed(a.stick_speed()) - 1.0 / 100.0).abs() < 1e-15);
    let (b, g) = (SMatrix::<f64, 1, 1>::new(5050.0), SMatrix::<f64, 1, 1>::new(1.0));
    let gravity = SVector::<f64, 1>::new(-50.0 * 9.81);
    let (none, m_d) = (SVector::<f64, 1>::zeros(), SVector::<f64, 1>::new(5000.0));
    let margin = |current: f64| {
        let driving = SVector::<f64, 1>::new(a.driving_force(current, 0.0));
        let friction = SVector::<f64, 1>::new(a.friction_factor(0.0));
        let (f, port) =
            thread_forces_held(&driving, &friction, &m_d, &b.cholesky().unwrap(), &g, &gravity, &none, &[Some(0.0)])
                .unwrap();
        // Held still: the port carries the weight, and so does the thread.
        assert!((port[0] - 50.0 * 9.81).abs() < 1e-9 && (f[0] - 50.0 * 9.81).abs() < 1e-9, "{port} {f}");
        a.static_friction_factor() * f[0].abs() - (driving[0] - port[0]).abs()
    };
    let weight = 50.0 * 9.81;
    assert!((margin(0.0) - (a.static_friction_factor() - 1.0) * weight).abs() < 1e-9);
    // Break-away where the screw's force A exceeds the weight and the static friction.
    let per_amp = a.driving_force(1.0, 0.0);
    let breakaway = (1.0 + a.static_friction_factor()) * weight / per_amp;
    assert!(margin(0.99 * breakaway) > 0.0 && margin(1.01 * breakaway) < 0.0, "break-away at {breakaway} A");
}

#[test]
fn slew_drive_follows_gearbox_pinion_and_ring() {
    use knuckle::drives::slew_drive::SlewDrive;
    let d = SlewDrive::lab_crane();
    assert!((d.total_ratio() - 186.0 * 74.0 / 13.0).abs() < 1e-9);
    // 7.1 A through BGE = 0.68 and the ring, less 0.06 · 1000 N m of ring friction when turning.
    let torque = d.slew_torque(7.1, 0.1);
    let want = 0.68 * 186.0 * 74.0 / 13.0 * 0.0604 * 7.1 - 1000.0 * 0.06 * 100f64.tanh();
    assert!((torque - want).abs() < 1e-9, "{torque} vs {want}");
    // At rest the friction vanishes (tanh(0) = 0) and the drive torque passes whole.
    assert!((d.slew_torque(2.0, 0.0) - 0.68 * d.total_ratio() * 0.0604 * 2.0).abs() < 1e-12);
    // The motor turns with the base through the whole train.
    assert!((d.motor_speed(0.01) - 0.01 * d.total_ratio()).abs() < 1e-12);
}
