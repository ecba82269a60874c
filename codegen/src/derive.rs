//! Compiler phase 3: symbolic derivation with Symbolica.
//!
//! Every coordinate qₖ enters through two independent symbols sₖ = sin qₖ and
//! cₖ = cos qₖ, and every link length through a symbol ℓⱼ. Expressions are
//! polynomials in s, c and the parameters (with negative powers of ℓ), so
//! - the derivative is the chain rule `Dₖf = cₖ ∂f/∂sₖ − sₖ ∂f/∂cₖ + Σⱼ ∂f/∂ℓⱼ ∂ℓⱼ/∂qₖ`, with
//!   `∂ℓⱼ/∂qₖ = (dⱼ·Dₖdⱼ)/ℓⱼ` for the pin-to-pin vector dⱼ;
//! - `sin² + cos² = 1` is applied exactly by reducing every power sₖᵉ with e ≥ 2
//!   through sₖ² = 1 − cₖ², which gives each trigonometric polynomial one normal form:
//!   exact zeros vanish and B comes out free of a slew angle it does not depend on.
//!
//! B and ∂B/∂q are also derived in the **link form**: each link's unit vector
//! u = (cos ψ, sin ψ) in its hinge plane, its length rates ∂ℓ/∂qₖ, angle rates ∂ψ/∂qₖ
//! and their derivatives are symbols of their own ([`LinkQuantity`]), differentiated by
//! d cos ψ = −sin ψ dψ, d sin ψ = cos ψ dψ, and reduced with sin² ψ = 1 − cos² ψ. That
//! keeps |u| = 1 exact, where the normal form in λ = 1/ℓ cannot see it, and turns a
//! reflected drive inertia into m (∂ℓ/∂qᵢ)(∂ℓ/∂qⱼ). The emitter picks per entry.
//!
//! The model (thesis §4.1, eq. 2.16-2.19, with the actuator housing corrected as in
//! the seed notes): B(q) = Σ bodies (m J_vᵀJ_v + Ωᵀ I Ω) + Σ point masses m J_vᵀJ_v plus
//! the drive inertias, with Ω the angular Jacobian in body axes; τ_g = −∂V/∂q with
//! V = g Σ m z.

use symbolica::atom::{Atom, AtomCore, Symbol};
use symbolica::symbol;

use crate::error::{CodegenError, ErrorKind, SpecError};
use crate::expr::Expr;
use crate::model::{Axis, Configuration, DriveTarget, Model};

/// Which variant is being derived.
#[derive(Debug, Clone, Copy)]
pub enum Mode<'a> {
    /// Parameter values folded in as exact rationals.
    Folded(&'a Configuration),
    /// Parameters are run-time inputs.
    Parametric,
}

/// A derived quantity of the parametric variant: a non-polynomial parameter
/// expression computed in Rust before the symbolic part.
#[derive(Debug, Clone)]
pub struct DerivedQuantity {
    /// The expression in parameters.
    pub expr: Expr,
}

/// The inputs of the generated functions, in order.
#[derive(Debug, Clone)]
pub enum Input {
    /// sin qₖ.
    Sin(usize),
    /// cos qₖ.
    Cos(usize),
    /// A parameter, by index.
    Parameter(usize),
    /// A derived quantity, by index.
    Derived(usize),
    /// The inverse 1/ℓⱼ of a link length: every output is a polynomial in it, so the
    /// generated code divides once per link and multiplies for the powers.
    InverseLength(usize),
    /// A link quantity of [`Derivation::link_quantities`], by index.
    LinkQuantity(usize),
}

/// A quantity of one link that the link form of B treats as a variable of its own:
/// the components of the link's unit vector, its length and angle rates, and their
/// derivatives. Computed before the mass matrix from the sines, cosines and λ.
#[derive(Clone)]
pub struct LinkQuantity {
    /// Rust identifier of the value in the generated code.
    pub name: String,
    /// Its value in the stage 2 inputs (normal form).
    pub value: Atom,
    /// The symbol the link form uses for it.
    pub symbol: Atom,
    /// The fused evaluation's output that equals it, if any (length gradients and
    /// Hessians), by [`Layout`] index.
    pub output: Option<usize>,
}

/// Output of the derivation, ready to be optimised and emitted.
pub struct Derivation {
    /// Squared link lengths ℓⱼ² (stage 1, no ℓ inputs).
    pub length_squared: Vec<Atom>,
    /// Inputs of stage 1.
    pub stage1_inputs: Vec<Input>,
    /// The fused outputs (stage 2), in [`Layout`] order, in normal form.
    pub outputs: Vec<Atom>,
    /// B and ∂B/∂q (the first [`Layout::gravity`] outputs) as the unexpanded sums of
    /// products they were built as; exactly zero where the normal form is.
    pub structured_mass: Vec<Atom>,
    /// B and ∂B/∂q in the link form (normal form in the sines and cosines of coordinates
    /// and link angles, with the link quantities as variables); zero where the normal
    /// form is.
    pub link_mass: Vec<Atom>,
    /// The link form's sums of products as built, unexpanded.
    pub link_structured_mass: Vec<Atom>,
    /// τ_g (n entries) and V in the link form.
    pub link_gravity: Vec<Atom>,
    /// The link quantities the link forms use (exactly zero ones left out).
    pub link_quantities: Vec<LinkQuantity>,
    /// Inputs of stage 2 (stage 1 inputs followed by the link lengths).
    pub stage2_inputs: Vec<Input>,
    /// Atoms of the stage 2 inputs.
    pub stage2_atoms: Vec<Atom>,
    /// Atoms of the stage 1 inputs.
    pub stage1_atoms: Vec<Atom>,
    /// Derived quantities (parametric variant only).
    pub derived: Vec<DerivedQuantity>,
    /// Number of the fused evaluation's outputs that are exactly zero.
    pub zero_outputs: usize,
    /// Number of the fused evaluation's outputs (the momentum block follows them).
    pub fused_outputs: usize,
    /// Cumulative wall time after each derivation step \[s\].
    pub profile: Vec<(String, f64)>,
}

/// Offsets of each block in [`Derivation::outputs`].
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    /// Coordinates.
    pub n: usize,
    /// Links.
    pub links: usize,
    /// Points.
    pub points: usize,
}

impl Layout {
    /// Entries of one upper triangle.
    pub fn tri(&self) -> usize {
        self.n * (self.n + 1) / 2
    }
    /// Index of (i, j), i ≤ j, within an upper triangle.
    pub fn tri_index(&self, i: usize, j: usize) -> usize {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        i * self.n - i * (i + 1) / 2 + j
    }
    /// Start of B.
    pub fn mass(&self) -> usize {
        0
    }
    /// Start of ∂B/∂qₖ.
    pub fn dmass(&self, k: usize) -> usize {
        self.tri() * (1 + k)
    }
    /// Start of the gravity force.
    pub fn gravity(&self) -> usize {
        self.tri() * (1 + self.n)
    }
    /// Start of the link length gradients (row-major links × n).
    pub fn length_gradients(&self) -> usize {
        self.gravity() + self.n
    }
    /// Start of point `p`: position (3) then Jacobian (3 × n, row-major).
    pub fn point(&self, p: usize) -> usize {
        self.length_gradients() + self.links * self.n + p * 3 * (1 + self.n)
    }
    /// The potential energy of gravity.
    pub fn potential(&self) -> usize {
        self.point(self.points)
    }
    /// The first mass moment Σ m r (3, world frame).
    pub fn mass_moment(&self) -> usize {
        self.potential() + 1
    }
    /// The total mass Σ m.
    pub fn total_mass(&self) -> usize {
        self.mass_moment() + 3
    }
    /// Start of the Hessian of link `j`'s length (upper triangle).
    pub fn length_hessian(&self, j: usize) -> usize {
        self.total_mass() + 1 + j * self.tri()
    }
    /// Start of the momentum matrix A (6 × n, row-major): the crane's linear momentum
    /// (rows 0-2, = ∂(Σ m r)/∂q) and its angular momentum about the world origin (rows
    /// 3-5) per unit rate of each coordinate, both world frame.
    pub fn momentum(&self) -> usize {
        self.length_hessian(self.links)
    }
    /// Start of ∂A/∂qₖ (6 × n, row-major).
    pub fn dmomentum(&self, k: usize) -> usize {
        self.momentum() + (1 + k) * 6 * self.n
    }
    /// Total number of outputs.
    pub fn len(&self) -> usize {
        self.dmomentum(self.n)
    }
    /// Whether there are no outputs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

type V3 = [Atom; 3];
type M3 = [[Atom; 3]; 3];

/// Exact rational of the shortest decimal that round-trips `v`.
pub fn rational(v: f64) -> Atom {
    if v == 0.0 {
        return Atom::num(0);
    }
    let text = format!("{:e}", v.abs());
    let (mant, exp) = text.split_once('e').expect("{:e} has an exponent");
    let mut exp: i32 = exp.parse().expect("exponent");
    let digits: String = match mant.split_once('.') {
        Some((a, b)) => {
            exp -= b.len() as i32;
            format!("{a}{b}")
        }
        None => mant.to_string(),
    };
    let num: i128 = digits.parse().expect("digits");
    let mut out = Atom::num(if v < 0.0 { -num } else { num });
    while exp != 0 {
        let step = exp.clamp(-30, 30);
        out = if step > 0 {
            out * Atom::num(10i128.pow(step as u32))
        } else {
            out * Atom::num((1, 10i128.pow((-step) as u32)))
        };
        exp -= step;
    }
    out
}

struct Deriver<'a> {
    model: &'a Model,
    mode: Mode<'a>,
    sin: Vec<Atom>,
    cos: Vec<Atom>,
    sin_sym: Vec<Symbol>,
    cos_sym: Vec<Symbol>,
    /// λⱼ = 1/ℓⱼ, the inverse link lengths: every quantity of a link is a polynomial in it.
    len: Vec<Atom>,
    len_sym: Vec<Symbol>,
    params: Vec<Atom>,
    derived: Vec<(String, DerivedQuantity, Atom)>,
    /// ∂ℓⱼ/∂qₖ in terms of λ.
    dlen: Vec<Vec<Atom>>,
    /// The link form's variables, per link (filled once the links are known).
    link_vars: Vec<LinkVars>,
    /// Prefix of this variant's symbols.
    prefix: String,
}

/// The link form's variables of one link: symbols, or exact zeros.
struct LinkVars {
    /// Components of the unit vector along the hinge frame's axes hinge+1 and hinge+2
    /// (cosine and sine of the link's angle ψ in the hinge plane).
    cos: Atom,
    sin: Atom,
    cos_sym: Option<Symbol>,
    sin_sym: Option<Symbol>,
    /// ∂ℓ/∂qₖ and ∂ψ/∂qₖ.
    length_rate: Vec<Atom>,
    angle_rate: Vec<Atom>,
    length_rate_sym: Vec<Option<Symbol>>,
    angle_rate_sym: Vec<Option<Symbol>>,
    /// ∂²ℓ/∂qᵢ∂qₖ and ∂²ψ/∂qᵢ∂qₖ.
    length_rate_d: Vec<Vec<Atom>>,
    angle_rate_d: Vec<Vec<Atom>>,
}

pub(crate) fn zero() -> Atom {
    Atom::num(0)
}

fn dot(a: &V3, b: &V3) -> Atom {
    &a[0] * &b[0] + &a[1] * &b[1] + &a[2] * &b[2]
}

fn cross(a: &V3, b: &V3) -> V3 {
    [&a[1] * &b[2] - &a[2] * &b[1], &a[2] * &b[0] - &a[0] * &b[2], &a[0] * &b[1] - &a[1] * &b[0]]
}

fn mat_vec(m: &M3, v: &V3) -> V3 {
    std::array::from_fn(|i| &m[i][0] * &v[0] + &m[i][1] * &v[1] + &m[i][2] * &v[2])
}

fn mat_t_vec(m: &M3, v: &V3) -> V3 {
    std::array::from_fn(|i| &m[0][i] * &v[0] + &m[1][i] * &v[1] + &m[2][i] * &v[2])
}

fn mat_mul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| &a[i][0] * &b[0][j] + &a[i][1] * &b[1][j] + &a[i][2] * &b[2][j]))
}

fn add(a: &V3, b: &V3) -> V3 {
    std::array::from_fn(|i| &a[i] + &b[i])
}

fn unit(axis: usize) -> V3 {
    std::array::from_fn(|i| Atom::num(i64::from(i == axis)))
}

fn identity() -> M3 {
    std::array::from_fn(unit)
}

/// Rotation about a principal axis with the given cosine and sine (eq. 4.7).
fn axis_rotation(axis: Axis, c: &Atom, s: &Atom) -> M3 {
    let (o, z) = (Atom::num(1), zero());
    match axis {
        Axis::X => [[o, z.clone(), z.clone()], [z.clone(), c.clone(), -s], [z, s.clone(), c.clone()]],
        Axis::Y => [[c.clone(), z.clone(), s.clone()], [z.clone(), o, z.clone()], [-s, z, c.clone()]],
        Axis::Z => [[c.clone(), -s, z.clone()], [s.clone(), c.clone(), z.clone()], [z.clone(), z, o]],
    }
}

/// A frame's pose in world and its angular Jacobian in world axes.
#[derive(Clone)]
struct Pose {
    origin: V3,
    rotation: M3,
    angular: Vec<V3>,
}

impl<'a> Deriver<'a> {
    fn new(model: &'a Model, mode: Mode<'a>) -> Self {
        let prefix = match mode {
            Mode::Folded(c) => format!("{}_{}", model.name, c.name),
            Mode::Parametric => format!("{}_parametric", model.name),
        };
        let sin_sym: Vec<Symbol> =
            model.coordinates.iter().map(|c| symbol!(&format!("{prefix}_sin_{}", c.name))).collect();
        let cos_sym: Vec<Symbol> =
            model.coordinates.iter().map(|c| symbol!(&format!("{prefix}_cos_{}", c.name))).collect();
        let len_sym: Vec<Symbol> =
            model.links.iter().map(|l| symbol!(&format!("{prefix}_inv_len_{}", l.name))).collect();
        let params = model.parameters.iter().map(|p| Atom::var(symbol!(&format!("{prefix}_par_{}", p.name)))).collect();
        Deriver {
            model,
            mode,
            sin: sin_sym.iter().map(|s| Atom::var(*s)).collect(),
            cos: cos_sym.iter().map(|s| Atom::var(*s)).collect(),
            len: len_sym.iter().map(|s| Atom::var(*s)).collect(),
            sin_sym,
            cos_sym,
            len_sym,
            params,
            derived: Vec::new(),
            dlen: Vec::new(),
            link_vars: Vec::new(),
            prefix,
        }
    }

    /// A parameter expression as an atom: a number (folded) or a polynomial in
    /// parameter symbols and derived quantities (parametric).
    fn quantity(&mut self, e: &Expr) -> Atom {
        match self.mode {
            Mode::Folded(cfg) => rational(cfg.eval(self.model, e)),
            Mode::Parametric => self.parametric(e),
        }
    }

    fn parametric(&mut self, e: &Expr) -> Atom {
        match e {
            Expr::Num(v) => rational(*v),
            Expr::Name(n) => self.params[self.model.parameter_index(n).expect("resolved")].clone(),
            Expr::Neg(a) => -self.parametric(a),
            Expr::Add(a, b) => self.parametric(a) + self.parametric(b),
            Expr::Sub(a, b) => self.parametric(a) - self.parametric(b),
            Expr::Mul(a, b) => self.parametric(a) * self.parametric(b),
            Expr::Div(a, b) => match b.constant() {
                Some(v) if v != 0.0 => self.parametric(a) * rational(v).pow(Atom::num(-1)),
                _ => self.derived_quantity(e),
            },
            Expr::Pow(a, b) => match b.constant() {
                Some(v) if v.fract() == 0.0 && (0.0..16.0).contains(&v) => self.parametric(a).pow(Atom::num(v as i64)),
                _ => self.derived_quantity(e),
            },
            Expr::Pi | Expr::Call(..) => self.derived_quantity(e),
        }
    }

    fn derived_quantity(&mut self, e: &Expr) -> Atom {
        let key = e.to_string();
        if let Some((_, _, a)) = self.derived.iter().find(|(k, _, _)| *k == key) {
            return a.clone();
        }
        let prefix = format!("{}_parametric", self.model.name);
        let a = Atom::var(symbol!(&format!("{prefix}_derived_{}", self.derived.len())));
        self.derived.push((key, DerivedQuantity { expr: e.clone() }, a.clone()));
        a
    }

    /// cos and sin of a constant angle.
    fn constant_trig(&mut self, e: &Expr) -> (Atom, Atom) {
        match self.mode {
            Mode::Folded(cfg) => {
                let v = cfg.eval(self.model, e);
                let quarter = v / std::f64::consts::FRAC_PI_2;
                if (quarter - quarter.round()).abs() < 1e-12 {
                    let k = (quarter.round() as i64).rem_euclid(4);
                    let (c, s) = [(1, 0), (0, 1), (-1, 0), (0, -1)][k as usize];
                    (Atom::num(c), Atom::num(s))
                } else {
                    (rational(v.cos()), rational(v.sin()))
                }
            }
            Mode::Parametric => (
                self.derived_quantity(&Expr::Call(crate::expr::Func::Cos, Box::new(e.clone()))),
                self.derived_quantity(&Expr::Call(crate::expr::Func::Sin, Box::new(e.clone()))),
            ),
        }
    }

    fn vec(&mut self, v: &[Expr; 3]) -> V3 {
        std::array::from_fn(|i| self.quantity(&v[i]))
    }

    fn mat(&mut self, m: &[[Expr; 3]; 3]) -> M3 {
        std::array::from_fn(|i| std::array::from_fn(|j| self.quantity(&m[i][j])))
    }

    /// Reduces with sₖ² = 1 − cₖ² to the normal form (expanded, sₖ degree ≤ 1).
    fn reduce(&self, f: &Atom) -> Atom {
        let pairs: Vec<(&Atom, &Atom)> = self.sin.iter().zip(&self.cos).collect();
        reduce_pairs(&f.expand(), &pairs)
    }

    /// The link form's reduction: also sin² ψⱼ = 1 − cos² ψⱼ for every link angle.
    fn reduce_link(&self, f: &Atom) -> Atom {
        let mut pairs: Vec<(&Atom, &Atom)> = self.sin.iter().zip(&self.cos).collect();
        for lv in &self.link_vars {
            if lv.sin_sym.is_some() && lv.cos_sym.is_some() {
                pairs.push((&lv.sin, &lv.cos));
            }
        }
        reduce_pairs(&f.expand(), &pairs)
    }

    /// Total derivative with respect to qₖ of an expression of the link form: the
    /// chain rule of [`Self::d`] plus d cos ψ = −sin ψ dψ, d sin ψ = cos ψ dψ and the
    /// derivatives of the rates. Expressions that already hold second derivatives of
    /// the rates are never differentiated (B is differentiated once).
    fn d_link(&self, f: &Atom, k: usize) -> Atom {
        let mut out = self.d(f, k);
        for lv in &self.link_vars {
            if let Some(c) = lv.cos_sym {
                let df = f.derivative(c);
                if !df.is_zero() {
                    out -= df * &lv.sin * &lv.angle_rate[k];
                }
            }
            if let Some(s) = lv.sin_sym {
                let df = f.derivative(s);
                if !df.is_zero() {
                    out += df * &lv.cos * &lv.angle_rate[k];
                }
            }
            for i in 0..lv.length_rate.len() {
                for (sym, rate_d) in
                    [(lv.length_rate_sym[i], &lv.length_rate_d), (lv.angle_rate_sym[i], &lv.angle_rate_d)]
                {
                    if let Some(sym) = sym {
                        let df = f.derivative(sym);
                        if !df.is_zero() {
                            out += df * &rate_d[i][k];
                        }
                    }
                }
            }
        }
        out
    }

    fn deriv(&self, f: &Atom, k: usize, link_form: bool) -> Atom {
        if link_form {
            self.d_link(f, k)
        } else {
            self.d(f, k)
        }
    }

    fn red(&self, f: &Atom, link_form: bool) -> Atom {
        if link_form {
            self.reduce_link(f)
        } else {
            self.reduce(f)
        }
    }

    /// Total derivative with respect to qₖ.
    fn d(&self, f: &Atom, k: usize) -> Atom {
        let mut out = &self.cos[k] * f.derivative(self.sin_sym[k]) - &self.sin[k] * f.derivative(self.cos_sym[k]);
        // Through λⱼ = 1/ℓⱼ: dλⱼ/dqₖ = −λⱼ² ∂ℓⱼ/∂qₖ.
        for (j, l) in self.len_sym.iter().enumerate() {
            if let Some(dl) = self.dlen.get(j) {
                let df = f.derivative(*l);
                if !df.is_zero() {
                    out -= df * self.len[j].pow(Atom::num(2)) * &dl[k];
                }
            }
        }
        out
    }

    fn dv(&self, v: &V3, k: usize) -> V3 {
        std::array::from_fn(|i| self.d(&v[i], k))
    }

    fn reduce_v(&self, v: &V3) -> V3 {
        std::array::from_fn(|i| self.reduce(&v[i]))
    }

    fn reduce_m(&self, m: &M3) -> M3 {
        std::array::from_fn(|i| std::array::from_fn(|j| self.reduce(&m[i][j])))
    }

    /// cos and sin of a rotation angle Σ kᵢ qᵢ + φ.
    fn angle_trig(&mut self, angle: &crate::model::Angle) -> (Atom, Atom) {
        let (mut c, mut s) = match &angle.constant {
            Some(e) => self.constant_trig(e),
            None => (Atom::num(1), zero()),
        };
        for &(i, k) in &angle.multiples {
            let (mut ck, mut sk) = (Atom::num(1), zero());
            for _ in 0..k.unsigned_abs() {
                let nc = &ck * &self.cos[i] - &sk * &self.sin[i];
                let ns = &sk * &self.cos[i] + &ck * &self.sin[i];
                ck = nc;
                sk = ns;
            }
            if k < 0 {
                sk = -sk;
            }
            let nc = &c * &ck - &s * &sk;
            let ns = &s * &ck + &c * &sk;
            c = nc;
            s = ns;
        }
        (c, s)
    }
}

/// Reduces an expanded `g` with s² = 1 − c² for every (s, c) pair.
fn reduce_pairs(g: &Atom, pairs: &[(&Atom, &Atom)]) -> Atom {
    let mut g = g.clone();
    for &(s, c) in pairs {
        if !has_power_ge2(&g, s) {
            continue;
        }
        let one_minus_c2 = Atom::num(1) - c.pow(Atom::num(2));
        let mut acc = zero();
        for (key, coeff) in g.coefficient_list::<u16>(std::slice::from_ref(s)) {
            let e = (0..64u16).find(|&e| key == s.pow(Atom::num(i64::from(e)))).expect("key is a power of s");
            let term = coeff * s.pow(Atom::num(i64::from(e % 2))) * one_minus_c2.pow(Atom::num(i64::from(e / 2)));
            acc += term;
        }
        g = acc.expand();
    }
    g
}

fn has_power_ge2(g: &Atom, s: &Atom) -> bool {
    g.coefficient_list::<u16>(std::slice::from_ref(s)).iter().any(|(k, _)| !(k.is_one() || k == s))
}

/// Derives every output of `model` in `mode`, phase by phase: frame poses, named points,
/// link geometry, the link form's variables, the energies, then the output blocks.
pub fn derive(model: &Model, mode: Mode) -> Result<Derivation, CodegenError> {
    let n = model.coordinates.len();
    let layout = Layout { n, links: model.links.len(), points: model.points.len() };
    let mut dv = Deriver::new(model, mode);
    let poses = frame_poses(&mut dv);
    let point_world = point_positions(&mut dv, &poses);
    let (link_d, length_squared) = link_geometry(&mut dv, &poses, &point_world)?;
    let (link_quantities, length_hessians) = link_variables(&mut dv, &link_d, layout);

    let mut profile = Profile::start();
    profile.mark("kinematics");
    let reference = reference_frame(&dv, &poses);
    let g = dv.quantity(&model.gravity);
    let energy = energies(&mut dv, &poses, &link_d, &point_world, &reference);
    profile.mark("bodies");
    let mut outputs = vec![zero(); layout.len()];
    let forms = mass_outputs(&dv, layout, &energy, &mut outputs, &mut profile);
    let link_gravity = gravity_outputs(&dv, layout, &energy, &g, &mut outputs);
    // ∂²ℓⱼ/∂qᵢ∂qₖ, for the centripetal part q̇ᵀ∇²ℓ q̇ of a link's acceleration.
    for (j, hessian) in length_hessians.into_iter().enumerate() {
        let at = layout.length_hessian(j);
        outputs[at..at + layout.tri()].clone_from_slice(&hessian);
    }
    for j in 0..layout.links {
        for k in 0..n {
            outputs[layout.length_gradients() + j * n + k] = dv.dlen[j][k].clone();
        }
    }
    profile.mark("gravity");
    point_outputs(&dv, layout, &point_world, &mut outputs);
    profile.mark("points");
    momentum_outputs(&dv, layout, &energy, &mut outputs);
    profile.mark("momentum");
    // The fused evaluation's outputs (the momentum function's are counted apart).
    let zero_outputs = outputs[..layout.momentum()].iter().filter(|o| o.is_zero()).count();
    let stages = stage_inputs(&dv, layout);

    Ok(Derivation {
        length_squared,
        stage1_inputs: stages.stage1_inputs,
        outputs,
        structured_mass: forms.structured,
        link_mass: forms.link,
        link_structured_mass: forms.link_structured,
        link_quantities,
        link_gravity,
        stage2_inputs: stages.stage2_inputs,
        stage2_atoms: stages.stage2_atoms,
        stage1_atoms: stages.stage1_atoms,
        derived: dv.derived.into_iter().map(|(_, d, _)| d).collect(),
        zero_outputs,
        fused_outputs: layout.momentum(),
        profile: profile.marks,
    })
}

/// Cumulative wall time after each derivation step.
struct Profile {
    clock: std::time::Instant,
    marks: Vec<(String, f64)>,
}

impl Profile {
    fn start() -> Self {
        Profile { clock: std::time::Instant::now(), marks: Vec::new() }
    }
    fn mark(&mut self, what: &str) {
        self.marks.push((what.to_string(), self.clock.elapsed().as_secs_f64()));
    }
}

/// Phase: every frame's pose and angular Jacobian, parents first.
fn frame_poses(dv: &mut Deriver) -> Vec<Pose> {
    let (model, n) = (dv.model, dv.model.coordinates.len());
    let mut poses: Vec<Pose> = Vec::new();
    for f in &model.frames {
        let parent = match f.parent {
            Some(p) => poses[p].clone(),
            None => Pose {
                origin: std::array::from_fn(|_| zero()),
                rotation: identity(),
                angular: vec![std::array::from_fn(|_| zero()); n],
            },
        };
        let offset = dv.vec(&f.offset);
        let origin = add(&parent.origin, &mat_vec(&parent.rotation, &offset));
        let (rotation, angular) = match &f.rotation {
            None => (parent.rotation.clone(), parent.angular.clone()),
            Some((axis, angle)) => {
                let (c, s) = dv.angle_trig(angle);
                let world_axis = mat_vec(&parent.rotation, &unit(axis.index()));
                let mut angular = parent.angular.clone();
                for &(i, k) in &angle.multiples {
                    angular[i] = std::array::from_fn(|r| &angular[i][r] + &world_axis[r] * Atom::num(k));
                }
                (mat_mul(&parent.rotation, &axis_rotation(*axis, &c, &s)), angular)
            }
        };
        poses.push(Pose {
            origin: dv.reduce_v(&origin),
            rotation: dv.reduce_m(&rotation),
            angular: angular.iter().map(|w| dv.reduce_v(w)).collect(),
        });
    }
    poses
}

/// Phase: the world position of every named point.
fn point_positions(dv: &mut Deriver, poses: &[Pose]) -> Vec<V3> {
    let model = dv.model;
    model
        .points
        .iter()
        .map(|p| {
            let at = dv.vec(&p.at);
            let pose = &poses[p.frame];
            dv.reduce_v(&add(&pose.origin, &mat_vec(&pose.rotation, &at)))
        })
        .collect()
}

/// Phase: each link's pin-to-pin vector in its hinge frame, its squared length and its
/// length gradient (into `dv.dlen`). A link whose pins leave the hinge plane is a spec
/// error.
fn link_geometry(dv: &mut Deriver, poses: &[Pose], point_world: &[V3]) -> Result<(Vec<V3>, Vec<Atom>), CodegenError> {
    let (model, n) = (dv.model, dv.model.coordinates.len());
    let mut link_d: Vec<V3> = Vec::new();
    let mut length_squared = Vec::new();
    for (j, l) in model.links.iter().enumerate() {
        let a = &poses[model.points[l.from].frame];
        let diff: V3 = std::array::from_fn(|i| &point_world[l.to][i] - &point_world[l.from][i]);
        let d = dv.reduce_v(&mat_t_vec(&a.rotation, &diff));
        if !d[l.hinge.index()].is_zero() {
            let frame = &model.frames[model.points[l.from].frame];
            return Err(SpecError {
                file: model.file.clone(),
                line: 0,
                entity: format!("link \"{}\"", l.name),
                kind: ErrorKind::LinkOffHingePlane {
                    from: model.points[l.from].name.clone(),
                    to: model.points[l.to].name.clone(),
                    axis: l.hinge.name().into(),
                    frame: frame.name.clone(),
                },
            }
            .into());
        }
        length_squared.push(dv.reduce(&dot(&d, &d)));
        let inv = dv.len[j].clone();
        let grads: Vec<Atom> = (0..n).map(|k| dv.reduce(&(dot(&d, &dv.dv(&d, k)) * &inv))).collect();
        dv.dlen.push(grads);
        link_d.push(d);
    }
    Ok((link_d, length_squared))
}

/// The link quantities of a variant: a symbol for each one that is not exactly zero.
struct LinkQuantities {
    prefix: String,
    list: Vec<LinkQuantity>,
}

impl LinkQuantities {
    /// The variable standing for `value` (zero, without a symbol, if it is exactly zero).
    fn add(&mut self, name: String, value: Atom, output: Option<usize>) -> (Atom, Option<Symbol>) {
        if value.is_zero() {
            return (zero(), None);
        }
        let sym = symbol!(&format!("{}_lq_{name}", self.prefix));
        let a = Atom::var(sym);
        self.list.push(LinkQuantity { name: format!("lq_{name}"), value, symbol: a.clone(), output });
        (a, Some(sym))
    }
}

/// Phase: the link form's variables of every link (into `dv.link_vars`): the unit
/// vector's components, the length and angle rates and their derivatives. Returns the
/// link quantities and each link's ∂²ℓ/∂q² (upper triangle), an output block too.
fn link_variables(dv: &mut Deriver, link_d: &[V3], layout: Layout) -> (Vec<LinkQuantity>, Vec<Vec<Atom>>) {
    let (model, n) = (dv.model, layout.n);
    let mut quantities = LinkQuantities { prefix: dv.prefix.clone(), list: Vec::new() };
    let mut length_hessians: Vec<Vec<Atom>> = Vec::new();
    for (j, l) in model.links.iter().enumerate() {
        let h = l.hinge.index();
        let d = &link_d[j];
        let inv = dv.len[j].clone();
        let (cos, cos_sym) = quantities.add(format!("{}_cos", l.name), dv.reduce(&(&d[(h + 1) % 3] * &inv)), None);
        let (sin, sin_sym) = quantities.add(format!("{}_sin", l.name), dv.reduce(&(&d[(h + 2) % 3] * &inv)), None);
        let coord = |k: usize| model.coordinates[k].name.as_str();
        let angle_values: Vec<Atom> =
            (0..n).map(|k| dv.reduce(&(cross(d, &dv.dv(d, k))[h].clone() * inv.pow(Atom::num(2))))).collect();
        let (mut length_rate, mut length_rate_sym, mut angle_rate, mut angle_rate_sym) =
            (vec![], vec![], vec![], vec![]);
        for (k, angle) in angle_values.iter().enumerate() {
            let (a, sy) = quantities.add(
                format!("{}_length_rate_{}", l.name, coord(k)),
                dv.dlen[j][k].clone(),
                Some(layout.length_gradients() + j * n + k),
            );
            length_rate.push(a);
            length_rate_sym.push(sy);
            let (a, sy) = quantities.add(format!("{}_angle_rate_{}", l.name, coord(k)), angle.clone(), None);
            angle_rate.push(a);
            angle_rate_sym.push(sy);
        }
        let mut length_rate_d = vec![vec![zero(); n]; n];
        let mut angle_rate_d = vec![vec![zero(); n]; n];
        let mut hessian = vec![zero(); layout.tri()];
        for i in 0..n {
            for k in i..n {
                hessian[layout.tri_index(i, k)] = dv.reduce(&dv.d(&dv.dlen[j][i], k));
                let (a, _) = quantities.add(
                    format!("{}_length_rate_{}_{}", l.name, coord(i), coord(k)),
                    hessian[layout.tri_index(i, k)].clone(),
                    Some(layout.length_hessian(j) + layout.tri_index(i, k)),
                );
                length_rate_d[i][k] = a.clone();
                length_rate_d[k][i] = a;
                let (a, _) = quantities.add(
                    format!("{}_angle_rate_{}_{}", l.name, coord(i), coord(k)),
                    dv.reduce(&dv.d(&angle_values[i], k)),
                    None,
                );
                angle_rate_d[i][k] = a.clone();
                angle_rate_d[k][i] = a;
            }
        }
        length_hessians.push(hessian);
        dv.link_vars.push(LinkVars {
            cos,
            sin,
            cos_sym,
            sin_sym,
            length_rate,
            angle_rate,
            length_rate_sym,
            angle_rate_sym,
            length_rate_d,
            angle_rate_d,
        });
    }
    (quantities.list, length_hessians)
}

/// The frame of the first root, whose axes the linear Jacobians are taken in.
fn reference_frame(dv: &Deriver, poses: &[Pose]) -> Reference {
    let n = dv.model.coordinates.len();
    match poses.first() {
        Some(root) => Reference {
            rotation: root.rotation.clone(),
            angular: root.angular.iter().map(|w| dv.reduce_v(&mat_t_vec(&root.rotation, w))).collect(),
        },
        None => Reference { rotation: identity(), angular: vec![std::array::from_fn(|_| zero()); n] },
    }
}

/// B's sums of products (upper triangles) and Σ m z, in the normal and the link form.
struct Energies {
    mass: Vec<Vec<Atom>>,
    mass_link: Vec<Vec<Atom>>,
    potential: Atom,
    potential_link: Atom,
    /// Σ m r (normal form only: an output, not differentiated).
    moment: V3,
    /// Σ m.
    total_mass: Atom,
    /// Angular momentum about the world origin per unit rate of each coordinate, Σ (m c ×
    /// ∂c/∂qₖ + R I ωₖ) (normal form only, world frame); the drive inertias' spin left out.
    angular: Vec<V3>,
}

impl Energies {
    /// Adds a body's terms, its m z to both forms, and its m r and m.
    fn add_both(&mut self, terms: &[Vec<Atom>], m: &Atom, com: &V3) {
        accumulate(&mut self.mass, terms);
        accumulate(&mut self.mass_link, terms);
        self.potential += m * &com[2];
        self.potential_link += m * &com[2];
        self.add_moment(m, com);
    }

    /// Adds a body's angular momentum columns: mass `m` at world `com`, rotation
    /// `rotation` (body to world), inertia `inertia` about its centre in body axes, and
    /// body-axes angular velocity columns `omega` (none for a point mass).
    fn add_angular(&mut self, dv: &Deriver, m: &Atom, com: &V3, rotation: &M3, inertia: &M3, omega: &[V3]) {
        for k in 0..self.angular.len() {
            let v: V3 = std::array::from_fn(|i| dv.d(&com[i], k));
            let mut column = cross(com, &v).map(|x| m * x);
            if let Some(w) = omega.get(k) {
                column = add(&column, &mat_vec(rotation, &mat_vec(inertia, w)));
            }
            for (a, c) in self.angular[k].iter_mut().zip(column) {
                *a += c;
            }
        }
    }

    /// Adds a mass `m` at `com` to Σ m r and Σ m.
    fn add_moment(&mut self, m: &Atom, com: &V3) {
        for (moment, x) in self.moment.iter_mut().zip(com) {
            *moment += m * x;
        }
        self.total_mass += m;
    }
}

/// Phase: Σ m J_vᵀ J_v + Ωᵀ I Ω (Ω in body axes) over bodies, links and point masses,
/// the reflected drive inertias, and Σ m z; the links in both forms.
fn energies(dv: &mut Deriver, poses: &[Pose], link_d: &[V3], point_world: &[V3], reference: &Reference) -> Energies {
    let (model, n) = (dv.model, dv.model.coordinates.len());
    let mut e = Energies {
        mass: vec![vec![zero(); n]; n],
        mass_link: vec![vec![zero(); n]; n],
        potential: zero(),
        potential_link: zero(),
        moment: [zero(), zero(), zero()],
        total_mass: zero(),
        angular: vec![[zero(), zero(), zero()]; n],
    };
    for b in &model.bodies {
        let pose = &poses[b.frame];
        let (m, com_local, inertia) = (dv.quantity(&b.mass), dv.vec(&b.com), dv.mat(&b.inertia));
        let com = dv.reduce_v(&add(&pose.origin, &mat_vec(&pose.rotation, &com_local)));
        let omega: Vec<V3> = pose.angular.iter().map(|w| dv.reduce_v(&mat_t_vec(&pose.rotation, w))).collect();
        // A rigid body holds no link quantity: both forms take the same terms.
        let terms = body_mass(dv, reference, &m, &com, &omega, &inertia, false);
        e.add_both(&terms, &m, &com);
        e.add_angular(dv, &m, &com, &pose.rotation, &inertia, &omega);
    }
    for j in 0..model.links.len() {
        link_energies(dv, &mut e, poses, link_d, reference, j);
    }
    for pm in &model.point_masses {
        let m = dv.quantity(&pm.mass);
        let com = point_world[pm.at].clone();
        let terms = body_mass(dv, reference, &m, &com, &[], &identity(), false);
        e.add_both(&terms, &m, &com);
        e.add_angular(dv, &m, &com, &identity(), &identity(), &[]);
    }
    for di in &model.drive_inertias {
        let inertia = dv.quantity(&di.inertia);
        match di.target {
            DriveTarget::Coordinate(c) => {
                e.mass[c][c] = &e.mass[c][c] + &inertia;
                e.mass_link[c][c] = &e.mass_link[c][c] + &inertia;
            }
            DriveTarget::Link(l) => {
                for i in 0..n {
                    for j in i..n {
                        e.mass[i][j] = &e.mass[i][j] + &inertia * &dv.dlen[l][i] * &dv.dlen[l][j];
                        let rates = &dv.link_vars[l].length_rate;
                        e.mass_link[i][j] = &e.mass_link[i][j] + &inertia * &rates[i] * &rates[j];
                    }
                }
            }
        }
    }
    e
}

/// Link `j`'s body (an actuator housing on its pin-to-pin line) in both forms.
fn link_energies(dv: &mut Deriver, e: &mut Energies, poses: &[Pose], link_d: &[V3], reference: &Reference, j: usize) {
    let (model, n) = (dv.model, dv.model.coordinates.len());
    let l = &model.links[j];
    let pose = &poses[model.points[l.from].frame];
    let h = l.hinge.index();
    let d = &link_d[j];
    let inv = dv.len[j].clone();
    let eh = unit(h);
    let (m, dist, inertia) = (dv.quantity(&l.mass), dv.quantity(&l.com_distance), dv.mat(&l.inertia));
    let pin = dv.vec(&model.points[l.from].at);
    let inv2 = dv.len[j].pow(Atom::num(2));
    let lv = &dv.link_vars[j];
    // The unit vector along the link: λd, or (cos ψ, sin ψ) in the link form.
    let u: V3 = std::array::from_fn(|i| &d[i] * &inv);
    let u_link: V3 = std::array::from_fn(|i| {
        if i == (h + 1) % 3 {
            lv.cos.clone()
        } else if i == (h + 2) % 3 {
            lv.sin.clone()
        } else {
            zero()
        }
    });
    for (u, link_form) in [(u, false), (u_link, true)] {
        let third = cross(&eh, &u);
        // Columns of the link axes in the hinge frame: hinge, line, hinge × line.
        let mut rel: M3 = identity();
        for r in 0..3 {
            rel[r][h] = eh[r].clone();
            rel[r][(h + 1) % 3] = u[r].clone();
            rel[r][(h + 2) % 3] = third[r].clone();
        }
        let local: V3 = std::array::from_fn(|i| &pin[i] + &u[i] * &dist);
        let com: V3 =
            std::array::from_fn(|i| dv.red(&add(&pose.origin, &mat_vec(&pose.rotation, &local))[i], link_form));
        let omega: Vec<V3> = (0..n)
            .map(|k| {
                let body = mat_t_vec(&pose.rotation, &pose.angular[k]);
                let rate = if link_form {
                    dv.link_vars[j].angle_rate[k].clone()
                } else {
                    cross(d, &dv.dv(d, k))[h].clone() * &inv2
                };
                let in_hinge: V3 = std::array::from_fn(|i| &body[i] + &eh[i] * &rate);
                let w = mat_t_vec(&rel, &in_hinge);
                std::array::from_fn(|i| dv.red(&w[i], link_form))
            })
            .collect();
        let terms = body_mass(dv, reference, &m, &com, &omega, &inertia, link_form);
        if link_form {
            accumulate(&mut e.mass_link, &terms);
            e.potential_link += &m * &com[2];
        } else {
            accumulate(&mut e.mass, &terms);
            e.potential += &m * &com[2];
            e.add_moment(&m, &com);
            let rotation = mat_mul(&pose.rotation, &rel);
            e.add_angular(dv, &m, &com, &rotation, &inertia, &omega);
        }
    }
}

/// B and ∂B/∂q in the forms besides the normal one.
struct MassForms {
    structured: Vec<Atom>,
    link: Vec<Atom>,
    link_structured: Vec<Atom>,
}

/// Phase: B and ∂B/∂q in normal form into `outputs`, and in the other three forms.
fn mass_outputs(dv: &Deriver, layout: Layout, e: &Energies, outputs: &mut [Atom], profile: &mut Profile) -> MassForms {
    let n = layout.n;
    let mut f = MassForms {
        structured: vec![zero(); layout.gravity()],
        link: vec![zero(); layout.gravity()],
        link_structured: vec![zero(); layout.gravity()],
    };
    for i in 0..n {
        for j in i..n {
            let b = dv.reduce(&e.mass[i][j]);
            profile.mark(&format!("B[{i}][{j}]"));
            // The structured alternative: the sum of products as built, where the normal
            // form is not exactly zero; the emitter keeps whichever evaluates cheaper.
            let b_link = dv.reduce_link(&e.mass_link[i][j]);
            if !b.is_zero() {
                f.structured[layout.mass() + layout.tri_index(i, j)] = e.mass[i][j].clone();
                f.link[layout.mass() + layout.tri_index(i, j)] = b_link.clone();
                f.link_structured[layout.mass() + layout.tri_index(i, j)] = e.mass_link[i][j].clone();
            }
            for k in 0..n {
                // Folded: the exact normal form. Parametric: expanding ∂B/∂q over every
                // symbolic parameter costs tens of seconds for little gain, so the
                // derivative of the reduced B is left to the evaluator's Horner and
                // common-subexpression passes (exact zeros still vanish).
                let db = dv.d(&b, k);
                let db = match dv.mode {
                    Mode::Folded(_) => dv.reduce(&db),
                    Mode::Parametric => db,
                };
                if !db.is_zero() {
                    let at = layout.dmass(k) + layout.tri_index(i, j);
                    f.structured[at] = dv.d(&e.mass[i][j], k);
                    let db_link = dv.d_link(&b_link, k);
                    f.link[at] = match dv.mode {
                        Mode::Folded(_) => dv.reduce_link(&db_link),
                        Mode::Parametric => db_link,
                    };
                    f.link_structured[at] = dv.d_link(&e.mass_link[i][j], k);
                }
                outputs[layout.dmass(k) + layout.tri_index(i, j)] = db;
            }
            outputs[layout.mass() + layout.tri_index(i, j)] = b;
        }
    }
    profile.mark("mass matrix");
    let sizes: Vec<usize> = outputs.iter().take(layout.tri()).map(|o| o.nterms()).collect();
    profile.mark(&format!("B terms {sizes:?}"));
    f
}

/// Phase: V and τ_g = −∂V/∂q into `outputs`; returns τ_g and V in the link form (zero
/// where the normal form is).
fn gravity_outputs(dv: &Deriver, layout: Layout, e: &Energies, g: &Atom, outputs: &mut [Atom]) -> Vec<Atom> {
    let n = layout.n;
    let potential = dv.reduce(&(e.potential.clone() * g));
    for k in 0..n {
        outputs[layout.gravity() + k] = dv.reduce(&-dv.d(&potential, k));
    }
    outputs[layout.potential()] = potential;
    for i in 0..3 {
        outputs[layout.mass_moment() + i] = dv.reduce(&e.moment[i]);
    }
    outputs[layout.total_mass()] = dv.reduce(&e.total_mass);
    let mut link_gravity = vec![zero(); n + 1];
    let potential_link = dv.reduce_link(&(e.potential_link.clone() * g));
    for k in 0..n {
        if !outputs[layout.gravity() + k].is_zero() {
            link_gravity[k] = dv.reduce_link(&-dv.d_link(&potential_link, k));
        }
    }
    link_gravity[n] = potential_link;
    link_gravity
}

/// Phase: the momentum matrix A (linear rows ∂(Σ m r)/∂q, angular rows Σ m c × ∂c/∂q +
/// R I ω) and its derivatives ∂A/∂qₖ into `outputs`. In the parametric mode A and its
/// derivatives are left as built (sums over the bodies, unexpanded): the normal form,
/// expanded over every symbolic parameter, evaluates in 6000 operations, the built
/// form in 4300.
fn momentum_outputs(dv: &Deriver, layout: Layout, e: &Energies, outputs: &mut [Atom]) {
    let n = layout.n;
    for k in 0..n {
        for r in 0..6 {
            let a = if r < 3 { dv.d(&e.moment[r], k) } else { e.angular[k][r - 3].clone() };
            let a = match dv.mode {
                Mode::Folded(_) => dv.reduce(&a),
                Mode::Parametric => a,
            };
            for k2 in 0..n {
                let da = dv.d(&a, k2);
                outputs[layout.dmomentum(k2) + r * n + k] = match dv.mode {
                    Mode::Folded(_) => dv.reduce(&da),
                    Mode::Parametric => da,
                };
            }
            outputs[layout.momentum() + r * n + k] = a;
        }
    }
}

/// Phase: each named point's position and Jacobian into `outputs`.
fn point_outputs(dv: &Deriver, layout: Layout, point_world: &[V3], outputs: &mut [Atom]) {
    for (p, pos) in point_world.iter().enumerate() {
        let base = layout.point(p);
        for r in 0..3 {
            outputs[base + r] = pos[r].clone();
            for k in 0..layout.n {
                outputs[base + 3 + r * layout.n + k] = dv.reduce(&dv.d(&pos[r], k));
            }
        }
    }
}

/// The inputs of the two stages of the generated code, and their atoms.
struct Stages {
    stage1_inputs: Vec<Input>,
    stage1_atoms: Vec<Atom>,
    stage2_inputs: Vec<Input>,
    stage2_atoms: Vec<Atom>,
}

/// Stage 1 takes the sines and cosines (and, parametric, the parameters and derived
/// quantities); stage 2 the same and the inverse link lengths.
fn stage_inputs(dv: &Deriver, layout: Layout) -> Stages {
    let n = layout.n;
    let mut stage1_inputs: Vec<Input> = (0..n).map(Input::Sin).chain((0..n).map(Input::Cos)).collect();
    let mut stage1_atoms: Vec<Atom> = dv.sin.iter().chain(&dv.cos).cloned().collect();
    if let Mode::Parametric = dv.mode {
        stage1_inputs.extend((0..dv.model.parameters.len()).map(Input::Parameter));
        stage1_atoms.extend(dv.params.iter().cloned());
        stage1_inputs.extend((0..dv.derived.len()).map(Input::Derived));
        stage1_atoms.extend(dv.derived.iter().map(|(_, _, a)| a.clone()));
    }
    let mut stage2_inputs = stage1_inputs.clone();
    stage2_inputs.extend((0..layout.links).map(Input::InverseLength));
    let mut stage2_atoms = stage1_atoms.clone();
    stage2_atoms.extend(dv.len.iter().cloned());
    Stages { stage1_inputs, stage1_atoms, stage2_inputs, stage2_atoms }
}

/// The frame whose axes the linear Jacobians of B are taken in.
struct Reference {
    rotation: M3,
    /// Angular Jacobian columns in the frame's own axes.
    angular: Vec<V3>,
}

/// m J_vᵀ J_v + Ωᵀ I Ω of one body: the upper triangle of its part of B (the lower
/// entries are left zero). `link_form` differentiates and reduces in the link form.
///
/// The linear Jacobian is taken in the axes of a reference frame Q (the first root
/// frame): J' = Qᵀ J_v = ∂(Qᵀr)/∂q + Ω_Q × (Qᵀr), with Ω_Q the angular Jacobian of Q in
/// its own axes. J'ᵀJ' = J_vᵀJ_v, and Qᵀr does not contain the angles Q turns by, so
/// the products stay small (the slew angle never enters B's expansion).
fn body_mass(
    dv: &Deriver,
    reference: &Reference,
    m: &Atom,
    com: &V3,
    omega: &[V3],
    inertia: &M3,
    link_form: bool,
) -> Vec<Vec<Atom>> {
    let n = reference.angular.len();
    let local: V3 = std::array::from_fn(|i| dv.red(&mat_t_vec(&reference.rotation, com)[i], link_form));
    let jv: Vec<V3> = (0..n)
        .map(|k| {
            let v =
                add(&std::array::from_fn(|i| dv.deriv(&local[i], k, link_form)), &cross(&reference.angular[k], &local));
            std::array::from_fn(|i| dv.red(&v[i], link_form))
        })
        .collect();
    let mut out = vec![vec![zero(); n]; n];
    for i in 0..n {
        for j in i..n {
            let mut e = m * dot(&jv[i], &jv[j]);
            if !omega.is_empty() {
                e += dot(&omega[i], &mat_vec(inertia, &omega[j]));
            }
            out[i][j] = e;
        }
    }
    out
}

/// Adds a body's upper triangle to B's.
fn accumulate(mass: &mut [Vec<Atom>], terms: &[Vec<Atom>]) {
    for (row, add) in mass.iter_mut().zip(terms) {
        for (entry, t) in row.iter_mut().zip(add) {
            if !t.is_zero() {
                *entry = &*entry + t;
            }
        }
    }
}
