//! The generated kinematics against independent oracles: a hand-written numeric
//! model (tests/common), finite differences, the thesis's Jacobians J6-J10
//! (appendix E.5.1-E.5.4, E.7.1), table 6.1 and section 5.5.1.

// Index loops mirror the matrix indices of the formulas and tolerances they check.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{Jacobians, Params, Rng};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2, Vector3};

use knuckle::kinematics::{KinematicModel, Kinematics, KinematicsError};
use knuckle::specs::{knuckle_boom, stiff_boom};

type Crane = knuckle_boom::Output;

fn crane(config: &str, q: &[f64; 3]) -> Crane {
    let mut k = Crane::default();
    knuckle_boom::folded(config).expect("configuration")(&SVector::from(*q), &mut k).expect("pose evaluates");
    k
}

fn random_pose<const N: usize>(rng: &mut Rng, ranges: &[[f64; 2]]) -> SVector<f64, N> {
    SVector::from_fn(|i, _| rng.uniform(ranges[i][0], ranges[i][1]))
}

/// B symmetric positive definite at `count` random poses inside the joint ranges.
fn check_spd<const N: usize, const L: usize, const P: usize>(
    model: &dyn KinematicModel<N, L, P>,
    ranges: &[[f64; 2]],
    count: usize,
) {
    let mut rng = Rng(7);
    let mut k = Kinematics::<N, L, P>::default();
    for _ in 0..count {
        let q = random_pose::<N>(&mut rng, ranges);
        model.evaluate(&q, &mut k).unwrap();
        let b = k.mass_matrix;
        assert!((b - b.transpose()).abs().max() <= 1e-12 * b.abs().max(), "B not symmetric at {q:?}");
        let eig = nalgebra::DMatrix::from_column_slice(N, N, b.as_slice()).symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "B not positive definite at {q:?}: eigenvalues {eig:?}");
        assert!(b.cholesky().is_some());
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_at_random_poses() {
    for cfg in ["long", "short"] {
        let info = knuckle_boom::SPEC.configuration(cfg).unwrap();
        let model: &dyn KinematicModel<3, 2, 5> =
            if cfg == "long" { &knuckle_boom::long::Long } else { &knuckle_boom::short::Short };
        check_spd(model, info.ranges, 1000);
    }
    let lab = stiff_boom::SPEC.configuration("lab").unwrap();
    check_spd(&stiff_boom::lab::Lab, lab.ranges, 1000);
}

/// ∂B/∂q against central differences of the generated B.
fn check_dmass<const N: usize, const L: usize, const P: usize>(
    model: &dyn KinematicModel<N, L, P>,
    ranges: &[[f64; 2]],
) {
    let mut rng = Rng(11);
    let h = 1e-6;
    for _ in 0..200 {
        let q = random_pose::<N>(&mut rng, ranges);
        let k = model.kinematics(&q).unwrap();
        for d in 0..N {
            let (mut qp, mut qm) = (q, q);
            qp[d] += h;
            qm[d] -= h;
            let fd =
                (model.kinematics(&qp).unwrap().mass_matrix - model.kinematics(&qm).unwrap().mass_matrix) / (2.0 * h);
            // Relative to the size of ∂B/∂q and B, so entries that vanish analytically compare sensibly.
            let scale = k.dmass_dq[d].abs().max().max(1e-3 * k.mass_matrix.abs().max());
            let err = (k.dmass_dq[d] - fd).abs().max() / scale;
            assert!(err <= 1e-6, "dB/dq{d} off by {err:e} at {q:?}");
        }
    }
}

#[test]
fn dmass_dq_matches_finite_differences() {
    check_dmass(&knuckle_boom::long::Long, knuckle_boom::SPEC.configuration("long").unwrap().ranges);
    check_dmass(&knuckle_boom::short::Short, knuckle_boom::SPEC.configuration("short").unwrap().ranges);
    check_dmass(&stiff_boom::lab::Lab, stiff_boom::SPEC.configuration("lab").unwrap().ranges);
}

#[test]
fn mass_matrix_matches_an_independent_numeric_model() {
    for cfg in ["long", "short"] {
        let p = Params::configuration(cfg).crane();
        let ranges = knuckle_boom::SPEC.configuration(cfg).unwrap().ranges;
        let mut rng = Rng(3);
        for _ in 0..200 {
            let q: [f64; 3] = random_pose::<3>(&mut rng, ranges).into();
            let k = crane(cfg, &q);
            for mode in [Jacobians::FiniteDifference, Jacobians::Analytic] {
                let b = common::mass_matrix(&p, &q, mode);
                let err = common::rel_err(&k.mass_matrix, &b);
                assert!(err <= 1e-6, "{cfg} {mode:?}: B off by {err:e} at {q:?}\n{}\n{}", k.mass_matrix, b);
            }
            let v = common::potential(&p, &q);
            assert!(
                (k.potential_energy - v).abs() <= 1e-9 * v.abs().max(1.0),
                "{cfg}: V {} vs {v}",
                k.potential_energy
            );
            // Gravity force against −∂V/∂q of the same reference.
            let h = 1e-6;
            for d in 0..3 {
                let (mut qp, mut qm) = (q, q);
                qp[d] += h;
                qm[d] -= h;
                let tau = -(common::potential(&p, &qp) - common::potential(&p, &qm)) / (2.0 * h);
                let scale = k.gravity.abs().max();
                assert!((k.gravity[d] - tau).abs() <= 1e-6 * scale, "{cfg}: gravity[{d}] {} vs {tau}", k.gravity[d]);
            }
            let lengths = common::link_lengths(&p, &q);
            for j in 0..2 {
                assert!((k.link_lengths[j] - lengths[j]).abs() <= 1e-12, "{cfg}: length {j}");
            }
            let grads = common::link_length_gradients(&p, &q);
            assert!(common::rel_err(&k.link_length_gradients, &grads) <= 1e-6, "{cfg}: dl/dq");
        }
    }
}

/// ∂²ℓ/∂q² against central differences of the generated ∂ℓ/∂q; the drive inertias
/// against the reference's own formula.
#[test]
fn link_hessians_and_drive_inertias() {
    let h = 1e-6;
    for cfg in ["long", "short"] {
        let info = knuckle_boom::SPEC.configuration(cfg).unwrap();
        let mut rng = Rng(23);
        for _ in 0..200 {
            let q = random_pose::<3>(&mut rng, info.ranges);
            let k = crane(cfg, &q.into());
            for d in 0..3 {
                let (mut qp, mut qm) = (q, q);
                qp[d] += h;
                qm[d] -= h;
                let fd = (crane(cfg, &qp.into()).link_length_gradients - crane(cfg, &qm.into()).link_length_gradients)
                    / (2.0 * h);
                for j in 0..2 {
                    for i in 0..3 {
                        let err = (k.link_length_hessians[j][(i, d)] - fd[(j, i)]).abs();
                        assert!(err <= 1e-7, "{cfg}: d2l{j}/dq{i}dq{d} off by {err:e}");
                    }
                }
            }
        }
        let values: [f64; knuckle_boom::NPARAM] = info.values.try_into().unwrap();
        let drive = knuckle_boom::link_drive_inertias(&values);
        let want = Params::configuration(cfg).crane().drive;
        for j in 0..2 {
            assert!(
                (drive[j] - want[j]).abs() <= 1e-9 * want[j],
                "{cfg}: link {j} drive inertia {} vs {}",
                drive[j],
                want[j]
            );
        }
    }
}

/// The benchmarks' numeric baseline computes the same quantities as the generated code.
#[test]
fn numeric_baseline_agrees_with_the_generated_kinematics() {
    let p = Params::configuration("long").crane();
    let ranges = knuckle_boom::SPEC.configuration("long").unwrap().ranges;
    let tip = knuckle_boom::SPEC.point_index("tip").unwrap();
    let mut rng = Rng(17);
    for _ in 0..100 {
        let q: [f64; 3] = random_pose::<3>(&mut rng, ranges).into();
        let k = crane("long", &q);
        let base = common::baseline(&p, &q);
        assert!(common::rel_err(&k.mass_matrix, &base.mass_matrix) <= 1e-12);
        for d in 0..3 {
            let err = (k.dmass_dq[d] - base.dmass_dq[d]).abs().max() / k.mass_matrix.abs().max();
            assert!(err <= 1e-8, "dB/dq{d}: {err:e}");
        }
        assert!(common::rel_err(&k.gravity, &base.gravity) <= 1e-12);
        assert!(common::rel_err(&k.link_length_gradients, &base.link_length_gradients) <= 1e-12);
        assert!((k.point_positions[tip] - base.tip).norm() <= 1e-12);
        assert!(common::rel_err(&k.point_jacobians[tip], &base.tip_jacobian) <= 1e-12);
        assert!((k.link_lengths[0] - base.link_lengths[0]).abs() <= 1e-12);
    }
}

#[test]
fn mass_matrix_does_not_depend_on_the_slew_angle() {
    let q = [0.0, 0.7, -0.9];
    let b0 = crane("long", &q).mass_matrix;
    for t in [0.3, 1.9, -2.5] {
        let b = crane("long", &[t, q[1], q[2]]).mass_matrix;
        assert!(common::rel_err(&b, &b0) <= 1e-14);
    }
    assert!(crane("long", &q).dmass_dq[0].abs().max() == 0.0, "∂B/∂θ1 must vanish exactly");
}

/// Appendix E.5.1-E.5.4 and E.7.1: J6-J10 as printed, columns ∂/∂θ1..θ3.
fn thesis_jacobians(p: &Params, q: &[f64; 3]) -> [SMatrix<f64, 3, 3>; 5] {
    let (s1, c1, s2, c2, s3, c3) = (q[0].sin(), q[0].cos(), q[1].sin(), q[1].cos(), q[2].sin(), q[2].cos());
    let [l1, l2, a, b, u, w, r, c, s] = ["L1", "L2", "a", "b", "u", "w", "r", "c", "s"].map(|n| p.get(n));
    let j6 = SMatrix::<f64, 3, 3>::new(-c1 * a, 0.0, 0.0, -s1 * a, 0.0, 0.0, 0.0, 0.0, 0.0);
    let arm = |b: f64, u: f64| {
        SMatrix::<f64, 3, 3>::new(
            -c1 * c2 * b - c1 * s2 * u,
            s1 * (s2 * b - c2 * u),
            0.0,
            -s1 * c2 * b - s1 * s2 * u,
            -c1 * (s2 * b - c2 * u),
            0.0,
            0.0,
            c1 * (c1 * c2 * b + c1 * s2 * u) - s1 * (-s1 * c2 * b - s1 * s2 * u),
            0.0,
        )
    };
    let j9 = SMatrix::<f64, 3, 3>::new(
        -c1 * c2 * l1 - (c1 * c2 * c3 - c1 * s2 * s3) * c + (-c1 * c2 * s3 - c1 * s2 * c3) * s,
        s1 * (s2 * l1 + (s2 * c3 + c2 * s3) * c - (-s2 * s3 + c2 * c3) * s),
        s1 * ((s2 * c3 + c2 * s3) * c - (-s2 * s3 + c2 * c3) * s),
        -s1 * c2 * l1 + (-s1 * c2 * c3 + s1 * s2 * s3) * c - (s1 * c2 * s3 + s1 * s2 * c3) * s,
        -c1 * (s2 * l1 + (s2 * c3 + c2 * s3) * c - (-s2 * s3 + c2 * c3) * s),
        -c1 * ((s2 * c3 + c2 * s3) * c - (-s2 * s3 + c2 * c3) * s),
        0.0,
        c1 * (c1 * c2 * l1 + (c1 * c2 * c3 - c1 * s2 * s3) * c - (-c1 * c2 * s3 - c1 * s2 * c3) * s)
            - s1 * (-s1 * c2 * l1 + (-s1 * c2 * c3 + s1 * s2 * s3) * c - (s1 * c2 * s3 + s1 * s2 * c3) * s),
        c1 * ((c1 * c2 * c3 - c1 * s2 * s3) * c - (-c1 * c2 * s3 - c1 * s2 * c3) * s)
            - s1 * ((-s1 * c2 * c3 + s1 * s2 * s3) * c - (s1 * c2 * s3 + s1 * s2 * c3) * s),
    );
    let j10 = SMatrix::<f64, 3, 3>::new(
        -c1 * c2 * l1 - (c1 * c2 * c3 - c1 * s2 * s3) * l2,
        s1 * (s2 * l1 + (s2 * c3 + c2 * s3) * l2),
        s1 * (s2 * c3 + c2 * s3) * l2,
        -s1 * c2 * l1 + (-s1 * c2 * c3 + s1 * s2 * s3) * l2,
        -c1 * (s2 * l1 + (s2 * c3 + c2 * s3) * l2),
        -c1 * (s2 * c3 + c2 * s3) * l2,
        0.0,
        c1 * (c1 * c2 * l1 + (c1 * c2 * c3 - c1 * s2 * s3) * l2)
            - s1 * (-s1 * c2 * l1 + (-s1 * c2 * c3 + s1 * s2 * s3) * l2),
        c1 * (c1 * c2 * c3 - c1 * s2 * s3) * l2 - s1 * (-s1 * c2 * c3 + s1 * s2 * s3) * l2,
    );
    [j6, arm(b, u), arm(w, r), j9, j10]
}

#[test]
fn point_jacobians_equal_the_thesis_j6_to_j10() {
    let names = ["lower_actuator_base", "lower_actuator_top", "upper_actuator_base", "upper_actuator_top", "tip"];
    for cfg in ["long", "short"] {
        let p = Params::configuration(cfg);
        let mut rng = Rng(5);
        for _ in 0..200 {
            let q = [rng.uniform(-3.1, 3.1), rng.uniform(-1.5, 3.0), rng.uniform(-3.0, 3.0)];
            let k = crane(cfg, &q);
            let thesis = thesis_jacobians(&p, &q);
            for (name, j) in names.iter().zip(&thesis) {
                let i = knuckle_boom::SPEC.point_index(name).unwrap();
                let err = (k.point_jacobians[i] - j).abs().max();
                assert!(err <= 1e-12, "{cfg}: {name} Jacobian off by {err:e} at {q:?}");
            }
        }
    }
}

/// Bisection for the coordinate value where a link reaches `target`.
fn angle_at_length(cfg: &str, link: usize, coord: usize, target: f64, lo: f64, hi: f64) -> f64 {
    let len = |x: f64| {
        let mut q = [0.0, 45f64.to_radians(), -45f64.to_radians()];
        q[coord] = x;
        crane(cfg, &q).link_lengths[link] - target
    };
    let (mut a, mut b) = (lo.to_radians(), hi.to_radians());
    assert!(len(a) * len(b) < 0.0, "no crossing of {target} m in [{lo}, {hi}] deg");
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if len(a) * len(m) <= 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    (0.5 * (a + b)).to_degrees()
}

#[test]
fn short_arm_stroke_limits_give_the_angular_range_of_table_6_1() {
    let strokes = knuckle_boom::SPEC.configuration("short").unwrap().strokes;
    let [a1min, a1max] = strokes[0].unwrap();
    let [a2min, a2max] = strokes[1].unwrap();
    let lower_min = angle_at_length("short", 0, 1, a1min, 0.0, 60.0);
    let lower_max = angle_at_length("short", 0, 1, a1max, 60.0, 120.0);
    // The upper actuator lengthens as the upper arm unfolds (θ3 towards 0).
    let upper_min = angle_at_length("short", 1, 2, a2min, -120.0, -60.0);
    let upper_max = angle_at_length("short", 1, 2, a2max, -60.0, 0.0);
    let within = |got: f64, want: f64| assert!((got - want).abs() <= 1.0, "{got:.2} deg vs table 6.1 {want} deg");
    within(lower_min, 30.2);
    within(lower_max, 85.0);
    within(upper_min, -90.5);
    within(upper_max, -24.4);
}

#[test]
fn long_arm_lower_actuator_force_peaks_near_1750_newton() {
    // Section 5.5.1 / fig. 5.28: θ3 = -45°, θ2 from 10° to 85°, 16 kg at the tip.
    let p = Params::configuration("long");
    let (m0, g, n_lower) = (16.0, p.get("g"), p.get("n_lower"));
    let tip = knuckle_boom::SPEC.point_index("tip").unwrap();
    let mut peak: f64 = 0.0;
    for i in 0..=150 {
        let t2 = (10.0 + 75.0 * i as f64 / 150.0).to_radians();
        let k = crane("long", &[0.0, t2, (-45f64).to_radians()]);
        let load = k.point_jacobians[tip].transpose() * Vector3::new(0.0, 0.0, -m0 * g);
        let tau = k.gravity + load;
        // Static balance of the arm coordinates: τ + (∂ℓ/∂q)ᵀ F = 0.
        let a = Matrix2::new(
            k.link_length_gradients[(0, 1)],
            k.link_length_gradients[(1, 1)],
            k.link_length_gradients[(0, 2)],
            k.link_length_gradients[(1, 2)],
        );
        let f = a.lu().solve(&-Vector2::new(tau[1], tau[2])).unwrap();
        peak = peak.max(f[0] / n_lower);
    }
    assert!((peak - 1750.0).abs() <= 175.0, "peak force per lower actuator {peak:.0} N, thesis 1750 N");
}

#[test]
fn folded_and_parametric_variants_agree() {
    let mut rng = Rng(13);
    for cfg in ["long", "short"] {
        let info = knuckle_boom::SPEC.configuration(cfg).unwrap();
        let param = knuckle_boom::parametric::Parametric { values: info.values.try_into().unwrap() };
        for _ in 0..200 {
            let q = random_pose::<3>(&mut rng, info.ranges);
            let a = crane(cfg, &q.into());
            let b = param.kinematics(&q).unwrap();
            let check = |x: &[f64], y: &[f64], what: &str| {
                let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
                for (u, v) in x.iter().zip(y) {
                    assert!((u - v).abs() <= 1e-12 * scale, "{cfg} {what}: {u} vs {v}");
                }
            };
            check(a.mass_matrix.as_slice(), b.mass_matrix.as_slice(), "B");
            for d in 0..3 {
                check(a.dmass_dq[d].as_slice(), b.dmass_dq[d].as_slice(), "dB/dq");
            }
            check(a.gravity.as_slice(), b.gravity.as_slice(), "gravity");
            check(a.link_lengths.as_slice(), b.link_lengths.as_slice(), "lengths");
            check(a.link_length_gradients.as_slice(), b.link_length_gradients.as_slice(), "dl/dq");
            for i in 0..5 {
                check(a.point_positions[i].as_slice(), b.point_positions[i].as_slice(), "points");
                check(a.point_jacobians[i].as_slice(), b.point_jacobians[i].as_slice(), "point Jacobians");
            }
        }
    }
}

#[test]
fn mass_matrix_part_equals_the_fused_evaluation() {
    let mut rng = Rng(19);
    let parts: [(&str, knuckle_boom::FoldedFn, MassFn<3>); 2] = [
        ("long", knuckle_boom::long::evaluate, knuckle_boom::long::mass_matrix_and_derivatives),
        ("short", knuckle_boom::short::evaluate, knuckle_boom::short::mass_matrix_and_derivatives),
    ];
    for (cfg, fused, part) in parts {
        let ranges = knuckle_boom::SPEC.configuration(cfg).unwrap().ranges;
        let mut k = Crane::default();
        for _ in 0..200 {
            let q = random_pose::<3>(&mut rng, ranges);
            fused(&q, &mut k).unwrap();
            let (mut b, mut db) = (SMatrix::<f64, 3, 3>::zeros(), [SMatrix::<f64, 3, 3>::zeros(); 3]);
            part(&q, &mut b, &mut db).unwrap();
            let scale = k.mass_matrix.abs().max();
            assert!((b - k.mass_matrix).abs().max() <= 1e-12 * scale, "{cfg}: B");
            for d in 0..3 {
                assert!((db[d] - k.dmass_dq[d]).abs().max() <= 1e-12 * scale, "{cfg}: dB/dq{d}");
            }
        }
    }
    let mut b = SMatrix::<f64, 3, 3>::zeros();
    let mut db = [b; 3];
    let err =
        knuckle_boom::long::mass_matrix_and_derivatives(&SVector::from([0.0, f64::INFINITY, 0.0]), &mut b, &mut db);
    assert_eq!(err.unwrap_err(), KinematicsError::NonFiniteCoordinate);
}

type MassFn<const N: usize> =
    fn(&SVector<f64, N>, &mut SMatrix<f64, N, N>, &mut [SMatrix<f64, N, N>; N]) -> Result<(), KinematicsError>;

#[test]
fn parametric_variant_follows_an_overridden_geometry() {
    // A longer upper arm moves the tip, and a 16 kg load hangs there: check against
    // the reference with the same overrides.
    let info = knuckle_boom::SPEC.configuration("short").unwrap();
    let mut values: [f64; knuckle_boom::NPARAM] = info.values.try_into().unwrap();
    let l2 = knuckle_boom::SPEC.parameter_index("L2").unwrap();
    let m0 = knuckle_boom::SPEC.parameter_index("m0").unwrap();
    values[l2] = 1.4;
    values[m0] = 16.0;
    let q = [0.2, 0.8, -0.9];
    let k = knuckle_boom::parametric::Parametric { values }.kinematics(&SVector::from(q)).unwrap();
    let mut p = Params::configuration("short");
    p.0[l2] = 1.4;
    p.0[m0] = 16.0;
    let c = p.crane();
    let b = common::mass_matrix(&c, &q, Jacobians::FiniteDifference);
    assert!(common::rel_err(&k.mass_matrix, &b) <= 1e-6);
    let tip = common::geometry(&c, &q).pins[4];
    assert!((k.point_positions[4] - tip).norm() <= 1e-12);
    let v = common::potential(&c, &q);
    assert!((k.potential_energy - v).abs() <= 1e-9 * v.abs());
    // The load adds m0 J_tipᵀ J_tip to B and −m0 g J_tipᵀ e_z to the gravity force.
    let alone = knuckle_boom::short::Short.kinematics(&SVector::from(q)).unwrap();
    let mut values_alone = values;
    values_alone[m0] = 0.0;
    let alone_long_arm =
        knuckle_boom::parametric::Parametric { values: values_alone }.kinematics(&SVector::from(q)).unwrap();
    let j = k.point_jacobians[4];
    let g = p.get("g");
    assert!(common::rel_err(&(k.mass_matrix - alone_long_arm.mass_matrix), &(16.0 * j.transpose() * j)) <= 1e-9);
    let load_gravity = j.transpose() * nalgebra::Vector3::new(0.0, 0.0, -16.0 * g);
    assert!(common::rel_err(&(k.gravity - alone_long_arm.gravity), &load_gravity) <= 1e-9);
    assert!(alone.mass_matrix != alone_long_arm.mass_matrix, "L2 override has an effect");
}

#[test]
fn no_nan_or_infinity_at_unfavourable_poses() {
    // Stroke limits, the whole circle of each arm (links nearly aligned with an arm).
    let mut k = Crane::default();
    for cfg in ["long", "short"] {
        let f = knuckle_boom::folded(cfg).unwrap();
        for i in 0..=72 {
            for j in 0..=72 {
                let q = SVector::from([
                    0.3,
                    (-90.0 + 3.75 * i as f64).to_radians(),
                    (-180.0 + 5.0 * j as f64).to_radians(),
                ]);
                f(&q, &mut k).unwrap();
                let all = k
                    .mass_matrix
                    .iter()
                    .chain(k.dmass_dq.iter().flat_map(|m| m.iter()))
                    .chain(k.gravity.iter())
                    .chain(k.link_length_gradients.iter())
                    .chain(k.point_jacobians.iter().flat_map(|m| m.iter()));
                for v in all {
                    assert!(v.is_finite(), "{cfg}: non-finite output at {q:?}");
                }
            }
        }
    }
}

#[test]
fn degenerate_links_and_bad_poses_are_errors() {
    let info = knuckle_boom::SPEC.configuration("short").unwrap();
    let mut values: [f64; knuckle_boom::NPARAM] = info.values.try_into().unwrap();
    let set =
        |v: &mut [f64; knuckle_boom::NPARAM], n: &str, x: f64| v[knuckle_boom::SPEC.parameter_index(n).unwrap()] = x;
    // Top pin at the base pin when θ2 = 0: a = b, h = 0, u = 0.
    set(&mut values, "a", 0.461);
    set(&mut values, "h", 0.0);
    set(&mut values, "u", 0.0);
    let err = knuckle_boom::parametric::Parametric { values }.kinematics(&SVector::from([0.0, 0.0, -1.0])).unwrap_err();
    assert!(matches!(err, KinematicsError::DegenerateLink { link: "lower_actuator", .. }), "{err}");
    let err = knuckle_boom::long::Long.kinematics(&SVector::from([0.0, f64::NAN, 0.0])).unwrap_err();
    assert_eq!(err, KinematicsError::NonFiniteCoordinate);
}

/// The generated momentum matrix A (linear and angular momentum per unit rate) against
/// the independent reference's Σ m J_v and Σ (m c × J_v + R I Rᵀ J_ω); ∂A/∂q against
/// central differences of the generated A; the mass moment and total mass against the
/// reference's masses.
#[test]
fn momentum_matrix_matches_the_independent_model_and_its_derivatives_finite_differences() {
    for cfg in ["long", "short"] {
        let params = Params::configuration(cfg);
        let p = params.crane();
        let values: [f64; knuckle_boom::NPARAM] = params.0.clone().try_into().unwrap();
        let ranges = knuckle_boom::SPEC.configuration(cfg).unwrap().ranges;
        let momentum = |q: &[f64; 3]| {
            let mut m = knuckle::kinematics::Momentum::<3>::default();
            knuckle_boom::parametric::momentum(&SVector::from(*q), &values, &mut m).unwrap();
            m
        };
        let mut rng = Rng(11);
        for _ in 0..100 {
            let q: [f64; 3] = random_pose::<3>(&mut rng, ranges).into();
            let m = momentum(&q);
            let reference = common::momentum_matrix(&p, &q);
            let err = common::rel_err(&m.matrix, &reference);
            assert!(err <= 1e-6, "{cfg}: A off by {err:e} at {q:?}\n{}\n{reference}", m.matrix);
            let h = 1e-6;
            for k in 0..3 {
                let (mut qp, mut qm) = (q, q);
                qp[k] += h;
                qm[k] -= h;
                let fd = (momentum(&qp).matrix - momentum(&qm).matrix) / (2.0 * h);
                let err = common::rel_err(&m.derivatives[k], &fd);
                assert!(err <= 1e-6, "{cfg}: dA/dq{k} off by {err:e}");
            }
            let total: f64 = p.m.iter().sum::<f64>() + p.point_masses.iter().sum::<f64>();
            assert!((m.total_mass - total).abs() <= 1e-12 * total, "{cfg}: total mass {} vs {total}", m.total_mass);
            // The z part of the mass moment is V / g.
            let v = common::potential(&p, &q) / p.g;
            assert!((m.mass_moment.z - v).abs() <= 1e-9 * v.abs().max(1.0), "{cfg}: Σ m z");
        }
    }
}
