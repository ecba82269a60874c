//! An independent numeric model of the knuckle-boom crane (the reference model of
//! `kinematics-spec/knuckle_boom.toml`, written out by hand with nalgebra frames), used
//! as the oracle of the tests and as the numeric baseline of the benchmarks.
//! Nothing here comes from the generated code except the parameter values.

#![allow(dead_code)]

use nalgebra::{Matrix3, Rotation3, SMatrix, Vector3};

use knuckle::kinematics::SpecInfo;
use knuckle::specs::knuckle_boom;

/// The crane's parameters, by appendix E.1 name.
#[derive(Debug, Clone)]
pub struct Params(pub Vec<f64>);

impl Params {
    /// Values of a configuration of the knuckle_boom spec.
    pub fn configuration(name: &str) -> Params {
        Params(knuckle_boom::SPEC.configuration(name).expect("configuration").values.to_vec())
    }
    /// A parameter by name.
    pub fn get(&self, name: &str) -> f64 {
        self.0[spec().parameter_index(name).unwrap_or_else(|| panic!("parameter {name}"))]
    }
}

pub fn spec() -> &'static SpecInfo {
    &knuckle_boom::SPEC
}

/// How the reference builds Jacobians.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Jacobians {
    /// Central finite differences of positions and rotation matrices (test oracle).
    FiniteDifference,
    /// Analytic cross products e × r and the link's line kinematics (bench baseline).
    Analytic,
}

/// Everything the reference computes at one pose.
pub struct Geometry {
    /// Frame rotations: base, lower arm, upper arm.
    pub r: [Rotation3<f64>; 3],
    /// Joint origins: base, lower arm joint, upper arm joint.
    pub o: [Vector3<f64>; 3],
    /// Points: lower base pin, lower top pin, upper base pin, upper top pin, tip.
    pub pins: [Vector3<f64>; 5],
}

pub fn geometry(p: &Params, q: &[f64; 3]) -> Geometry {
    let r1 = Rotation3::from_axis_angle(&Vector3::z_axis(), q[0]);
    let r2 = r1 * Rotation3::from_axis_angle(&Vector3::x_axis(), q[1]);
    let r3 = r2 * Rotation3::from_axis_angle(&Vector3::x_axis(), q[2]);
    let o1 = Vector3::zeros();
    let o2 = o1 + r1 * Vector3::new(0.0, 0.0, p.get("h"));
    let o3 = o2 + r2 * Vector3::new(0.0, p.get("L1"), 0.0);
    let pins = [
        r1 * Vector3::new(0.0, p.get("a"), 0.0),
        o2 + r2 * Vector3::new(0.0, p.get("b"), -p.get("u")),
        o2 + r2 * Vector3::new(0.0, p.get("w"), -p.get("r")),
        o3 + r3 * Vector3::new(0.0, p.get("c"), -p.get("s")),
        o3 + r3 * Vector3::new(0.0, p.get("L2"), 0.0),
    ];
    Geometry { r: [r1, r2, r3], o: [o1, o2, o3], pins }
}

/// A rigid body's state at a pose: centre of mass, orientation.
struct BodyPose {
    mass: f64,
    com: Vector3<f64>,
    rot: Matrix3<f64>,
    inertia: Matrix3<f64>,
}

/// All bodies (base, arms, two actuator housings) and point masses at a pose.
fn bodies(p: &Params, q: &[f64; 3]) -> (Vec<BodyPose>, Vec<(f64, Vector3<f64>)>) {
    let g = geometry(p, q);
    let diag = |x: f64, z: f64| Matrix3::from_diagonal(&Vector3::new(x, 0.0, z));
    let mut out = vec![
        BodyPose {
            mass: p.get("m1"),
            com: g.r[0] * Vector3::new(p.get("Xcm1"), p.get("Ycm1"), 0.0),
            rot: *g.r[0].matrix(),
            inertia: diag(0.0, p.get("I_1z")),
        },
        BodyPose {
            mass: p.get("m2"),
            com: g.o[1] + g.r[1] * Vector3::new(0.0, p.get("k"), 0.0),
            rot: *g.r[1].matrix(),
            inertia: diag(p.get("I_2x"), p.get("I_2z")),
        },
        BodyPose {
            mass: p.get("m3"),
            com: g.o[2] + g.r[2] * Vector3::new(0.0, p.get("n"), 0.0),
            rot: *g.r[2].matrix(),
            inertia: diag(p.get("I_3x"), p.get("I_3z")),
        },
    ];
    // Housing hinged about the x axis of the frame of its base pin, aligned with the pin line.
    let housing = |base: Vector3<f64>, top: Vector3<f64>, frame: &Rotation3<f64>, m: f64, dist: f64, ix: f64, iz: f64| {
        let line = (top - base).normalize();
        let local = frame.inverse() * line;
        let ex = Vector3::x();
        let axes = Matrix3::from_columns(&[ex, local, ex.cross(&local)]);
        BodyPose { mass: m, com: base + dist * line, rot: frame.matrix() * axes, inertia: diag(ix, iz) }
    };
    out.push(housing(g.pins[0], g.pins[1], &g.r[0], p.get("m4"), p.get("p"), p.get("I_4x"), p.get("I_4z")));
    out.push(housing(g.pins[2], g.pins[3], &g.r[1], p.get("m5"), p.get("o"), p.get("I_5x"), p.get("I_5z")));
    let point_masses = vec![
        (p.get("n_lower") * p.get("MARN") + p.get("MassA1top"), g.pins[1]),
        (p.get("MARN"), g.pins[3]),
    ];
    (out, point_masses)
}

/// Link lengths ℓ₁ (lower) and ℓ₂ (upper).
pub fn link_lengths(p: &Params, q: &[f64; 3]) -> [f64; 2] {
    let g = geometry(p, q);
    [(g.pins[1] - g.pins[0]).norm(), (g.pins[3] - g.pins[2]).norm()]
}

/// Reflected drive inertias: lower link [kg], upper link [kg], slew [kg m²].
pub fn drive_inertias(p: &Params) -> [f64; 3] {
    let lead = (2.0 * std::f64::consts::PI / p.get("TSL")).powi(2);
    let lower = p.get("n_lower") * ((p.get("RE50RI") + p.get("LAGI")) * p.get("LAGR").powi(2) + p.get("TSI")) * lead;
    let upper = ((p.get("RE50RI") + p.get("UAGI")) * p.get("UAGR").powi(2) + p.get("TSI")) * lead;
    let ring = p.get("SRLGT") / p.get("SRSGT");
    let slew = (p.get("RE50RI") + p.get("BGI")) * (p.get("BGR") * ring).powi(2) + p.get("SRSGI") * ring.powi(2);
    [lower, upper, slew]
}

const H: f64 = 1e-6;

fn fd<const R: usize>(q: &[f64; 3], f: impl Fn(&[f64; 3]) -> SMatrix<f64, R, 1>) -> SMatrix<f64, R, 3> {
    let mut j = SMatrix::<f64, R, 3>::zeros();
    for k in 0..3 {
        let (mut qp, mut qm) = (*q, *q);
        qp[k] += H;
        qm[k] -= H;
        j.set_column(k, &((f(&qp) - f(&qm)) / (2.0 * H)));
    }
    j
}

fn skew_vector(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]) / 2.0
}

/// Gradients ∂ℓ/∂q of both links by finite differences.
pub fn link_length_gradients(p: &Params, q: &[f64; 3]) -> SMatrix<f64, 2, 3> {
    fd(q, |x| SMatrix::<f64, 2, 1>::from(link_lengths(p, x))).into_owned()
}

/// Linear and angular Jacobians (world axes) of every body, and linear Jacobians of the point masses.
fn jacobians(p: &Params, q: &[f64; 3], mode: Jacobians) -> (Vec<(SMatrix<f64, 3, 3>, SMatrix<f64, 3, 3>)>, Vec<SMatrix<f64, 3, 3>>) {
    let (bs, pms) = bodies(p, q);
    match mode {
        Jacobians::FiniteDifference => {
            let mut out = Vec::new();
            for (i, b) in bs.iter().enumerate() {
                let jv = fd(q, |x| bodies(p, x).0[i].com);
                let mut jw = SMatrix::<f64, 3, 3>::zeros();
                for k in 0..3 {
                    let (mut qp, mut qm) = (*q, *q);
                    qp[k] += H;
                    qm[k] -= H;
                    let dr = (bodies(p, &qp).0[i].rot - bodies(p, &qm).0[i].rot) / (2.0 * H);
                    jw.set_column(k, &skew_vector(&(dr * b.rot.transpose())));
                }
                out.push((jv, jw));
            }
            let pm = (0..pms.len()).map(|i| fd(q, |x| bodies(p, x).1[i].1)).collect();
            (out, pm)
        }
        Jacobians::Analytic => {
            let g = geometry(p, q);
            let e = [Vector3::z(), g.r[0] * Vector3::x(), g.r[1] * Vector3::x()];
            // Columns of a point fixed after joints 0..=last: e_k × (r − o_k).
            let point_jac = |r: Vector3<f64>, last: usize| {
                let mut j = SMatrix::<f64, 3, 3>::zeros();
                for k in 0..=last {
                    j.set_column(k, &e[k].cross(&(r - g.o[k])));
                }
                j
            };
            let rot_jac = |last: usize| {
                let mut j = SMatrix::<f64, 3, 3>::zeros();
                for k in 0..=last {
                    j.set_column(k, &e[k]);
                }
                j
            };
            let mut out = vec![
                (point_jac(bs[0].com, 0), rot_jac(0)),
                (point_jac(bs[1].com, 1), rot_jac(1)),
                (point_jac(bs[2].com, 2), rot_jac(2)),
            ];
            let pin_jacs = [point_jac(g.pins[0], 0), point_jac(g.pins[1], 1), point_jac(g.pins[2], 1), point_jac(g.pins[3], 2)];
            // A housing: com = A + d·u, u = (B − A)/ℓ; u̇ = (I − uuᵀ)(v_B − v_A)/ℓ; ω = ω_A + u × u̇.
            for (link, frame_last, dist) in [(0usize, 0usize, p.get("p")), (1, 1, p.get("o"))] {
                let (a, b) = (g.pins[2 * link], g.pins[2 * link + 1]);
                let (ja, jb) = (pin_jacs[2 * link], pin_jacs[2 * link + 1]);
                let l = (b - a).norm();
                let u = (b - a) / l;
                let proj = Matrix3::identity() - u * u.transpose();
                let du = proj * (jb - ja) / l;
                let jv = ja + dist * du;
                let mut jw = rot_jac(frame_last);
                for k in 0..3 {
                    let c = u.cross(&du.column(k).into_owned());
                    jw.set_column(k, &(jw.column(k) + c));
                }
                out.push((jv, jw));
            }
            (out, vec![pin_jacs[1], pin_jacs[3]])
        }
    }
}

/// B(q) of the reference model.
pub fn mass_matrix(p: &Params, q: &[f64; 3], mode: Jacobians) -> Matrix3<f64> {
    let (bs, pms) = bodies(p, q);
    let (jac, pm_jac) = jacobians(p, q, mode);
    let mut b = Matrix3::zeros();
    for (body, (jv, jw)) in bs.iter().zip(&jac) {
        let iw = body.rot * body.inertia * body.rot.transpose();
        b += body.mass * jv.transpose() * jv + jw.transpose() * iw * jw;
    }
    for ((m, _), jv) in pms.iter().zip(&pm_jac) {
        b += *m * jv.transpose() * jv;
    }
    let [lower, upper, slew] = drive_inertias(p);
    let grads = match mode {
        Jacobians::FiniteDifference => link_length_gradients(p, q),
        Jacobians::Analytic => {
            let g = geometry(p, q);
            let e = [Vector3::z(), g.r[0] * Vector3::x(), g.r[1] * Vector3::x()];
            let mut out = SMatrix::<f64, 2, 3>::zeros();
            for (j, (ia, ib, la, lb)) in [(0usize, 1usize, 0usize, 1usize), (2, 3, 1, 2)].into_iter().enumerate() {
                let u = (g.pins[ib] - g.pins[ia]).normalize();
                for k in 0..3 {
                    let va = if k <= la { e[k].cross(&(g.pins[ia] - g.o[k])) } else { Vector3::zeros() };
                    let vb = if k <= lb { e[k].cross(&(g.pins[ib] - g.o[k])) } else { Vector3::zeros() };
                    out[(j, k)] = u.dot(&(vb - va));
                }
            }
            out
        }
    };
    let (g1, g2) = (grads.row(0).transpose(), grads.row(1).transpose());
    b += lower * g1 * g1.transpose() + upper * g2 * g2.transpose();
    b[(0, 0)] += slew;
    b
}

/// ∂B/∂qₖ of the reference by central differences of B.
pub fn dmass_dq(p: &Params, q: &[f64; 3], mode: Jacobians) -> [Matrix3<f64>; 3] {
    let h = 1e-5;
    std::array::from_fn(|k| {
        let (mut qp, mut qm) = (*q, *q);
        qp[k] += h;
        qm[k] -= h;
        (mass_matrix(p, &qp, mode) - mass_matrix(p, &qm, mode)) / (2.0 * h)
    })
}

/// Potential energy of the crane's own masses [J].
pub fn potential(p: &Params, q: &[f64; 3]) -> f64 {
    let (bs, pms) = bodies(p, q);
    p.get("g") * (bs.iter().map(|b| b.mass * b.com.z).sum::<f64>() + pms.iter().map(|(m, r)| m * r.z).sum::<f64>())
}

/// Relative difference of two matrices in the max norm.
pub fn rel_err<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    (a - b).abs().max() / b.abs().max().max(1e-300)
}

/// A small deterministic generator (SplitMix64), so tests need no RNG crate state.
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
}
