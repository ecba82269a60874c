//! The crane on a heaving platform (`kinematics-spec/knuckle_boom_heave.toml`, a spec
//! that extends the crane's with a translation coordinate): the generated four-coordinate
//! B(q) against an independent numeric oracle (the reference crane of `tests/common`
//! carried by the platform, Jacobians by central differences), ∂B/∂q against differences
//! of the generated B, the gravity force against differences of the generated potential
//! and the potential against the oracle's, the tip against the oracle's, and the crane's
//! 3×3 block against the fixed-base crane's B at any heave, in both configurations and in
//! the parametric code.

mod common;

use nalgebra::{DMatrix, Matrix3, Vector3};

use knuckle::kinematics::registry::{spec, AnyKinematics, SpecEntry, Variant};

const SEA: &str = "knuckle_boom_heave";
/// Coordinates: heave, then the crane's three.
const N: usize = 4;

fn sea() -> &'static SpecEntry {
    spec(SEA).expect("the heave spec is linked")
}

fn evaluate(entry: &SpecEntry, variant: Variant, q: &[f64]) -> AnyKinematics {
    (entry.evaluate_any)(variant, q).expect("a pose and a configuration of the spec").expect("a regular pose")
}

/// A configuration's value of `name` in the heave spec.
fn value(config: &str, name: &str) -> f64 {
    let info = sea().info;
    info.configuration(config).unwrap().values[info.parameter_index(name).unwrap()]
}

/// The platform's origin at pose `q` (its axes stay the earth's).
fn platform(q: &[f64; N]) -> Vector3<f64> {
    Vector3::new(0.0, 0.0, q[0])
}

/// Every body (mass, centre of mass, orientation, inertia in its axes) and point mass
/// (mass, position) of the oracle at pose `q` in the earth frame: the platform's hull, then
/// the reference crane's five bodies and three point masses carried by the platform.
#[allow(clippy::type_complexity)]
fn oracle_bodies(
    config: &str,
    q: &[f64; N],
) -> (Vec<(f64, Vector3<f64>, Matrix3<f64>, Matrix3<f64>)>, Vec<(f64, Vector3<f64>)>) {
    let crane = common::Params::configuration(config).crane();
    let o = platform(q);
    let v = |n: &str| value(config, n);
    let mount = Vector3::new(v("x_mount"), v("y_mount"), v("z_mount"));
    let (bs, pms) = common::bodies(&crane, &[q[1], q[2], q[3]]);
    let mut out = vec![(
        v("m_platform"),
        o + Vector3::new(v("xg_platform"), v("yg_platform"), v("zg_platform")),
        Matrix3::identity(),
        Matrix3::from_diagonal(&Vector3::new(20.28, 344.33, 358.61)),
    )];
    out.extend(bs.iter().map(|b| (b.mass, o + mount + b.com, b.rot, b.inertia)));
    (out, pms.iter().map(|&(m, at)| (m, o + mount + at)).collect())
}

const H: f64 = 1e-6;

/// The oracle's B at `q`: Σ m J_vᵀJ_v + J_ωᵀ R I Rᵀ J_ω over the bodies, m J_vᵀJ_v over the
/// point masses, Jacobians by central differences; the crane's drive inertias (on its
/// link rates and its slew rate: the crane's own, so the fixed-base reference's).
fn oracle_mass_matrix(config: &str, q: &[f64; N]) -> DMatrix<f64> {
    let (bodies, points) = oracle_bodies(config, q);
    let shifted = |k: usize, h: f64| {
        let mut x = *q;
        x[k] += h;
        oracle_bodies(config, &x)
    };
    let (mut jv, mut jw) = (vec![DMatrix::zeros(3, N); bodies.len()], vec![DMatrix::zeros(3, N); bodies.len()]);
    let mut jp = vec![DMatrix::zeros(3, N); points.len()];
    for k in 0..N {
        let ((bp, pp), (bm, pm)) = (shifted(k, H), shifted(k, -H));
        for i in 0..bodies.len() {
            jv[i].set_column(k, &((bp[i].1 - bm[i].1) / (2.0 * H)));
            let w = (bp[i].2 - bm[i].2) / (2.0 * H) * bodies[i].2.transpose();
            jw[i].set_column(
                k,
                &(Vector3::new(w[(2, 1)] - w[(1, 2)], w[(0, 2)] - w[(2, 0)], w[(1, 0)] - w[(0, 1)]) / 2.0),
            );
        }
        for i in 0..points.len() {
            jp[i].set_column(k, &((pp[i].1 - pm[i].1) / (2.0 * H)));
        }
    }
    let mut b = DMatrix::zeros(N, N);
    for (i, (m, _, r, inertia)) in bodies.iter().enumerate() {
        let world = r * inertia * r.transpose();
        b += *m * jv[i].transpose() * &jv[i] + jw[i].transpose() * world * &jw[i];
    }
    for (i, (m, _)) in points.iter().enumerate() {
        b += *m * jp[i].transpose() * &jp[i];
    }
    // The crane's drive inertias, from the fixed-base reference: B_ref minus its bodies.
    let crane = common::Params::configuration(config).crane();
    let qc = [q[1], q[2], q[3]];
    let grads = common::link_length_gradients(&crane, &qc);
    let [lower, upper, slew] = crane.drive;
    let (g1, g2) = (grads.row(0).transpose(), grads.row(1).transpose());
    let drives = lower * g1 * g1.transpose() + upper * g2 * g2.transpose();
    for i in 0..3 {
        for j in 0..3 {
            b[(1 + i, 1 + j)] += drives[(i, j)];
        }
    }
    b[(1, 1)] += slew;
    b
}

/// Poses of the platform and the crane inside the long arm's ranges.
fn poses() -> Vec<[f64; N]> {
    let d = f64::to_radians;
    vec![[0.0, 0.0, d(60.0), d(-60.0)], [0.3, d(20.0), d(45.0), d(-80.0)], [-0.4, d(-135.0), d(80.0), d(-30.0)]]
}

fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1e-300)
}

#[test]
fn the_four_coordinate_mass_matrix_is_the_oracles() {
    for config in ["long", "short"] {
        for q in poses() {
            let k = evaluate(sea(), Variant::Folded(config), &q);
            let oracle = oracle_mass_matrix(config, &q);
            let err = relative(&k.mass_matrix, &oracle);
            assert!(err < 1e-8, "{config} at {q:?}: B off the oracle by {err:.1e} (relative)");
            // Symmetric, and free of the heave; its heave entry the whole mass.
            assert_eq!(k.mass_matrix, k.mass_matrix.transpose());
            let mut moved = q;
            moved[0] += 0.5;
            let err = relative(&evaluate(sea(), Variant::Folded(config), &moved).mass_matrix, &k.mass_matrix);
            assert!(err < 1e-13, "{config}: B depends on the heave ({err:.1e})");
            let (bodies, points) = oracle_bodies(config, &q);
            let total: f64 = bodies.iter().map(|b| b.0).sum::<f64>() + points.iter().map(|p| p.0).sum::<f64>();
            assert!(
                (k.mass_matrix[(0, 0)] - total).abs() < 1e-12 * total,
                "{config}: {} vs {total} kg",
                k.mass_matrix[(0, 0)]
            );
        }
    }
}

#[test]
fn the_cranes_block_is_the_fixed_base_cranes_mass_matrix_at_any_heave() {
    let fixed = spec("knuckle_boom").unwrap();
    for config in ["long", "short"] {
        for q in poses() {
            let k = evaluate(sea(), Variant::Folded(config), &q);
            let b = evaluate(fixed, Variant::Folded(config), &q[1..]).mass_matrix;
            let block = k.mass_matrix.view((1, 1), (3, 3)).into_owned();
            let err = relative(&block, &b);
            assert!(err < 1e-13, "{config} at {q:?}: the crane's block differs from B by {err:.1e}");
        }
    }
}

#[test]
fn the_derivatives_and_the_gravity_force_are_the_differences_of_b_and_v() {
    for config in ["long", "short"] {
        for q in poses() {
            let k = evaluate(sea(), Variant::Folded(config), &q);
            let scale = k.dmass_dq.iter().map(|d| d.amax()).fold(0.0, f64::max);
            for j in 0..N {
                let (mut qp, mut qm) = (q, q);
                qp[j] += 1e-6;
                qm[j] -= 1e-6;
                let (kp, km) =
                    (evaluate(sea(), Variant::Folded(config), &qp), evaluate(sea(), Variant::Folded(config), &qm));
                let fd = (&kp.mass_matrix - &km.mass_matrix) / 2e-6;
                let err = (&k.dmass_dq[j] - &fd).amax() / scale;
                assert!(
                    err < 1e-8,
                    "{config} at {q:?}: dB/dq{j} off the differences by {err:.1e} (of its largest entry)"
                );
                let dv = (kp.potential_energy - km.potential_energy) / 2e-6;
                let g = k.gravity[j];
                assert!((g + dv).abs() < 1e-7 * k.gravity.amax(), "{config}: tau_g[{j}] = {g}, -dV/dq = {}", -dv);
            }
            // V = g Σ m z of the oracle's bodies and point masses (the same zero level).
            let (bodies, points) = oracle_bodies(config, &q);
            let g = value(config, "g");
            let v: f64 = bodies.iter().map(|b| b.0 * g * b.1.z).sum::<f64>()
                + points.iter().map(|p| p.0 * g * p.1.z).sum::<f64>();
            assert!(
                (k.potential_energy - v).abs() < 1e-9 * v.abs().max(1.0),
                "{config}: V {} vs the oracle's {v}",
                k.potential_energy
            );
        }
    }
}

#[test]
fn the_tip_is_the_oracles_and_the_parametric_code_the_folded() {
    let info = sea().info;
    let tip = info.point_index("tip").unwrap();
    for config in ["long", "short"] {
        let values = info.configuration(config).unwrap().values;
        for q in poses() {
            let k = evaluate(sea(), Variant::Folded(config), &q);
            let crane = common::Params::configuration(config).crane();
            let mount = Vector3::new(value(config, "x_mount"), value(config, "y_mount"), value(config, "z_mount"));
            let at = platform(&q) + mount + common::geometry(&crane, &[q[1], q[2], q[3]]).pins[4];
            assert!((k.point_positions[tip] - at).amax() < 1e-12, "{config}: tip {} vs {at}", k.point_positions[tip]);
            let p = evaluate(sea(), Variant::Parametric(values), &q);
            assert!(relative(&p.mass_matrix, &k.mass_matrix) < 1e-12);
            for j in 0..N {
                assert!(relative(&p.dmass_dq[j], &k.dmass_dq[j]) < 1e-10, "dB/dq{j}");
            }
            assert!((&p.gravity - &k.gravity).amax() < 1e-10 * k.gravity.amax());
            assert!((&p.point_jacobians[tip] - &k.point_jacobians[tip]).amax() < 1e-12);
        }
    }
}

/// `knuckle kinematics` takes a translation in metres also in `--q-deg`, and says so.
#[test]
fn the_kinematics_command_takes_the_platforms_heave_in_metres() {
    let run = |json: bool| {
        let mut args = vec!["kinematics", "--spec", SEA, "--q-deg", "0.25,0,45,-57"];
        if json {
            args.push("--json");
        }
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle")).args(args).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let v: serde_json::Value = serde_json::from_str(&run(true)).unwrap();
    let q: Vec<f64> = v["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(q[0], 0.25, "metres as given");
    assert!((q[2] - 45f64.to_radians()).abs() < 1e-15);
    assert_eq!(v["coordinate_units"], serde_json::json!(["m", "rad", "rad", "rad"]));
    let text = run(false);
    assert!(text.contains("heave    =   0.250000 m") && text.contains("theta2   =    45.0000 deg"), "{text}");
}
