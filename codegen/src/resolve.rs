//! Compiler phases 1 and 2: resolve names to indices and validate the spec.
//! Every error names the file, the line and the entity at fault.

use std::collections::BTreeMap;
use std::ops::Range;

use toml::Spanned;

use crate::error::{closest_names, ErrorKind, SpecError};
use crate::expr::Expr;
use crate::model::*;
use crate::spec::{ExprText, Lines, SExpr, SpecFile};

struct Ctx<'a> {
    file: &'a str,
    lines: Lines,
}

impl Ctx<'_> {
    fn err(&self, span: Range<usize>, entity: impl Into<String>, kind: ErrorKind) -> SpecError {
        SpecError { file: self.file.to_string(), line: self.lines.line(span.start), entity: entity.into(), kind }
    }
    fn line(&self, span: Range<usize>) -> usize {
        self.lines.line(span.start)
    }
}

/// Names usable inside expressions.
struct Scope<'a> {
    parameters: Vec<&'a str>,
    coordinates: Vec<&'a str>,
}

impl Scope<'_> {
    fn unknown(&self, name: &str) -> ErrorKind {
        ErrorKind::UnknownParameter {
            name: name.to_string(),
            suggestions: closest_names(name, self.parameters.iter().chain(&self.coordinates).copied()),
        }
    }
}

fn parse_text(ctx: &Ctx, span: Range<usize>, entity: &str, text: &ExprText) -> Result<Expr, SpecError> {
    match text {
        ExprText::Int(i) => Ok(Expr::Num(*i as f64)),
        ExprText::Float(f) => Ok(Expr::Num(*f)),
        ExprText::Text(t) => {
            Expr::parse(t).map_err(|error| ctx.err(span, entity, ErrorKind::BadExpression { text: t.clone(), error }))
        }
    }
}

/// Parses a parameter-only expression.
fn param_expr(
    ctx: &Ctx,
    scope: &Scope,
    span: Range<usize>,
    entity: &str,
    field: &str,
    text: &ExprText,
) -> Result<Expr, SpecError> {
    let e = parse_text(ctx, span.clone(), entity, text)?;
    for n in e.names() {
        if scope.coordinates.contains(&n.as_str()) {
            return Err(ctx.err(span, entity, ErrorKind::DependsOnCoordinate { field: field.into(), coordinate: n }));
        }
        if !scope.parameters.contains(&n.as_str()) {
            return Err(ctx.err(span, entity, scope.unknown(&n)));
        }
    }
    Ok(e)
}

fn sexpr(ctx: &Ctx, scope: &Scope, e: &SExpr, entity: &str, field: &str) -> Result<Expr, SpecError> {
    param_expr(ctx, scope, e.span(), entity, field, e.get_ref())
}

fn vec3(
    ctx: &Ctx,
    scope: &Scope,
    v: &Spanned<Vec<ExprText>>,
    entity: &str,
    field: &str,
) -> Result<[Expr; 3], SpecError> {
    if v.get_ref().len() != 3 {
        return Err(ctx.err(
            v.span(),
            entity,
            ErrorKind::Invalid(format!("`{field}` must have 3 components, not {}", v.get_ref().len())),
        ));
    }
    let mut out = Vec::with_capacity(3);
    for t in v.get_ref() {
        out.push(param_expr(ctx, scope, v.span(), entity, field, t)?);
    }
    Ok(out.try_into().expect("3 components"))
}

fn inertia(
    ctx: &Ctx,
    scope: &Scope,
    full: &Option<Spanned<Vec<Vec<ExprText>>>>,
    diag: &Option<Spanned<Vec<ExprText>>>,
    entity: &str,
    span: Range<usize>,
) -> Result<[[Expr; 3]; 3], SpecError> {
    let zero = || Expr::Num(0.0);
    match (full, diag) {
        (Some(_), Some(d)) => Err(ctx.err(
            d.span(),
            entity,
            ErrorKind::Invalid("give either `inertia` or `inertia_diag`, not both".into()),
        )),
        (None, Some(d)) => {
            let [a, b, c] = vec3(ctx, scope, d, entity, "inertia_diag")?;
            Ok([[a, zero(), zero()], [zero(), b, zero()], [zero(), zero(), c]])
        }
        (Some(m), None) => {
            let rows = m.get_ref();
            if rows.len() != 3 || rows.iter().any(|r| r.len() != 3) {
                return Err(ctx.err(
                    m.span(),
                    entity,
                    ErrorKind::Invalid("`inertia` must be a 3×3 array of rows".into()),
                ));
            }
            let mut out: Vec<[Expr; 3]> = Vec::new();
            for r in rows {
                let mut row = Vec::new();
                for t in r {
                    row.push(param_expr(ctx, scope, m.span(), entity, "inertia", t)?);
                }
                out.push(row.try_into().expect("3"));
            }
            Ok(out.try_into().expect("3"))
        }
        (None, None) => {
            Err(ctx.err(span, entity, ErrorKind::Invalid("an inertia is required: `inertia` or `inertia_diag`".into())))
        }
    }
}

fn axis(ctx: &Ctx, s: &Spanned<String>, entity: &str) -> Result<Axis, SpecError> {
    match s.get_ref().as_str() {
        "x" => Ok(Axis::X),
        "y" => Ok(Axis::Y),
        "z" => Ok(Axis::Z),
        other => {
            Err(ctx.err(s.span(), entity, ErrorKind::Invalid(format!("axis must be `x`, `y` or `z`, not `{other}`"))))
        }
    }
}

/// An angle as integer multiples of coordinates (by index) plus constant terms.
type LinearAngle = (BTreeMap<usize, i64>, Vec<(i64, Expr)>);

/// Splits an angle into integer multiples of coordinates plus a constant.
fn linear_angle(e: &Expr, coords: &[&str]) -> Option<LinearAngle> {
    let has_coord = |e: &Expr| e.names().iter().any(|n| coords.contains(&n.as_str()));
    if !has_coord(e) {
        return Some((BTreeMap::new(), vec![(1, e.clone())]));
    }
    let scale = |(m, c): (BTreeMap<usize, i64>, Vec<(i64, Expr)>), k: i64| {
        (m.into_iter().map(|(i, v)| (i, v * k)).collect(), c.into_iter().map(|(s, e)| (s * k, e)).collect())
    };
    let merge = |(mut m1, mut c1): (BTreeMap<usize, i64>, Vec<(i64, Expr)>),
                 (m2, c2): (BTreeMap<usize, i64>, Vec<(i64, Expr)>)| {
        for (i, v) in m2 {
            *m1.entry(i).or_insert(0) += v;
        }
        c1.extend(c2);
        (m1, c1)
    };
    let int = |e: &Expr| e.constant().filter(|v| v.fract() == 0.0 && v.abs() < 1e6).map(|v| v as i64);
    match e {
        Expr::Name(n) => {
            let i = coords.iter().position(|c| c == n)?;
            Some((BTreeMap::from([(i, 1)]), vec![]))
        }
        Expr::Neg(a) => linear_angle(a, coords).map(|x| scale(x, -1)),
        Expr::Add(a, b) => Some(merge(linear_angle(a, coords)?, linear_angle(b, coords)?)),
        Expr::Sub(a, b) => Some(merge(linear_angle(a, coords)?, scale(linear_angle(b, coords)?, -1))),
        Expr::Mul(a, b) => {
            if let Some(k) = int(a) {
                linear_angle(b, coords).map(|x| scale(x, k))
            } else {
                let k = int(b)?;
                linear_angle(a, coords).map(|x| scale(x, k))
            }
        }
        _ => None,
    }
}

fn check_unique<'a>(
    ctx: &Ctx,
    kind: &str,
    names: impl IntoIterator<Item = &'a Spanned<String>>,
    seen: &mut BTreeMap<String, usize>,
) -> Result<(), SpecError> {
    for n in names {
        let line = ctx.line(n.span());
        if let Some(first) = seen.get(n.get_ref()) {
            return Err(ctx.err(
                n.span(),
                format!("{kind} \"{}\"", n.get_ref()),
                ErrorKind::DuplicateName { name: n.get_ref().clone(), first_line: *first },
            ));
        }
        seen.insert(n.get_ref().clone(), line);
    }
    Ok(())
}

/// Resolves and validates a parsed spec, phase by phase: names, frames (parents,
/// cycles, order), bodies, points, links, point masses, drive inertias,
/// configurations, then the numeric checks in every configuration.
pub fn resolve(file: &str, name: &str, src: &str, hash: String, spec: &SpecFile) -> Result<Model, SpecError> {
    let ctx = Ctx { file, lines: Lines::new(src) };
    check_names(&ctx, spec)?;
    let scope = Scope {
        parameters: spec.parameter.iter().map(|p| p.name.get_ref().as_str()).collect(),
        coordinates: spec.coordinate.iter().map(|c| c.name.get_ref().as_str()).collect(),
    };
    let mut r = Resolver {
        ctx,
        scope,
        spec,
        frame_list: spec.frame.iter().map(|f| f.name.get_ref().as_str()).collect(),
        new_index: Vec::new(),
    };
    let frames = r.frames()?;
    let bodies = r.bodies()?;
    let points = r.points()?;
    let links = r.links(&points, &frames)?;
    let point_masses = r.point_masses(&points)?;
    let drive_inertias = r.drive_inertias(&links)?;
    let gravity = sexpr(&r.ctx, &r.scope, &spec.gravity, "spec", "gravity")?;
    let parameters = r.parameters()?;
    let configurations = r.configurations(src, &parameters)?;
    let model = Model {
        file: file.to_string(),
        name: name.to_string(),
        description: spec.description.clone(),
        hash,
        gravity,
        coordinates: spec
            .coordinate
            .iter()
            .map(|c| Coordinate { name: c.name.get_ref().clone(), description: c.description.clone() })
            .collect(),
        parameters,
        frames,
        bodies,
        points,
        links,
        point_masses,
        drive_inertias,
        configurations: configurations.iter().map(|(_, c)| c.clone()).collect(),
    };
    for (span, cfg) in &configurations {
        r.validate(&model, span.clone(), cfg)?;
    }
    Ok(model)
}

/// Phase 1: names unique within their kind, none reserved, at least one coordinate.
fn check_names(ctx: &Ctx, spec: &SpecFile) -> Result<(), SpecError> {
    let mut expr_names = BTreeMap::new();
    check_unique(ctx, "coordinate", spec.coordinate.iter().map(|c| &c.name), &mut expr_names)?;
    check_unique(ctx, "parameter", spec.parameter.iter().map(|p| &p.name), &mut expr_names)?;
    for reserved in ["pi", "sqrt", "sin", "cos"] {
        if let Some(n) = spec
            .coordinate
            .iter()
            .map(|c| &c.name)
            .chain(spec.parameter.iter().map(|p| &p.name))
            .find(|n| n.get_ref() == reserved)
        {
            return Err(ctx.err(
                n.span(),
                format!("parameter \"{reserved}\""),
                ErrorKind::Invalid(format!("`{reserved}` is reserved in expressions")),
            ));
        }
    }
    let mut frame_names = BTreeMap::from([("world".to_string(), 0)]);
    check_unique(ctx, "frame", spec.frame.iter().map(|f| &f.name), &mut frame_names)?;
    check_unique(ctx, "body", spec.body.iter().map(|b| &b.name), &mut BTreeMap::new())?;
    check_unique(ctx, "point", spec.point.iter().map(|p| &p.name), &mut BTreeMap::new())?;
    check_unique(ctx, "link", spec.link.iter().map(|l| &l.name), &mut BTreeMap::new())?;
    check_unique(ctx, "point mass", spec.point_mass.iter().map(|p| &p.name), &mut BTreeMap::new())?;
    check_unique(ctx, "drive inertia", spec.drive_inertia.iter().map(|d| &d.name), &mut BTreeMap::new())?;
    if spec.coordinate.is_empty() {
        return Err(ctx.err(0..0, "spec", ErrorKind::Invalid("no `[[coordinate]]` declared".into())));
    }
    Ok(())
}

/// The state of the resolving phases: the spec, the names usable in expressions and,
/// once the frames are ordered, each declared frame's index in that order.
struct Resolver<'a> {
    ctx: Ctx<'a>,
    scope: Scope<'a>,
    spec: &'a SpecFile,
    frame_list: Vec<&'a str>,
    new_index: Vec<usize>,
}

impl Resolver<'_> {
    /// A frame by name, in declaration order; `None` for `world`.
    fn find_frame(&self, s: &Spanned<String>, entity: &str) -> Result<Option<usize>, SpecError> {
        if s.get_ref() == "world" {
            return Ok(None);
        }
        self.frame_list.iter().position(|f| f == s.get_ref()).map(Some).ok_or_else(|| {
            self.ctx.err(
                s.span(),
                entity,
                ErrorKind::UnknownFrame {
                    name: s.get_ref().clone(),
                    suggestions: closest_names(s.get_ref(), self.frame_list.iter().copied().chain(["world"])),
                },
            )
        })
    }

    /// The frame an entity is fixed in, in the resolved order (not `world`).
    fn frame_of(&self, s: &Spanned<String>, entity: &str) -> Result<usize, SpecError> {
        self.find_frame(s, entity)?.map(|i| self.new_index[i]).ok_or_else(|| {
            self.ctx.err(
                s.span(),
                entity,
                ErrorKind::Invalid("entities must be fixed in a frame other than `world`".into()),
            )
        })
    }

    /// Frames: parents resolved, cycles refused, parents ordered before children.
    fn frames(&mut self) -> Result<Vec<Frame>, SpecError> {
        let spec = self.spec;
        let mut parents = Vec::new();
        for f in &spec.frame {
            parents.push(self.find_frame(&f.parent, &format!("frame \"{}\"", f.name.get_ref()))?);
        }
        let order = self.frame_order(&parents)?;
        self.new_index = vec![0; order.len()];
        for (new, &old) in order.iter().enumerate() {
            self.new_index[old] = new;
        }
        let mut frames = Vec::new();
        for &old in &order {
            let f = &spec.frame[old];
            let entity = format!("frame \"{}\"", f.name.get_ref());
            let offset = match &f.offset {
                Some(o) => vec3(&self.ctx, &self.scope, o, &entity, "offset")?,
                None => [Expr::Num(0.0), Expr::Num(0.0), Expr::Num(0.0)],
            };
            frames.push(Frame {
                name: f.name.get_ref().clone(),
                parent: parents[old].map(|p| self.new_index[p]),
                offset,
                rotation: self.frame_rotation(f, &entity)?,
            });
        }
        Ok(frames)
    }

    /// The frames in an order with every parent before its children (depth first);
    /// a cycle among parents is an error naming it.
    fn frame_order(&self, parents: &[Option<usize>]) -> Result<Vec<usize>, SpecError> {
        let n = self.spec.frame.len();
        let mut order: Vec<usize> = Vec::new();
        let mut state = vec![0u8; n]; // 0 new, 1 on stack, 2 done
        for start in 0..n {
            let mut path = Vec::new();
            let mut cur = Some(start);
            while let Some(i) = cur {
                match state[i] {
                    2 => break,
                    1 => {
                        let pos = path.iter().position(|&p| p == i).expect("on path");
                        let mut cycle: Vec<String> =
                            path[pos..].iter().map(|&p: &usize| self.frame_list[p].to_string()).collect();
                        cycle.push(self.frame_list[i].to_string());
                        let f = &self.spec.frame[i];
                        return Err(self.ctx.err(
                            f.parent.span(),
                            format!("frame \"{}\"", f.name.get_ref()),
                            ErrorKind::FrameCycle { cycle },
                        ));
                    }
                    _ => {
                        state[i] = 1;
                        path.push(i);
                        cur = parents[i];
                    }
                }
            }
            for &p in path.iter().rev() {
                state[p] = 2;
                order.push(p);
            }
        }
        Ok(order)
    }

    /// A frame's rotation: an axis and an angle that is an integer combination of
    /// coordinates plus a constant, or none.
    fn frame_rotation(&self, f: &crate::spec::FrameDecl, entity: &str) -> Result<Option<(Axis, Angle)>, SpecError> {
        let (ctx, scope) = (&self.ctx, &self.scope);
        match (&f.axis, &f.angle) {
            (None, None) => Ok(None),
            (Some(a), Some(angle)) => {
                let ax = axis(ctx, a, entity)?;
                let e = parse_text(ctx, angle.span(), entity, angle.get_ref())?;
                for n in e.names() {
                    if !scope.parameters.contains(&n.as_str()) && !scope.coordinates.contains(&n.as_str()) {
                        return Err(ctx.err(angle.span(), entity, scope.unknown(&n)));
                    }
                }
                let (multiples, consts) = linear_angle(&e, &scope.coordinates).ok_or_else(|| {
                    ctx.err(angle.span(), entity, ErrorKind::NonlinearAngle { text: angle.get_ref().text() })
                })?;
                let constant = consts.into_iter().fold(None, |acc: Option<Expr>, (k, e)| {
                    let term = match k {
                        1 => e,
                        -1 => Expr::Neg(Box::new(e)),
                        k => Expr::Mul(Box::new(Expr::Num(k as f64)), Box::new(e)),
                    };
                    Some(match acc {
                        None => term,
                        Some(a) => Expr::Add(Box::new(a), Box::new(term)),
                    })
                });
                let multiples = multiples.into_iter().filter(|(_, k)| *k != 0).collect();
                Ok(Some((ax, Angle { multiples, constant })))
            }
            (Some(a), None) => Err(ctx.err(a.span(), entity, ErrorKind::Invalid("`axis` needs an `angle`".into()))),
            (None, Some(a)) => Err(ctx.err(a.span(), entity, ErrorKind::Invalid("`angle` needs an `axis`".into()))),
        }
    }

    fn bodies(&self) -> Result<Vec<Body>, SpecError> {
        let (ctx, scope) = (&self.ctx, &self.scope);
        let mut bodies = Vec::new();
        for b in &self.spec.body {
            let entity = format!("body \"{}\"", b.name.get_ref());
            bodies.push(Body {
                name: b.name.get_ref().clone(),
                frame: self.frame_of(&b.frame, &entity)?,
                mass: sexpr(ctx, scope, &b.mass, &entity, "mass")?,
                com: vec3(ctx, scope, &b.com, &entity, "com")?,
                inertia: inertia(ctx, scope, &b.inertia, &b.inertia_diag, &entity, b.name.span())?,
            });
        }
        Ok(bodies)
    }

    fn points(&self) -> Result<Vec<Point>, SpecError> {
        let mut points = Vec::new();
        for p in &self.spec.point {
            let entity = format!("point \"{}\"", p.name.get_ref());
            points.push(Point {
                name: p.name.get_ref().clone(),
                frame: self.frame_of(&p.frame, &entity)?,
                at: vec3(&self.ctx, &self.scope, &p.at, &entity, "at")?,
            });
        }
        Ok(points)
    }

    /// A point by name.
    fn find_point(&self, points: &[Point], s: &Spanned<String>, entity: &str) -> Result<usize, SpecError> {
        points.iter().position(|p| p.name == *s.get_ref()).ok_or_else(|| {
            self.ctx.err(
                s.span(),
                entity,
                ErrorKind::UnknownPoint {
                    name: s.get_ref().clone(),
                    suggestions: closest_names(s.get_ref(), points.iter().map(|p| p.name.as_str())),
                },
            )
        })
    }

    /// Links: pins on two different bodies, a hinge axis, a stroke of two values.
    fn links(&self, points: &[Point], frames: &[Frame]) -> Result<Vec<Link>, SpecError> {
        let (ctx, scope) = (&self.ctx, &self.scope);
        let mut links = Vec::new();
        for l in &self.spec.link {
            let entity = format!("link \"{}\"", l.name.get_ref());
            let from = self.find_point(points, &l.from, &entity)?;
            let to = self.find_point(points, &l.to, &entity)?;
            if points[from].frame == points[to].frame {
                return Err(ctx.err(
                    l.to.span(),
                    &entity,
                    ErrorKind::LinkPinsOnSameBody {
                        from: points[from].name.clone(),
                        to: points[to].name.clone(),
                        frame: frames[points[from].frame].name.clone(),
                    },
                ));
            }
            let stroke = match &l.stroke {
                None => None,
                Some(s) => {
                    if s.get_ref().len() != 2 {
                        return Err(ctx.err(
                            s.span(),
                            &entity,
                            ErrorKind::Invalid("`stroke` must be [min, max]".into()),
                        ));
                    }
                    let lo = param_expr(ctx, scope, s.span(), &entity, "stroke", &s.get_ref()[0])?;
                    let hi = param_expr(ctx, scope, s.span(), &entity, "stroke", &s.get_ref()[1])?;
                    Some([lo, hi])
                }
            };
            links.push(Link {
                name: l.name.get_ref().clone(),
                from,
                to,
                hinge: axis(ctx, &l.hinge_axis, &entity)?,
                mass: sexpr(ctx, scope, &l.mass, &entity, "mass")?,
                com_distance: sexpr(ctx, scope, &l.com_distance, &entity, "com_distance")?,
                inertia: inertia(ctx, scope, &l.inertia, &l.inertia_diag, &entity, l.name.span())?,
                stroke,
            });
        }
        Ok(links)
    }

    fn point_masses(&self, points: &[Point]) -> Result<Vec<PointMass>, SpecError> {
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
    fn drive_inertias(&self, links: &[Link]) -> Result<Vec<DriveInertia>, SpecError> {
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
    fn parameters(&self) -> Result<Vec<Parameter>, SpecError> {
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
    fn configurations(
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
            let mut ranges = vec![[-std::f64::consts::PI, std::f64::consts::PI]; scope.coordinates.len()];
            for (qname, r) in &c.range_deg {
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
                ranges[i] = [lo.to_radians(), hi.to_radians()];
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
    fn validate(&self, model: &Model, span: Range<usize>, cfg: &Configuration) -> Result<(), SpecError> {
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
fn check_inertia(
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
