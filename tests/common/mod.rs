//! An independent numeric model of the knuckle-boom crane (the reference model of
//! `kinematics-spec/knuckle_boom.toml`, written out by hand with nalgebra frames), used
//! as the oracle of the tests and as the numeric baseline of the benchmarks.
//! Nothing here comes from the generated code except the parameter values.

#![allow(dead_code)]
// Indices here are the matrix indices of the formulas they transcribe.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, Rotation3, SMatrix, Vector3};

use knuckle::kinematics::SpecInfo;
use knuckle::specs::knuckle_boom;

/// The crane's parameter values, in the spec's parameter order (appendix E.1 names).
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
    /// The values the reference model uses, looked up once by name.
    pub fn crane(&self) -> Crane {
        let lead = (2.0 * std::f64::consts::PI / self.get("TSL")).powi(2);
        let ring = self.get("SRLGT") / self.get("SRSGT");
        let n_lower = self.get("n_lower");
        Crane {
            h: self.get("h"),
            l1: self.get("L1"),
            l2: self.get("L2"),
            a: self.get("a"),
            b: self.get("b"),
            u: self.get("u"),
            w: self.get("w"),
            r: self.get("r"),
            c: self.get("c"),
            s: self.get("s"),
            k: self.get("k"),
            n: self.get("n"),
            o: self.get("o"),
            p: self.get("p"),
            xcm1: self.get("Xcm1"),
            ycm1: self.get("Ycm1"),
            m: [self.get("m1"), self.get("m2"), self.get("m3"), self.get("m4"), self.get("m5")],
            ix: [0.0, self.get("I_2x"), self.get("I_3x"), self.get("I_4x"), self.get("I_5x")],
            iz: [self.get("I_1z"), self.get("I_2z"), self.get("I_3z"), self.get("I_4z"), self.get("I_5z")],
            point_masses: [n_lower * self.get("MARN") + self.get("MassA1top"), self.get("MARN"), self.get("m0")],
            g: self.get("g"),
            n_lower,
            drive: [
                n_lower * ((self.get("RE50RI") + self.get("LAGI")) * self.get("LAGR").powi(2) + self.get("TSI")) * lead,
                ((self.get("RE50RI") + self.get("UAGI")) * self.get("UAGR").powi(2) + self.get("TSI")) * lead,
                (self.get("RE50RI") + self.get("BGI")) * (self.get("BGR") * ring).powi(2)
                    + self.get("SRSGI") * ring.powi(2),
            ],
        }
    }
}

/// The reference model's values [SI], resolved from [`Params`] by name.
#[derive(Debug, Clone)]
pub struct Crane {
    pub h: f64,
    pub l1: f64,
    pub l2: f64,
    pub a: f64,
    pub b: f64,
    pub u: f64,
    pub w: f64,
    pub r: f64,
    pub c: f64,
    pub s: f64,
    pub k: f64,
    pub n: f64,
    pub o: f64,
    pub p: f64,
    pub xcm1: f64,
    pub ycm1: f64,
    /// Masses m1..m5: base, lower arm, upper arm, lower housing, upper housing.
    pub m: [f64; 5],
    /// Inertias about the body x axes (the base has none).
    pub ix: [f64; 5],
    /// Inertias about the body z axes.
    pub iz: [f64; 5],
    /// Point masses at the lower and the upper actuator's top pin, and the load m0 at the tip.
    pub point_masses: [f64; 3],
    pub g: f64,
    pub n_lower: f64,
    /// Reflected drive inertias: lower link [kg], upper link [kg], slew [kg m²].
    pub drive: [f64; 3],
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

pub fn geometry(p: &Crane, q: &[f64; 3]) -> Geometry {
    let r1 = Rotation3::from_axis_angle(&Vector3::z_axis(), q[0]);
    let r2 = r1 * Rotation3::from_axis_angle(&Vector3::x_axis(), q[1]);
    let r3 = r2 * Rotation3::from_axis_angle(&Vector3::x_axis(), q[2]);
    let o1 = Vector3::zeros();
    let o2 = o1 + r1 * Vector3::new(0.0, 0.0, p.h);
    let o3 = o2 + r2 * Vector3::new(0.0, p.l1, 0.0);
    let pins = [
        r1 * Vector3::new(0.0, p.a, 0.0),
        o2 + r2 * Vector3::new(0.0, p.b, -p.u),
        o2 + r2 * Vector3::new(0.0, p.w, -p.r),
        o3 + r3 * Vector3::new(0.0, p.c, -p.s),
        o3 + r3 * Vector3::new(0.0, p.l2, 0.0),
    ];
    Geometry { r: [r1, r2, r3], o: [o1, o2, o3], pins }
}

/// A rigid body's state at a pose: centre of mass, orientation.
#[derive(Clone, Copy)]
pub struct BodyPose {
    /// Mass [kg].
    pub mass: f64,
    /// Centre of mass [m].
    pub com: Vector3<f64>,
    /// Orientation of the body's axes.
    pub rot: Matrix3<f64>,
    /// Inertia about the centre of mass in the body's axes [kg m²].
    pub inertia: Matrix3<f64>,
}

/// All bodies (base, arms, two actuator housings) and point masses at a pose.
pub fn bodies(p: &Crane, q: &[f64; 3]) -> ([BodyPose; 5], [(f64, Vector3<f64>); 3]) {
    let g = geometry(p, q);
    let diag = |i: usize| Matrix3::from_diagonal(&Vector3::new(p.ix[i], 0.0, p.iz[i]));
    // Housing hinged about the x axis of the frame of its base pin, aligned with the pin line.
    let housing = |i: usize, base: Vector3<f64>, top: Vector3<f64>, frame: &Rotation3<f64>, dist: f64| {
        let line = (top - base).normalize();
        let local = frame.inverse() * line;
        let ex = Vector3::x();
        let axes = Matrix3::from_columns(&[ex, local, ex.cross(&local)]);
        BodyPose { mass: p.m[i], com: base + dist * line, rot: frame.matrix() * axes, inertia: diag(i) }
    };
    let out = [
        BodyPose {
            mass: p.m[0],
            com: g.r[0] * Vector3::new(p.xcm1, p.ycm1, 0.0),
            rot: *g.r[0].matrix(),
            inertia: diag(0),
        },
        BodyPose {
            mass: p.m[1],
            com: g.o[1] + g.r[1] * Vector3::new(0.0, p.k, 0.0),
            rot: *g.r[1].matrix(),
            inertia: diag(1),
        },
        BodyPose {
            mass: p.m[2],
            com: g.o[2] + g.r[2] * Vector3::new(0.0, p.n, 0.0),
            rot: *g.r[2].matrix(),
            inertia: diag(2),
        },
        housing(3, g.pins[0], g.pins[1], &g.r[0], p.p),
        housing(4, g.pins[2], g.pins[3], &g.r[1], p.o),
    ];
    (out, [(p.point_masses[0], g.pins[1]), (p.point_masses[1], g.pins[3]), (p.point_masses[2], g.pins[4])])
}

/// Link lengths ℓ₁ (lower) and ℓ₂ (upper).
pub fn link_lengths(p: &Crane, q: &[f64; 3]) -> [f64; 2] {
    let g = geometry(p, q);
    [(g.pins[1] - g.pins[0]).norm(), (g.pins[3] - g.pins[2]).norm()]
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
pub fn link_length_gradients(p: &Crane, q: &[f64; 3]) -> SMatrix<f64, 2, 3> {
    fd(q, |x| SMatrix::<f64, 2, 1>::from(link_lengths(p, x)))
}

/// Linear and angular Jacobians (world axes) of every body and analytic Jacobians of the
/// five points, e_k × (r − o_k) for the joints k the point moves with.
struct Analytic {
    bodies: [(SMatrix<f64, 3, 3>, SMatrix<f64, 3, 3>); 5],
    pins: [SMatrix<f64, 3, 3>; 5],
    link_gradients: SMatrix<f64, 2, 3>,
}

fn analytic(p: &Crane, g: &Geometry, bs: &[BodyPose; 5]) -> Analytic {
    let e = [Vector3::z(), g.r[0] * Vector3::x(), g.r[1] * Vector3::x()];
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
    let pins = [
        point_jac(g.pins[0], 0),
        point_jac(g.pins[1], 1),
        point_jac(g.pins[2], 1),
        point_jac(g.pins[3], 2),
        point_jac(g.pins[4], 2),
    ];
    let mut link_gradients = SMatrix::<f64, 2, 3>::zeros();
    // A housing: com = A + d·u, u = (B − A)/ℓ; u̇ = (I − uuᵀ)(v_B − v_A)/ℓ; ℓ̇ = u·(v_B − v_A).
    let mut housing = |link: usize, frame_last: usize, dist: f64| {
        let (a, b) = (g.pins[2 * link], g.pins[2 * link + 1]);
        let (ja, jb) = (pins[2 * link], pins[2 * link + 1]);
        let l = (b - a).norm();
        let u = (b - a) / l;
        link_gradients.set_row(link, &(u.transpose() * (jb - ja)));
        let proj = Matrix3::identity() - u * u.transpose();
        let du = proj * (jb - ja) / l;
        let jv = ja + dist * du;
        // The housing turns with its hinge frame plus the line's rate about the hinge
        // axis: δ̇ e_h = u × (u̇ − ω_frame × u), since u ⟂ e_h.
        let mut jw = rot_jac(frame_last);
        for k in 0..3 {
            let w = jw.column(k).into_owned();
            let relative = du.column(k) - w.cross(&u);
            jw.set_column(k, &(w + u.cross(&relative)));
        }
        (jv, jw)
    };
    let lower = housing(0, 0, p.p);
    let upper = housing(1, 1, p.o);
    let bodies = [
        (point_jac(bs[0].com, 0), rot_jac(0)),
        (point_jac(bs[1].com, 1), rot_jac(1)),
        (point_jac(bs[2].com, 2), rot_jac(2)),
        lower,
        upper,
    ];
    Analytic { bodies, pins, link_gradients }
}

/// Linear and angular Jacobians (world axes) of every body, linear Jacobians of the point
/// masses, and the link-length gradients.
#[allow(clippy::type_complexity)]
fn jacobians(
    p: &Crane,
    q: &[f64; 3],
    mode: Jacobians,
) -> ([(SMatrix<f64, 3, 3>, SMatrix<f64, 3, 3>); 5], [SMatrix<f64, 3, 3>; 3], SMatrix<f64, 2, 3>) {
    let (bs, _) = bodies(p, q);
    match mode {
        Jacobians::FiniteDifference => {
            let out = std::array::from_fn(|i| {
                let jv = fd(q, |x| bodies(p, x).0[i].com);
                let mut jw = SMatrix::<f64, 3, 3>::zeros();
                for k in 0..3 {
                    let (mut qp, mut qm) = (*q, *q);
                    qp[k] += H;
                    qm[k] -= H;
                    let dr = (bodies(p, &qp).0[i].rot - bodies(p, &qm).0[i].rot) / (2.0 * H);
                    jw.set_column(k, &skew_vector(&(dr * bs[i].rot.transpose())));
                }
                (jv, jw)
            });
            let pm = std::array::from_fn(|i| fd(q, |x| bodies(p, x).1[i].1));
            (out, pm, link_length_gradients(p, q))
        }
        Jacobians::Analytic => {
            let a = analytic(p, &geometry(p, q), &bs);
            (a.bodies, [a.pins[1], a.pins[3], a.pins[4]], a.link_gradients)
        }
    }
}

/// B(q) of the reference model.
pub fn mass_matrix(p: &Crane, q: &[f64; 3], mode: Jacobians) -> Matrix3<f64> {
    let (bs, pms) = bodies(p, q);
    let (jac, pm_jac, grads) = jacobians(p, q, mode);
    let mut b = Matrix3::zeros();
    for (body, (jv, jw)) in bs.iter().zip(&jac) {
        let iw = body.rot * body.inertia * body.rot.transpose();
        b += body.mass * jv.transpose() * jv + jw.transpose() * iw * jw;
    }
    for ((m, _), jv) in pms.iter().zip(&pm_jac) {
        b += *m * jv.transpose() * jv;
    }
    let [lower, upper, slew] = p.drive;
    let (g1, g2) = (grads.row(0).transpose(), grads.row(1).transpose());
    b += lower * g1 * g1.transpose() + upper * g2 * g2.transpose();
    b[(0, 0)] += slew;
    b
}

/// ∂B/∂qₖ of the reference by central differences of B.
pub fn dmass_dq(p: &Crane, q: &[f64; 3], mode: Jacobians) -> [Matrix3<f64>; 3] {
    let h = 1e-5;
    std::array::from_fn(|k| {
        let (mut qp, mut qm) = (*q, *q);
        qp[k] += h;
        qm[k] -= h;
        (mass_matrix(p, &qp, mode) - mass_matrix(p, &qm, mode)) / (2.0 * h)
    })
}

/// Potential energy of the crane's own masses [J].
pub fn potential(p: &Crane, q: &[f64; 3]) -> f64 {
    let (bs, pms) = bodies(p, q);
    p.g * (bs.iter().map(|b| b.mass * b.com.z).sum::<f64>() + pms.iter().map(|(m, r)| m * r.z).sum::<f64>())
}

/// What the numeric baseline computes at a pose: the same set as the generated fused
/// evaluation (B, ∂B/∂q, gravity, link lengths and gradients, tip and its Jacobian).
pub struct Baseline {
    pub mass_matrix: Matrix3<f64>,
    pub dmass_dq: [Matrix3<f64>; 3],
    pub gravity: Vector3<f64>,
    pub link_lengths: [f64; 2],
    pub link_length_gradients: SMatrix<f64, 2, 3>,
    pub tip: Vector3<f64>,
    pub tip_jacobian: Matrix3<f64>,
}

/// The numeric baseline of the benchmarks: nalgebra frames, analytic cross-product
/// Jacobians, gravity as −Σ m g J_vᵀ e_z, ∂B/∂q by central differences of B.
pub fn baseline(p: &Crane, q: &[f64; 3]) -> Baseline {
    let g = geometry(p, q);
    let (bs, pms) = bodies(p, q);
    let a = analytic(p, &g, &bs);
    let down = Vector3::new(0.0, 0.0, -p.g);
    let mut gravity = Vector3::zeros();
    for (body, (jv, _)) in bs.iter().zip(&a.bodies) {
        gravity += jv.transpose() * (body.mass * down);
    }
    for ((m, _), jv) in pms.iter().zip([a.pins[1], a.pins[3], a.pins[4]]) {
        gravity += jv.transpose() * (*m * down);
    }
    Baseline {
        mass_matrix: mass_matrix(p, q, Jacobians::Analytic),
        dmass_dq: dmass_dq(p, q, Jacobians::Analytic),
        gravity,
        link_lengths: [(g.pins[1] - g.pins[0]).norm(), (g.pins[3] - g.pins[2]).norm()],
        link_length_gradients: a.link_gradients,
        tip: g.pins[4],
        tip_jacobian: a.pins[4],
    }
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

/// The momentum matrix of the reference (6 × 3, world frame): linear momentum Σ m J_v
/// (rows 0-2) and angular momentum about the origin Σ (m c × J_v + R I Rᵀ J_ω) (rows 3-5)
/// per unit rate, from the finite-difference Jacobians; the drive inertias carry none.
pub fn momentum_matrix(p: &Crane, q: &[f64; 3]) -> SMatrix<f64, 6, 3> {
    let (bs, pms) = bodies(p, q);
    let (jac, pm_jac, _) = jacobians(p, q, Jacobians::FiniteDifference);
    let mut a = SMatrix::<f64, 6, 3>::zeros();
    let mut add = |m: f64, com: &Vector3<f64>, jv: &SMatrix<f64, 3, 3>, spin: SMatrix<f64, 3, 3>| {
        for k in 0..3 {
            let v = jv.column(k).into_owned();
            let lin = m * v;
            let ang = com.cross(&lin) + spin.column(k);
            for r in 0..3 {
                a[(r, k)] += lin[r];
                a[(r + 3, k)] += ang[r];
            }
        }
    };
    for (body, (jv, jw)) in bs.iter().zip(&jac) {
        let iw = body.rot * body.inertia * body.rot.transpose();
        add(body.mass, &body.com, jv, iw * jw);
    }
    for ((m, r), jv) in pms.iter().zip(&pm_jac) {
        add(*m, r, jv, SMatrix::zeros());
    }
    a
}

/// A mass \[kg\] and its world position \[m\].
pub type Placed = (f64, Vector3<f64>);

/// Every mass of the reference (bodies, then point masses) with its position.
pub fn masses(p: &Crane, q: &[f64; 3]) -> (Vec<Placed>, Vec<Placed>) {
    let (bs, pms) = bodies(p, q);
    (bs.iter().map(|b| (b.mass, b.com)).collect(), pms.to_vec())
}
