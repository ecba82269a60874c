//! The crane on a platform: on a heaving one (`kinematics-spec/knuckle_boom_heave.toml`,
//! four coordinates) and at sea (`kinematics-spec/knuckle_boom_at_sea.toml`, nine: surge,
//! sway, heave, roll, pitch, yaw, then the crane's three), specs that extend the crane's.
//! Against an independent numeric oracle (the reference crane of `tests/common` carried by
//! the platform's pose, Jacobians by central differences): the generated B(q) (1e-8
//! relative), the potential and the tip; ∂B/∂q against differences of the generated B
//! (1e-8 of its largest entry) and the gravity force against differences of the generated
//! potential; the crane's 3×3 block against the fixed-base crane's B at any platform pose;
//! the parametric code against the folded, in both configurations; B free of the
//! platform's position.

mod common;

use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};

use knuckle::kinematics::registry::{spec, AnyKinematics, SpecEntry, Variant};

/// A platform's rotation and origin.
type Pose = (Matrix3<f64>, Vector3<f64>);

/// A platform spec: its name, its number of coordinates, and its pose from the
/// platform's coordinates (the ones ahead of the crane's).
struct Platform {
    name: &'static str,
    n: usize,
    /// The platform's rotation and origin at pose `q`.
    pose: fn(&[f64]) -> Pose,
}

const HEAVE: Platform =
    Platform { name: "knuckle_boom_heave", n: 4, pose: |q| (Matrix3::identity(), Vector3::new(0.0, 0.0, q[0])) };

/// Rz(yaw) Ry(pitch) Rx(roll), the z-y-x sequence, and the origin (surge, sway, heave).
const AT_SEA: Platform = Platform {
    name: "knuckle_boom_at_sea",
    n: 9,
    pose: |q| {
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), q[5])
            * Rotation3::from_axis_angle(&Vector3::y_axis(), q[4])
            * Rotation3::from_axis_angle(&Vector3::x_axis(), q[3]);
        (*r.matrix(), Vector3::new(q[0], q[1], q[2]))
    },
};

impl Platform {
    fn entry(&self) -> &'static SpecEntry {
        spec(self.name).unwrap_or_else(|| panic!("{} is linked", self.name))
    }

    /// The index of θ1.
    fn crane(&self) -> usize {
        self.n - 3
    }

    fn evaluate(&self, variant: Variant, q: &[f64]) -> AnyKinematics {
        (self.entry().evaluate_any)(variant, q).expect("a pose and a configuration").expect("a regular pose")
    }

    /// A configuration's value of `name`.
    fn value(&self, config: &str, name: &str) -> f64 {
        let info = self.entry().info;
        info.configuration(config).unwrap().values[info.parameter_index(name).unwrap_or_else(|| panic!("{name}"))]
    }

    /// The hull's inertias: parameters of the spec, or (the heave spec) its numbers.
    fn hull_inertia(&self, config: &str) -> Vector3<f64> {
        match self.entry().info.parameter_index("Ixx_platform") {
            Some(_) => Vector3::new(
                self.value(config, "Ixx_platform"),
                self.value(config, "Iyy_platform"),
                self.value(config, "Izz_platform"),
            ),
            None => Vector3::new(20.28, 344.33, 358.61),
        }
    }

    /// Every body (mass, centre of mass, orientation, inertia in its axes) and point mass
    /// (mass, position) of the oracle at pose `q` in the earth frame: the hull, then the
    /// reference crane's five bodies and three point masses carried by the platform.
    #[allow(clippy::type_complexity)]
    fn bodies(
        &self,
        config: &str,
        q: &[f64],
    ) -> (Vec<(f64, Vector3<f64>, Matrix3<f64>, Matrix3<f64>)>, Vec<(f64, Vector3<f64>)>) {
        let crane = common::Params::configuration(config).crane();
        let (r, o) = (self.pose)(q);
        let v = |n: &str| self.value(config, n);
        let mount = Vector3::new(v("x_mount"), v("y_mount"), v("z_mount"));
        let c = self.crane();
        let (bs, pms) = common::bodies(&crane, &[q[c], q[c + 1], q[c + 2]]);
        let mut out = vec![(
            v("m_platform"),
            o + r * Vector3::new(v("xg_platform"), v("yg_platform"), v("zg_platform")),
            r,
            Matrix3::from_diagonal(&self.hull_inertia(config)),
        )];
        out.extend(bs.iter().map(|b| (b.mass, o + r * (mount + b.com), r * b.rot, b.inertia)));
        (out, pms.iter().map(|&(m, at)| (m, o + r * (mount + at))).collect())
    }

    /// The oracle's B at `q`: Σ m J_vᵀJ_v + J_ωᵀ R I Rᵀ J_ω over the bodies, m J_vᵀJ_v over
    /// the point masses, Jacobians by central differences; the crane's drive inertias on
    /// its link rates and its slew rate (the fixed-base reference's).
    fn mass_matrix(&self, config: &str, q: &[f64]) -> DMatrix<f64> {
        const H: f64 = 1e-6;
        let n = self.n;
        let (bodies, points) = self.bodies(config, q);
        let shifted = |k: usize, h: f64| {
            let mut x = q.to_vec();
            x[k] += h;
            self.bodies(config, &x)
        };
        let (mut jv, mut jw) = (vec![DMatrix::zeros(3, n); bodies.len()], vec![DMatrix::zeros(3, n); bodies.len()]);
        let mut jp = vec![DMatrix::zeros(3, n); points.len()];
        for k in 0..n {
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
        let mut b = DMatrix::zeros(n, n);
        for (i, (m, _, r, inertia)) in bodies.iter().enumerate() {
            b += *m * jv[i].transpose() * &jv[i] + jw[i].transpose() * (r * inertia * r.transpose()) * &jw[i];
        }
        for (i, (m, _)) in points.iter().enumerate() {
            b += *m * jp[i].transpose() * &jp[i];
        }
        let crane = common::Params::configuration(config).crane();
        let c = self.crane();
        let grads = common::link_length_gradients(&crane, &[q[c], q[c + 1], q[c + 2]]);
        let [lower, upper, slew] = crane.drive;
        let (g1, g2) = (grads.row(0).transpose(), grads.row(1).transpose());
        let drives = lower * g1 * g1.transpose() + upper * g2 * g2.transpose();
        for i in 0..3 {
            for j in 0..3 {
                b[(c + i, c + j)] += drives[(i, j)];
            }
        }
        b[(c, c)] += slew;
        b
    }

    /// Poses inside the long arm's ranges: the platform's coordinates, then the crane's.
    fn poses(&self) -> Vec<Vec<f64>> {
        let d = f64::to_radians;
        let crane = [[0.0, d(60.0), d(-60.0)], [d(20.0), d(45.0), d(-80.0)], [d(-135.0), d(80.0), d(-30.0)]];
        let base: [Vec<f64>; 3] = match self.n {
            4 => [vec![0.0], vec![0.3], vec![-0.4]],
            _ => [
                vec![0.0; 6],
                vec![0.3, -0.2, 0.05, d(4.0), d(-2.5), d(30.0)],
                vec![-1.0, 2.0, -0.1, d(-12.0), d(8.0), d(-100.0)],
            ],
        };
        base.iter().zip(crane).map(|(b, c)| b.iter().copied().chain(c).collect()).collect()
    }
}

fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1e-300)
}

#[test]
fn the_mass_matrix_is_the_oracles_and_free_of_the_platforms_position() {
    for p in [HEAVE, AT_SEA] {
        for config in ["long", "short"] {
            for q in p.poses() {
                let k = p.evaluate(Variant::Folded(config), &q);
                let err = relative(&k.mass_matrix, &p.mass_matrix(config, &q));
                assert!(err < 1e-8, "{} {config} at {q:?}: B off the oracle by {err:.1e} (relative)", p.name);
                assert_eq!(k.mass_matrix, k.mass_matrix.transpose());
                // The position moves nothing in B (the attitude does, the yaw included: B
                // is in the earth's axes).
                let mut moved = q.clone();
                let translations = if p.n == 9 { 3 } else { 1 };
                for (x, shift) in moved.iter_mut().zip([0.5, -2.0, 3.0]).take(translations) {
                    *x += shift;
                }
                let err = relative(&p.evaluate(Variant::Folded(config), &moved).mass_matrix, &k.mass_matrix);
                assert!(err < 1e-13, "{} {config}: B depends on the platform's position ({err:.1e})", p.name);
                // The translations' block is the whole mass.
                let (bodies, points) = p.bodies(config, &q);
                let total: f64 = bodies.iter().map(|b| b.0).sum::<f64>() + points.iter().map(|x| x.0).sum::<f64>();
                let heave = if p.n == 9 { 2 } else { 0 };
                let got = k.mass_matrix[(heave, heave)];
                assert!((got - total).abs() < 1e-12 * total, "{}: {got} vs {total} kg", p.name);
            }
        }
    }
}

#[test]
fn the_cranes_block_is_the_fixed_base_cranes_mass_matrix_at_any_platform_pose() {
    let fixed = spec("knuckle_boom").unwrap();
    for p in [HEAVE, AT_SEA] {
        for config in ["long", "short"] {
            for q in p.poses() {
                let k = p.evaluate(Variant::Folded(config), &q);
                let c = p.crane();
                let b = (fixed.evaluate_any)(Variant::Folded(config), &q[c..]).unwrap().unwrap().mass_matrix;
                let err = relative(&k.mass_matrix.view((c, c), (3, 3)).into_owned(), &b);
                assert!(err < 1e-13, "{} {config} at {q:?}: the crane's block differs from B by {err:.1e}", p.name);
            }
        }
    }
}

#[test]
fn the_derivatives_and_the_gravity_force_are_the_differences_of_b_and_v() {
    for p in [HEAVE, AT_SEA] {
        for config in ["long", "short"] {
            for q in p.poses() {
                let k = p.evaluate(Variant::Folded(config), &q);
                let scale = k.dmass_dq.iter().map(|d| d.amax()).fold(0.0, f64::max);
                for j in 0..p.n {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[j] += 1e-6;
                    qm[j] -= 1e-6;
                    let (kp, km) = (p.evaluate(Variant::Folded(config), &qp), p.evaluate(Variant::Folded(config), &qm));
                    let fd = (&kp.mass_matrix - &km.mass_matrix) / 2e-6;
                    let err = (&k.dmass_dq[j] - &fd).amax() / scale;
                    assert!(err < 1e-8, "{} {config} at {q:?}: dB/dq{j} off the differences by {err:.1e}", p.name);
                    let dv = (kp.potential_energy - km.potential_energy) / 2e-6;
                    let g = k.gravity[j];
                    assert!((g + dv).abs() < 1e-7 * k.gravity.amax(), "{}: tau_g[{j}] = {g}, -dV/dq = {}", p.name, -dv);
                }
                // V = g Σ m z of the oracle's bodies and point masses.
                let (bodies, points) = p.bodies(config, &q);
                let g = p.value(config, "g");
                let v = bodies.iter().map(|b| b.0 * g * b.1.z).sum::<f64>()
                    + points.iter().map(|x| x.0 * g * x.1.z).sum::<f64>();
                assert!(
                    (k.potential_energy - v).abs() < 1e-9 * v.abs().max(1.0),
                    "{}: V {} vs {v}",
                    p.name,
                    k.potential_energy
                );
            }
        }
    }
}

#[test]
fn the_tip_is_the_oracles_and_the_parametric_code_the_folded() {
    for p in [HEAVE, AT_SEA] {
        let info = p.entry().info;
        let tip = info.point_index("tip").unwrap();
        for config in ["long", "short"] {
            let values = info.configuration(config).unwrap().values;
            for q in p.poses() {
                let k = p.evaluate(Variant::Folded(config), &q);
                let crane = common::Params::configuration(config).crane();
                let (r, o) = (p.pose)(&q);
                let mount =
                    Vector3::new(p.value(config, "x_mount"), p.value(config, "y_mount"), p.value(config, "z_mount"));
                let c = p.crane();
                let at = o + r * (mount + common::geometry(&crane, &[q[c], q[c + 1], q[c + 2]]).pins[4]);
                assert!(
                    (k.point_positions[tip] - at).amax() < 1e-12,
                    "{}: tip {} vs {at}",
                    p.name,
                    k.point_positions[tip]
                );
                let par = p.evaluate(Variant::Parametric(values), &q);
                assert!(relative(&par.mass_matrix, &k.mass_matrix) < 1e-12);
                for j in 0..p.n {
                    assert!(
                        (&par.dmass_dq[j] - &k.dmass_dq[j]).amax() < 1e-10 * k.mass_matrix.amax(),
                        "{}: dB/dq{j}",
                        p.name
                    );
                }
                assert!((&par.gravity - &k.gravity).amax() < 1e-10 * k.gravity.amax());
                assert!((&par.point_jacobians[tip] - &k.point_jacobians[tip]).amax() < 1e-12);
            }
        }
    }
}

/// `knuckle kinematics` takes a translation in metres also in `--q-deg`, and says so.
#[test]
fn the_kinematics_command_takes_the_platforms_translations_in_metres() {
    let run = |spec: &str, pose: &str, json: bool| {
        let mut args = vec!["kinematics", "--spec", spec, "--q-deg", pose];
        if json {
            args.push("--json");
        }
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle")).args(args).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let v: serde_json::Value = serde_json::from_str(&run(HEAVE.name, "0.25,0,45,-57", true)).unwrap();
    let q: Vec<f64> = v["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(q[0], 0.25, "metres as given");
    assert!((q[2] - 45f64.to_radians()).abs() < 1e-15);
    assert_eq!(v["coordinate_units"], serde_json::json!(["m", "rad", "rad", "rad"]));
    let text = run(AT_SEA.name, "0.25,0,-0.1,5,0,0,0,45,-57", false);
    assert!(text.contains("surge    =   0.250000 m") && text.contains("roll     =     5.0000 deg"), "{text}");
}
