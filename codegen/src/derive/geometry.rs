//! The geometry: frame poses, point positions, link vectors and lengths, the link
//! variables, and the reference frame.

use super::*;

/// Phase: every frame's pose and angular Jacobian, parents first.
pub(crate) fn frame_poses(dv: &mut Deriver) -> Vec<Pose> {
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
        let mut offset = dv.vec(&f.offset);
        if let Some((axis, k)) = f.slide {
            offset[axis.index()] = &offset[axis.index()] + &dv.sin[k];
        }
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
pub(crate) fn point_positions(dv: &mut Deriver, poses: &[Pose]) -> Vec<V3> {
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
pub(crate) fn link_geometry(
    dv: &mut Deriver,
    poses: &[Pose],
    point_world: &[V3],
) -> Result<(Vec<V3>, Vec<Atom>), CodegenError> {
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
pub(crate) struct LinkQuantities {
    pub(crate) prefix: String,
    pub(crate) list: Vec<LinkQuantity>,
}

impl LinkQuantities {
    /// The variable standing for `value` (zero, without a symbol, if it is exactly zero).
    pub(crate) fn add(&mut self, name: String, value: Atom, output: Option<usize>) -> (Atom, Option<Symbol>) {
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
pub(crate) fn link_variables(dv: &mut Deriver, link_d: &[V3], layout: Layout) -> (Vec<LinkQuantity>, Vec<Vec<Atom>>) {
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

/// The frame whose axes the linear Jacobians are taken in: the deepest frame that every
/// mass (body, link housing, point mass) hangs from, or `world` if none. For the crane
/// that is its base (the slew angle never enters B's expansion); on a floating platform
/// it is the platform, so the platform's angles enter only through its own coordinates'
/// columns and the crane's block is the fixed-base crane's term for term.
pub(crate) fn reference_frame(dv: &Deriver, poses: &[Pose]) -> Reference {
    let (model, n) = (dv.model, dv.model.coordinates.len());
    // Each frame with its ancestors, itself first.
    let chain = |mut f: Option<usize>| {
        let mut c = Vec::new();
        while let Some(i) = f {
            c.push(i);
            f = model.frames[i].parent;
        }
        c
    };
    let holders = model
        .bodies
        .iter()
        .map(|b| b.frame)
        .chain(model.links.iter().map(|l| model.points[l.from].frame))
        .chain(model.point_masses.iter().map(|p| model.points[p.at].frame));
    let chains: Vec<Vec<usize>> = holders.map(|f| chain(Some(f))).collect();
    let common = chains.first().and_then(|first| first.iter().copied().find(|f| chains.iter().all(|c| c.contains(f))));
    match common {
        Some(f) => Reference {
            rotation: poses[f].rotation.clone(),
            angular: poses[f].angular.iter().map(|w| dv.reduce_v(&mat_t_vec(&poses[f].rotation, w))).collect(),
        },
        None => Reference { rotation: identity(), angular: vec![std::array::from_fn(|_| zero()); n] },
    }
}

/// The frame whose axes the linear Jacobians of B are taken in.
pub(crate) struct Reference {
    pub(crate) rotation: M3,
    /// Angular Jacobian columns in the frame's own axes.
    pub(crate) angular: Vec<V3>,
}
