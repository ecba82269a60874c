//! Phase 2 for the tables: point masses, drive inertias, parameters and
//! configurations, and the validation of a configuration's values.

use super::*;

impl Resolver<'_> {
    pub(super) fn point_masses(&self, points: &[Point]) -> Result<Vec<PointMass>, SpecError> {
        let mut point_masses = Vec::new();
        for pm in &self.spec.point_mass {
            let entity = format!("point mass \"{}\"", pm.name.get_ref());
            point_masses.push(PointMass {
                name: pm.name.get_ref().clone(),
                at: self.find_point(points, &pm.at, &entity)?,
                mass: sexpr(&self.ctx, &self.scope, &pm.mass, &entity, "mass")?,
            });
        }
        Ok(point_masses)
    }

    /// Drive inertias: on exactly one coordinate or one link.
    pub(super) fn drive_inertias(&self, links: &[Link]) -> Result<Vec<DriveInertia>, SpecError> {
        let (ctx, scope) = (&self.ctx, &self.scope);
        let mut drive_inertias = Vec::new();
        for d in &self.spec.drive_inertia {
            let entity = format!("drive inertia \"{}\"", d.name.get_ref());
            let target = match (&d.coordinate, &d.link) {
                (Some(c), None) => DriveTarget::Coordinate(
                    scope.coordinates.iter().position(|n| n == c.get_ref()).ok_or_else(|| {
                        ctx.err(
                            c.span(),
                            &entity,
                            ErrorKind::UnknownCoordinate {
                                name: c.get_ref().clone(),
                                suggestions: closest_names(c.get_ref(), scope.coordinates.iter().copied()),
                            },
                        )
                    })?,
                ),
                (None, Some(l)) => {
                    DriveTarget::Link(links.iter().position(|k| &k.name == l.get_ref()).ok_or_else(|| {
                        ctx.err(
                            l.span(),
                            &entity,
                            ErrorKind::UnknownLink {
                                name: l.get_ref().clone(),
                                suggestions: closest_names(l.get_ref(), links.iter().map(|k| k.name.as_str())),
                            },
                        )
                    })?)
                }
                _ => {
                    return Err(ctx.err(
                        d.name.span(),
                        &entity,
                        ErrorKind::Invalid("give exactly one of `coordinate` or `link`".into()),
                    ))
                }
            };
            drive_inertias.push(DriveInertia {
                name: d.name.get_ref().clone(),
                target,
                inertia: sexpr(ctx, scope, &d.inertia, &entity, "inertia")?,
            });
        }
        Ok(drive_inertias)
    }

    /// Parameters with their admissible ranges (`range`, `positive`).
    pub(super) fn parameters(&self) -> Result<Vec<Parameter>, SpecError> {
        let mut out = Vec::new();
        for p in &self.spec.parameter {
            let entity = format!("parameter \"{}\"", p.name.get_ref());
            let [lo, hi] = p.range.as_ref().map_or([f64::NEG_INFINITY, f64::INFINITY], |r| *r.get_ref());
            let lo = if p.positive { lo.max(f64::MIN_POSITIVE) } else { lo };
            if !(lo <= hi) {
                let span = p.range.as_ref().map_or(p.name.span(), |r| r.span());
                return Err(self.ctx.err(
                    span,
                    entity,
                    ErrorKind::EmptyRange { name: p.name.get_ref().clone(), min: lo, max: hi },
                ));
            }
            out.push(Parameter {
                name: p.name.get_ref().clone(),
                unit: p.unit.clone(),
                description: p.description.clone(),
                range: [lo, hi],
            });
        }
        Ok(out)
    }

    /// Configurations: a finite value inside its range for every parameter, coordinate
    /// ranges with min < max; each with the span of its header.
    pub(super) fn configurations(
        &self,
        src: &str,
        parameters: &[Parameter],
    ) -> Result<Vec<(Range<usize>, Configuration)>, SpecError> {
        let (ctx, scope, spec) = (&self.ctx, &self.scope, self.spec);
        if spec.configuration.is_empty() {
            return Err(ctx.err(0..0, "spec", ErrorKind::Invalid("no `[configuration.NAME]` given".into())));
        }
        let mut configurations = Vec::new();
        for (cname, c) in &spec.configuration {
            let entity = format!("configuration \"{cname}\"");
            // toml's spans do not cover tables opened by a dotted header alone
            // (`[configuration.lab.values]`), so the header is found in the text.
            let header = format!("[configuration.{cname}");
            let at = src.find(&format!("{header}]")).or_else(|| src.find(&format!("{header}."))).unwrap_or(0);
            let span = at..at;
            let mut values = vec![f64::NAN; spec.parameter.len()];
            for (pname, v) in &c.values {
                let i = scope
                    .parameters
                    .iter()
                    .position(|p| p == pname)
                    .ok_or_else(|| ctx.err(v.span(), &entity, scope.unknown(pname)))?;
                if !v.get_ref().is_finite() {
                    return Err(ctx.err(v.span(), &entity, ErrorKind::Invalid(format!("`{pname}` is not finite"))));
                }
                let [lo, hi] = parameters[i].range;
                if !(lo..=hi).contains(v.get_ref()) {
                    return Err(ctx.err(
                        v.span(),
                        &entity,
                        ErrorKind::OutOfRange {
                            name: pname.clone(),
                            value: *v.get_ref(),
                            range: crate::error::range_text([lo, hi]),
                            configuration: cname.clone(),
                        },
                    ));
                }
                values[i] = *v.get_ref();
            }
            if let Some(i) = values.iter().position(|v| v.is_nan()) {
                return Err(ctx.err(
                    span.clone(),
                    &entity,
                    ErrorKind::MissingParameter { configuration: cname.clone(), name: scope.parameters[i].to_string() },
                ));
            }
            let mut ranges: Vec<[f64; 2]> =
                scope
                    .coordinates
                    .iter()
                    .map(|q| {
                        if self.is_translation(q) {
                            [-1.0, 1.0]
                        } else {
                            [-std::f64::consts::PI, std::f64::consts::PI]
                        }
                    })
                    .collect();
            let degrees = c.range_deg.iter().map(|(q, r)| (q, r, false));
            for (qname, r, metres) in degrees.chain(c.range_m.iter().map(|(q, r)| (q, r, true))) {
                let i = scope.coordinates.iter().position(|q| q == qname).ok_or_else(|| {
                    ctx.err(
                        r.span(),
                        &entity,
                        ErrorKind::UnknownCoordinate {
                            name: qname.clone(),
                            suggestions: closest_names(qname, scope.coordinates.iter().copied()),
                        },
                    )
                })?;
                let [lo, hi] = *r.get_ref();
                if !(lo < hi) {
                    return Err(ctx.err(
                        r.span(),
                        &entity,
                        ErrorKind::Invalid(format!("range of `{qname}` must have min < max")),
                    ));
                }
                if metres != self.is_translation(qname) {
                    let (table, kind) = if metres { ("range_m", "a rotation") } else { ("range_deg", "a translation") };
                    return Err(ctx.err(
                        r.span(),
                        &entity,
                        ErrorKind::Invalid(format!(
                            "`{qname}` is {kind}: its range goes in `range_{}`, not `{table}`",
                            if metres { "deg" } else { "m" }
                        )),
                    ));
                }
                ranges[i] = if metres { [lo, hi] } else { [lo.to_radians(), hi.to_radians()] };
            }
            configurations.push((
                span,
                Configuration { name: cname.clone(), description: c.description.clone(), values, ranges },
            ));
        }
        Ok(configurations)
    }

    /// Phase 2: the numeric checks in configuration `cfg` (declared at `span`):
    /// positive masses, inertias with a non-negative diagonal and symmetric, strokes
    /// with min < max, point masses and drive inertias not negative, finite gravity.
    pub(super) fn validate(&self, model: &Model, span: Range<usize>, cfg: &Configuration) -> Result<(), SpecError> {
        let (ctx, spec) = (&self.ctx, self.spec);
        let ev = |e: &Expr| cfg.eval(model, e);
        let check_mass = |e: &Expr, entity: &str, line_span: Range<usize>| -> Result<(), SpecError> {
            let v = ev(e);
            if !(v > 0.0) {
                return Err(ctx.err(
                    line_span,
                    entity,
                    ErrorKind::NonPositiveMass { text: e.to_string(), value: v, configuration: cfg.name.clone() },
                ));
            }
            Ok(())
        };
        let check_inertia = |m: &[[Expr; 3]; 3], entity: &str, line_span: Range<usize>| {
            check_inertia(ctx, &ev, &cfg.name, m, entity, line_span)
        };
        for (b, decl) in model.bodies.iter().zip(&spec.body) {
            let entity = format!("body \"{}\"", b.name);
            check_mass(&b.mass, &entity, decl.mass.span())?;
            let s = decl.inertia.as_ref().map(|i| i.span()).or(decl.inertia_diag.as_ref().map(|i| i.span()));
            check_inertia(&b.inertia, &entity, s.unwrap_or(decl.name.span()))?;
        }
        for (l, decl) in model.links.iter().zip(&spec.link) {
            let entity = format!("link \"{}\"", l.name);
            check_mass(&l.mass, &entity, decl.mass.span())?;
            let s = decl.inertia.as_ref().map(|i| i.span()).or(decl.inertia_diag.as_ref().map(|i| i.span()));
            check_inertia(&l.inertia, &entity, s.unwrap_or(decl.name.span()))?;
            if let (Some([lo, hi]), Some(s)) = (&l.stroke, &decl.stroke) {
                if !(ev(lo) < ev(hi)) {
                    return Err(ctx.err(
                        s.span(),
                        &entity,
                        ErrorKind::Invalid(format!("stroke min must be below max in configuration `{}`", cfg.name)),
                    ));
                }
            }
        }
        // A point mass may be zero: an absent load, which folds away exactly.
        for (pm, decl) in model.point_masses.iter().zip(&spec.point_mass) {
            let v = ev(&pm.mass);
            if !(v >= 0.0) {
                return Err(ctx.err(
                    decl.mass.span(),
                    format!("point mass \"{}\"", pm.name),
                    ErrorKind::NegativePointMass {
                        text: pm.mass.to_string(),
                        value: v,
                        configuration: cfg.name.clone(),
                    },
                ));
            }
        }
        for (d, decl) in model.drive_inertias.iter().zip(&spec.drive_inertia) {
            let v = ev(&d.inertia);
            if !(v >= 0.0) {
                return Err(ctx.err(
                    decl.inertia.span(),
                    format!("drive inertia \"{}\"", d.name),
                    ErrorKind::NegativeInertia { field: "inertia".into(), value: v, configuration: cfg.name.clone() },
                ));
            }
        }
        let g = ev(&model.gravity);
        if !g.is_finite() {
            return Err(ctx.err(span, "spec", ErrorKind::Invalid("gravity is not finite".into())));
        }
        Ok(())
    }
}

/// An inertia tensor in one configuration: non-negative diagonal, symmetric.
#[allow(clippy::needless_range_loop)] // (i, j) index a symmetric pair of entries
pub(super) fn check_inertia(
    ctx: &Ctx,
    ev: &dyn Fn(&Expr) -> f64,
    configuration: &str,
    m: &[[Expr; 3]; 3],
    entity: &str,
    line_span: Range<usize>,
) -> Result<(), SpecError> {
    for i in 0..3 {
        let d = ev(&m[i][i]);
        if !(d >= 0.0) {
            return Err(ctx.err(
                line_span.clone(),
                entity,
                ErrorKind::NegativeInertia {
                    field: format!("inertia ({i}, {i})"),
                    value: d,
                    configuration: configuration.to_string(),
                },
            ));
        }
        for j in i + 1..3 {
            let (a, b) = (ev(&m[i][j]), ev(&m[j][i]));
            if (a - b).abs() > 1e-12 * a.abs().max(b.abs()).max(1e-300) {
                return Err(ctx.err(
                    line_span.clone(),
                    entity,
                    ErrorKind::AsymmetricInertia { i, j, a, b, configuration: configuration.to_string() },
                ));
            }
        }
    }
    Ok(())
}
