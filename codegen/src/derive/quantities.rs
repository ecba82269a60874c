//! The derived quantities: energies, the mass matrix and its forms, gravity,
//! momentum, the points' outputs, the stages' inputs and the bodies' masses.

use super::*;

/// B's sums of products (upper triangles) and Σ m z, in the normal and the link form.
pub(crate) struct Energies {
    pub(crate) mass: Vec<Vec<Atom>>,
    pub(crate) mass_link: Vec<Vec<Atom>>,
    pub(crate) potential: Atom,
    pub(crate) potential_link: Atom,
    /// Σ m r (normal form only: an output, not differentiated).
    pub(crate) moment: V3,
    /// Σ m.
    pub(crate) total_mass: Atom,
    /// Angular momentum about the world origin per unit rate of each coordinate, Σ (m c ×
    /// ∂c/∂qₖ + R I ωₖ) (normal form only, world frame); the drive inertias' spin left out.
    pub(crate) angular: Vec<V3>,
}

impl Energies {
    /// Adds a body's terms, its m z to both forms, and its m r and m.
    pub(crate) fn add_both(&mut self, terms: &[Vec<Atom>], m: &Atom, com: &V3) {
        accumulate(&mut self.mass, terms);
        accumulate(&mut self.mass_link, terms);
        self.potential += m * &com[2];
        self.potential_link += m * &com[2];
        self.add_moment(m, com);
    }

    /// Adds a body's angular momentum columns: mass `m` at world `com`, rotation
    /// `rotation` (body to world), inertia `inertia` about its centre in body axes, and
    /// body-axes angular velocity columns `omega` (none for a point mass).
    pub(crate) fn add_angular(&mut self, dv: &Deriver, m: &Atom, com: &V3, rotation: &M3, inertia: &M3, omega: &[V3]) {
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
    pub(crate) fn add_moment(&mut self, m: &Atom, com: &V3) {
        for (moment, x) in self.moment.iter_mut().zip(com) {
            *moment += m * x;
        }
        self.total_mass += m;
    }
}

/// Phase: Σ m J_vᵀ J_v + Ωᵀ I Ω (Ω in body axes) over bodies, links and point masses,
/// the reflected drive inertias, and Σ m z; the links in both forms.
pub(crate) fn energies(
    dv: &mut Deriver,
    poses: &[Pose],
    link_d: &[V3],
    point_world: &[V3],
    reference: &Reference,
) -> Energies {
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
pub(crate) fn link_energies(
    dv: &mut Deriver,
    e: &mut Energies,
    poses: &[Pose],
    link_d: &[V3],
    reference: &Reference,
    j: usize,
) {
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
pub(crate) struct MassForms {
    pub(crate) structured: Vec<Atom>,
    pub(crate) link: Vec<Atom>,
    pub(crate) link_structured: Vec<Atom>,
}

/// Phase: B and ∂B/∂q in normal form into `outputs`, and in the other three forms.
pub(crate) fn mass_outputs(
    dv: &Deriver,
    layout: Layout,
    e: &Energies,
    outputs: &mut [Atom],
    profile: &mut Profile,
) -> MassForms {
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
pub(crate) fn gravity_outputs(dv: &Deriver, layout: Layout, e: &Energies, g: &Atom, outputs: &mut [Atom]) -> Vec<Atom> {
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
pub(crate) fn momentum_outputs(dv: &Deriver, layout: Layout, e: &Energies, outputs: &mut [Atom]) {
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
pub(crate) fn point_outputs(dv: &Deriver, layout: Layout, point_world: &[V3], outputs: &mut [Atom]) {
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
pub(crate) struct Stages {
    pub(crate) stage1_inputs: Vec<Input>,
    pub(crate) stage1_atoms: Vec<Atom>,
    pub(crate) stage2_inputs: Vec<Input>,
    pub(crate) stage2_atoms: Vec<Atom>,
}

/// Stage 1 takes the sines and cosines (and, parametric, the parameters and derived
/// quantities); stage 2 the same and the inverse link lengths.
pub(crate) fn stage_inputs(dv: &Deriver, layout: Layout) -> Stages {
    let n = layout.n;
    // The sines then the cosines of the rotation coordinates, then the translations.
    let (rotations, translations): (Vec<usize>, Vec<usize>) = (0..n).partition(|&k| !dv.translation[k]);
    let mut stage1_inputs: Vec<Input> = rotations
        .iter()
        .map(|&k| Input::Sin(k))
        .chain(rotations.iter().map(|&k| Input::Cos(k)))
        .chain(translations.iter().map(|&k| Input::Position(k)))
        .collect();
    let mut stage1_atoms: Vec<Atom> = rotations
        .iter()
        .map(|&k| dv.sin[k].clone())
        .chain(rotations.iter().map(|&k| dv.cos[k].clone()))
        .chain(translations.iter().map(|&k| dv.sin[k].clone()))
        .collect();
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

/// m J_vᵀ J_v + Ωᵀ I Ω of one body: the upper triangle of its part of B (the lower
/// entries are left zero). `link_form` differentiates and reduces in the link form.
///
/// The linear Jacobian is taken in the axes of a reference frame Q (the deepest frame
/// every mass hangs from, [`reference_frame`]): J' = Qᵀ J_v = ∂(Qᵀr)/∂q + Ω_Q × (Qᵀr), with Ω_Q the angular Jacobian of Q in
/// its own axes. J'ᵀJ' = J_vᵀJ_v, and Qᵀr does not contain the angles Q turns by, so
/// the products stay small (the slew angle never enters B's expansion).
pub(crate) fn body_mass(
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
pub(crate) fn accumulate(mass: &mut [Vec<Atom>], terms: &[Vec<Atom>]) {
    for (row, add) in mass.iter_mut().zip(terms) {
        for (entry, t) in row.iter_mut().zip(add) {
            if !t.is_zero() {
                *entry = &*entry + t;
            }
        }
    }
}
