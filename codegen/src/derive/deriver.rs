//! The deriver: the model, the symbols of its coordinates and parameters, the
//! poses, and its symbolic steps.

use super::*;

pub(crate) struct Deriver<'a> {
    pub(crate) model: &'a Model,
    pub(crate) mode: Mode<'a>,
    pub(crate) sin: Vec<Atom>,
    pub(crate) cos: Vec<Atom>,
    pub(crate) sin_sym: Vec<Symbol>,
    pub(crate) cos_sym: Vec<Symbol>,
    /// Whether each coordinate is a translation (then `sin` holds it and `cos` is 1).
    pub(crate) translation: Vec<bool>,
    /// λⱼ = 1/ℓⱼ, the inverse link lengths: every quantity of a link is a polynomial in it.
    pub(crate) len: Vec<Atom>,
    pub(crate) len_sym: Vec<Symbol>,
    pub(crate) params: Vec<Atom>,
    pub(crate) derived: Vec<(String, DerivedQuantity, Atom)>,
    /// ∂ℓⱼ/∂qₖ in terms of λ.
    pub(crate) dlen: Vec<Vec<Atom>>,
    /// The link form's variables, per link (filled once the links are known).
    pub(crate) link_vars: Vec<LinkVars>,
    /// Prefix of this variant's symbols.
    pub(crate) prefix: String,
}

/// The link form's variables of one link: symbols, or exact zeros.
pub(crate) struct LinkVars {
    /// Components of the unit vector along the hinge frame's axes hinge+1 and hinge+2
    /// (cosine and sine of the link's angle ψ in the hinge plane).
    pub(crate) cos: Atom,
    pub(crate) sin: Atom,
    pub(crate) cos_sym: Option<Symbol>,
    pub(crate) sin_sym: Option<Symbol>,
    /// ∂ℓ/∂qₖ and ∂ψ/∂qₖ.
    pub(crate) length_rate: Vec<Atom>,
    pub(crate) angle_rate: Vec<Atom>,
    pub(crate) length_rate_sym: Vec<Option<Symbol>>,
    pub(crate) angle_rate_sym: Vec<Option<Symbol>>,
    /// ∂²ℓ/∂qᵢ∂qₖ and ∂²ψ/∂qᵢ∂qₖ.
    pub(crate) length_rate_d: Vec<Vec<Atom>>,
    pub(crate) angle_rate_d: Vec<Vec<Atom>>,
}

/// A frame's pose in world and its angular Jacobian in world axes.
#[derive(Clone)]
pub(crate) struct Pose {
    pub(crate) origin: V3,
    pub(crate) rotation: M3,
    pub(crate) angular: Vec<V3>,
}

impl<'a> Deriver<'a> {
    pub(crate) fn new(model: &'a Model, mode: Mode<'a>) -> Self {
        let prefix = match mode {
            Mode::Folded(c) => format!("{}_{}", model.name, c.name),
            Mode::Parametric => format!("{}_parametric", model.name),
        };
        // A translation coordinate x enters as itself: its "sine" symbol is x and its
        // "cosine" the number 1, so that the chain rule of [`Self::d`] is ∂f/∂x, and it
        // takes no part in the reduction sin² = 1 − cos².
        let sin_sym: Vec<Symbol> = model
            .coordinates
            .iter()
            .map(|c| match c.kind {
                CoordinateKind::Rotation => symbol!(&format!("{prefix}_sin_{}", c.name)),
                CoordinateKind::Translation => symbol!(&format!("{prefix}_q_{}", c.name)),
            })
            .collect();
        let cos_sym: Vec<Symbol> =
            model.coordinates.iter().map(|c| symbol!(&format!("{prefix}_cos_{}", c.name))).collect();
        let translation: Vec<bool> = model.coordinates.iter().map(|c| c.kind == CoordinateKind::Translation).collect();
        let len_sym: Vec<Symbol> =
            model.links.iter().map(|l| symbol!(&format!("{prefix}_inv_len_{}", l.name))).collect();
        let params = model.parameters.iter().map(|p| Atom::var(symbol!(&format!("{prefix}_par_{}", p.name)))).collect();
        Deriver {
            model,
            mode,
            sin: sin_sym.iter().map(|s| Atom::var(*s)).collect(),
            cos: cos_sym.iter().zip(&translation).map(|(s, &t)| if t { Atom::num(1) } else { Atom::var(*s) }).collect(),
            translation,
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
    pub(crate) fn quantity(&mut self, e: &Expr) -> Atom {
        match self.mode {
            Mode::Folded(cfg) => rational(cfg.eval(self.model, e)),
            Mode::Parametric => self.parametric(e),
        }
    }

    pub(crate) fn parametric(&mut self, e: &Expr) -> Atom {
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

    pub(crate) fn derived_quantity(&mut self, e: &Expr) -> Atom {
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
    pub(crate) fn constant_trig(&mut self, e: &Expr) -> (Atom, Atom) {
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

    pub(crate) fn vec(&mut self, v: &[Expr; 3]) -> V3 {
        std::array::from_fn(|i| self.quantity(&v[i]))
    }

    pub(crate) fn mat(&mut self, m: &[[Expr; 3]; 3]) -> M3 {
        std::array::from_fn(|i| std::array::from_fn(|j| self.quantity(&m[i][j])))
    }

    /// Reduces with sₖ² = 1 − cₖ² to the normal form (expanded, sₖ degree ≤ 1).
    pub(crate) fn reduce(&self, f: &Atom) -> Atom {
        reduce_pairs(&f.expand(), &self.trig_pairs())
    }

    /// The sine and cosine of every rotation coordinate.
    fn trig_pairs(&self) -> Vec<(&Atom, &Atom)> {
        let rotations = self.sin.iter().zip(&self.cos).zip(&self.translation);
        rotations.filter(|(_, &t)| !t).map(|(pair, _)| pair).collect()
    }

    /// The link form's reduction: also sin² ψⱼ = 1 − cos² ψⱼ for every link angle.
    pub(crate) fn reduce_link(&self, f: &Atom) -> Atom {
        let mut pairs = self.trig_pairs();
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
    pub(crate) fn d_link(&self, f: &Atom, k: usize) -> Atom {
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

    pub(crate) fn deriv(&self, f: &Atom, k: usize, link_form: bool) -> Atom {
        if link_form {
            self.d_link(f, k)
        } else {
            self.d(f, k)
        }
    }

    pub(crate) fn red(&self, f: &Atom, link_form: bool) -> Atom {
        if link_form {
            self.reduce_link(f)
        } else {
            self.reduce(f)
        }
    }

    /// Total derivative with respect to qₖ.
    pub(crate) fn d(&self, f: &Atom, k: usize) -> Atom {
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

    pub(crate) fn dv(&self, v: &V3, k: usize) -> V3 {
        std::array::from_fn(|i| self.d(&v[i], k))
    }

    pub(crate) fn reduce_v(&self, v: &V3) -> V3 {
        std::array::from_fn(|i| self.reduce(&v[i]))
    }

    pub(crate) fn reduce_m(&self, m: &M3) -> M3 {
        std::array::from_fn(|i| std::array::from_fn(|j| self.reduce(&m[i][j])))
    }

    /// cos and sin of a rotation angle Σ kᵢ qᵢ + φ.
    pub(crate) fn angle_trig(&mut self, angle: &crate::model::Angle) -> (Atom, Atom) {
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
