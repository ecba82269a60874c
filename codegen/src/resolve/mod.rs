//! Compiler phases 1 and 2: resolve names to indices and validate the spec.
//! Every error names the file, the line and the entity at fault.
//!
//! Files: this one resolves the spec as a whole (names, then each table in turn);
//! `geometry.rs` resolves its frames, bodies, points and links, `tables.rs` its point
//! masses, drive inertias, parameters and configurations and validates them.

mod geometry;
mod tables;

use std::collections::BTreeMap;
use std::ops::Range;

use toml::Spanned;

use crate::error::{closest_names, ErrorKind, SpecError};
use crate::expr::Expr;
use crate::model::*;
use crate::spec::{ExprText, Lines, SExpr, SpecFile};

/// The text a spec was parsed from: one file, or an extended spec's file and, from byte
/// `start` on (after a newline), the extending one's.
pub struct Source<'a> {
    /// The (first) file, as named in errors.
    pub file: &'a str,
    /// The whole text.
    pub text: &'a str,
    /// The extending file's name and the byte where its text starts.
    pub extension: Option<(&'a str, usize)>,
}

struct Ctx<'a> {
    file: &'a str,
    lines: Lines,
    /// The extending file, the byte its text starts at and the lines before it.
    extension: Option<(&'a str, usize, usize)>,
}

impl Ctx<'_> {
    fn err(&self, span: Range<usize>, entity: impl Into<String>, kind: ErrorKind) -> SpecError {
        let (file, line) = self.place(span);
        SpecError { file: file.to_string(), line, entity: entity.into(), kind }
    }
    fn line(&self, span: Range<usize>) -> usize {
        self.place(span).1
    }
    /// The file and the 1-based line of the text at `span`.
    fn place(&self, span: Range<usize>) -> (&str, usize) {
        match self.extension {
            Some((file, start, before)) if span.start >= start => (file, self.lines.line(span.start) - before),
            _ => (self.file, self.lines.line(span.start)),
        }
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
pub fn resolve(source: &Source, name: &str, hash: String, spec: &SpecFile) -> Result<Model, SpecError> {
    let (file, src) = (source.extension.map_or(source.file, |(f, _)| f), source.text);
    let lines = Lines::new(src);
    let extension = source.extension.map(|(f, start)| (f, start, lines.line(start) - 1));
    let ctx = Ctx { file: source.file, lines, extension };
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
    let coordinates = r.coordinates()?;
    let frames = r.frames()?;
    let bodies = r.bodies()?;
    let points = r.points()?;
    let links = r.links(&points, &frames)?;
    let point_masses = r.point_masses(&points)?;
    let drive_inertias = r.drive_inertias(&links)?;
    let gravity = match &spec.gravity {
        Some(g) => sexpr(&r.ctx, &r.scope, g, "spec", "gravity")?,
        None => return Err(r.ctx.err(0..0, "spec", ErrorKind::Invalid("no `gravity` given".into()))),
    };
    let parameters = r.parameters()?;
    let configurations = r.configurations(src, &parameters)?;
    let model = Model {
        file: file.to_string(),
        name: name.to_string(),
        description: spec.description.clone(),
        hash,
        extends: spec.extends.as_ref().map(|e| e.get_ref().clone()),
        gravity,
        coordinates,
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
    /// The coordinates with their kinds (`rotation` by default, or `translation`).
    fn coordinates(&self) -> Result<Vec<Coordinate>, SpecError> {
        self.spec
            .coordinate
            .iter()
            .map(|c| {
                let kind = match c.kind.as_ref().map(|k| (k.get_ref().as_str(), k.span())) {
                    None | Some(("rotation", _)) => CoordinateKind::Rotation,
                    Some(("translation", _)) => CoordinateKind::Translation,
                    Some((other, span)) => {
                        return Err(self.ctx.err(
                            span,
                            format!("coordinate \"{}\"", c.name.get_ref()),
                            ErrorKind::Invalid(format!(
                                "kind `{other}`: a coordinate is a `rotation` or a `translation`"
                            )),
                        ))
                    }
                };
                Ok(Coordinate { name: c.name.get_ref().clone(), description: c.description.clone(), kind })
            })
            .collect()
    }

    /// Whether the coordinate named `name` is a translation.
    fn is_translation(&self, name: &str) -> bool {
        self.spec
            .coordinate
            .iter()
            .find(|c| c.name.get_ref() == name)
            .is_some_and(|c| c.kind.as_ref().is_some_and(|k| k.get_ref() == "translation"))
    }
}
