//! The spec file format (TOML) as written by people: names, expressions as text,
//! byte spans for error messages. [`crate::resolve`] turns it into a [`crate::model::Model`].

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use crate::error::{ErrorKind, SpecError};

/// A scalar in the spec: an expression string or a plain number.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum ExprText {
    /// An integer literal.
    Int(i64),
    /// A float literal.
    Float(f64),
    /// An expression.
    Text(String),
}

impl ExprText {
    /// The expression as text.
    pub fn text(&self) -> String {
        match self {
            ExprText::Int(i) => i.to_string(),
            ExprText::Float(f) => format!("{f:?}"),
            ExprText::Text(t) => t.clone(),
        }
    }
}

/// A spanned scalar expression.
pub type SExpr = Spanned<ExprText>;

/// The whole spec file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecFile {
    /// Another spec file (beside this one) that this one extends: its coordinates come
    /// after this file's, its frames hang from this file's `attach` frame instead of
    /// `world`, and its parameters, bodies, points, links, point masses, drive inertias
    /// and configurations come first ([`merge`]).
    #[serde(default)]
    pub extends: Option<Spanned<String>>,
    /// The frame of this file that the extended spec's `world` becomes (with `extends`).
    #[serde(default)]
    pub attach: Option<Spanned<String>>,
    /// One line saying what machine this is.
    pub description: String,
    /// Magnitude of the gravitational acceleration [m/s²]; gravity acts along -z of `world`
    /// (an extending spec takes the extended one's).
    #[serde(default)]
    pub gravity: Option<SExpr>,
    /// Generalized coordinates, in order.
    #[serde(default)]
    pub coordinate: Vec<CoordinateDecl>,
    /// Parameters (appendix E.1 names), with units.
    #[serde(default)]
    pub parameter: Vec<ParameterDecl>,
    /// Frames; `world` is implicit.
    #[serde(default)]
    pub frame: Vec<FrameDecl>,
    /// Rigid bodies fixed in frames.
    #[serde(default)]
    pub body: Vec<BodyDecl>,
    /// Named points fixed in frames.
    #[serde(default)]
    pub point: Vec<PointDecl>,
    /// Link bodies (actuator housings) pinned at one point and aimed at another.
    #[serde(default)]
    pub link: Vec<LinkDecl>,
    /// Point masses at named points.
    #[serde(default)]
    pub point_mass: Vec<PointMassDecl>,
    /// Drive inertias reflected onto a coordinate rate or a link length rate.
    #[serde(default)]
    pub drive_inertia: Vec<DriveInertiaDecl>,
    /// Named configurations.
    #[serde(default)]
    pub configuration: BTreeMap<String, ConfigurationDecl>,
}

/// A generalized coordinate: an angle (radians) or, with `kind = "translation"`, a
/// distance (metres).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoordinateDecl {
    /// Name, for example `theta1`.
    pub name: Spanned<String>,
    /// What it measures.
    #[serde(default)]
    pub description: String,
    /// `rotation` (the default) or `translation`.
    #[serde(default)]
    pub kind: Option<Spanned<String>>,
}

/// A parameter declaration.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterDecl {
    /// Name, as in appendix E.1.
    pub name: Spanned<String>,
    /// SI unit, for example `m`, `kg`, `kg m^2`, `1`.
    pub unit: String,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// Admissible values `[min, max]`, inclusive (default: any finite value).
    pub range: Option<Spanned<[f64; 2]>>,
    /// Whether the value must be strictly positive (with `range`: above 0 and up to its max).
    #[serde(default)]
    pub positive: bool,
}

/// A frame: parent, fixed offset in the parent, optional rotation about a local axis.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameDecl {
    /// Name.
    pub name: Spanned<String>,
    /// Parent frame (`world` for the root).
    pub parent: Spanned<String>,
    /// Origin in the parent frame \[m\].
    #[serde(default)]
    pub offset: Option<Spanned<Vec<ExprText>>>,
    /// Axis of rotation, `x`, `y` or `z` of the parent, after the offset.
    #[serde(default)]
    pub axis: Option<Spanned<String>>,
    /// Rotation angle \[rad\]: integer combination of coordinates plus a constant.
    #[serde(default)]
    pub angle: Option<SExpr>,
    /// A translation coordinate the frame slides by along `axis` of the parent, after
    /// the offset (instead of an `angle`).
    #[serde(default)]
    pub slide: Option<Spanned<String>>,
}

/// A rigid body.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyDecl {
    /// Name.
    pub name: Spanned<String>,
    /// Frame the body is fixed in.
    pub frame: Spanned<String>,
    /// Mass \[kg\].
    pub mass: SExpr,
    /// Centre of mass in the frame \[m\].
    pub com: Spanned<Vec<ExprText>>,
    /// Inertia tensor about the centre of mass, in frame axes [kg m²].
    #[serde(default)]
    pub inertia: Option<Spanned<Vec<Vec<ExprText>>>>,
    /// Principal inertias about the frame axes through the centre of mass [kg m²].
    #[serde(default)]
    pub inertia_diag: Option<Spanned<Vec<ExprText>>>,
}

/// A named point.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointDecl {
    /// Name.
    pub name: Spanned<String>,
    /// Frame the point is fixed in.
    pub frame: Spanned<String>,
    /// Position in the frame \[m\].
    pub at: Spanned<Vec<ExprText>>,
}

/// A link body between two pins.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkDecl {
    /// Name.
    pub name: Spanned<String>,
    /// Pin the link is hinged at (its housing's base).
    pub from: Spanned<String>,
    /// Pin the link points at (its rod end).
    pub to: Spanned<String>,
    /// Hinge axis of the `from` pin, `x`, `y` or `z` of that pin's frame.
    pub hinge_axis: Spanned<String>,
    /// Mass \[kg\].
    pub mass: SExpr,
    /// Distance of the centre of mass from the `from` pin along the line \[m\].
    pub com_distance: SExpr,
    /// Inertia tensor about the centre of mass in link axes [kg m²].
    #[serde(default)]
    pub inertia: Option<Spanned<Vec<Vec<ExprText>>>>,
    /// Principal inertias in link axes [kg m²].
    #[serde(default)]
    pub inertia_diag: Option<Spanned<Vec<ExprText>>>,
    /// Stroke limits `[min, max]` of the pin-to-pin length \[m\].
    #[serde(default)]
    pub stroke: Option<Spanned<Vec<ExprText>>>,
}

/// A point mass.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointMassDecl {
    /// Name.
    pub name: Spanned<String>,
    /// The point it sits at.
    pub at: Spanned<String>,
    /// Mass \[kg\].
    pub mass: SExpr,
}

/// A drive inertia reflected onto a coordinate rate or a link length rate.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveInertiaDecl {
    /// Name.
    pub name: Spanned<String>,
    /// Coordinate whose rate the inertia is reflected onto [kg m²].
    #[serde(default)]
    pub coordinate: Option<Spanned<String>>,
    /// Link whose length rate the inertia is reflected onto \[kg\].
    #[serde(default)]
    pub link: Option<Spanned<String>>,
    /// The reflected inertia.
    pub inertia: SExpr,
}

/// A named configuration: a value for every parameter, and joint ranges.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigurationDecl {
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// Parameter values, SI units.
    #[serde(default)]
    pub values: BTreeMap<String, Spanned<f64>>,
    /// Range `[min, max]` of each rotation coordinate in degrees, for sampling and sweeps.
    #[serde(default)]
    pub range_deg: BTreeMap<String, Spanned<[f64; 2]>>,
    /// Range `[min, max]` of each translation coordinate in metres.
    #[serde(default)]
    pub range_m: BTreeMap<String, Spanned<[f64; 2]>>,
}

/// The line index of a spec's text (one implementation with the runtime's).
pub use knuckle_naming::Lines;

/// Parses spec text. `file` is used in error messages.
pub fn parse(file: &str, src: &str) -> Result<SpecFile, SpecError> {
    toml::from_str(src).map_err(|e| {
        let line = e.span().map_or(0, |s| Lines::new(src).line(s.start));
        SpecError {
            file: file.to_string(),
            line,
            entity: "spec".into(),
            kind: ErrorKind::Syntax(e.message().to_string()),
        }
    })
}

/// `ext`, a spec that extends `base` (its `extends`), merged with it into one spec:
/// `ext`'s coordinates, then `base`'s (so a floating base's six come ahead of the
/// crane's); `base`'s parameters, bodies, points, links, point masses and drive
/// inertias, then `ext`'s; `ext`'s frames, then `base`'s, those whose parent is `world`
/// hanging from `ext`'s `attach` frame instead; `base`'s gravity; `ext`'s description;
/// each configuration of `base` with the values and ranges of `ext`'s configuration of
/// the same name added. `ext` was parsed from the text `src` of `file` behind `start`
/// bytes of padding; errors name `file` and the line in `src`.
pub fn merge(file: &str, src: &str, start: usize, mut base: SpecFile, ext: SpecFile) -> Result<SpecFile, SpecError> {
    let lines = Lines::new(src);
    let err = |span: std::ops::Range<usize>, entity: &str, why: String| SpecError {
        file: file.to_string(),
        line: lines.line(span.start.saturating_sub(start)),
        entity: entity.to_string(),
        kind: ErrorKind::Invalid(why),
    };
    let extends = ext.extends.as_ref().expect("an extending spec");
    if let Some(e) = &base.extends {
        return Err(err(
            extends.span(),
            "spec",
            format!(
                "`{}` extends `{}` in turn: a spec can extend one that extends nothing",
                extends.get_ref(),
                e.get_ref()
            ),
        ));
    }
    let Some(attach) = ext.attach.clone() else {
        return Err(err(
            extends.span(),
            "spec",
            "`extends` needs `attach`, the frame the extended spec's world becomes".into(),
        ));
    };
    if let Some(g) = &ext.gravity {
        return Err(err(g.span(), "spec", format!("`gravity` comes from `{}`, the extended spec", extends.get_ref())));
    }
    for f in &mut base.frame {
        if f.parent.get_ref() == "world" {
            f.parent = Spanned::new(attach.span(), attach.get_ref().clone());
        }
    }
    for (name, c) in ext.configuration {
        let Some(target) = base.configuration.get_mut(&name) else {
            // toml's spans do not cover a table opened by a dotted header alone: its header
            // is found in the text.
            let header = format!("[configuration.{name}");
            let span = src.find(&header).map_or(extends.span(), |at| start + at..start + at);
            return Err(err(
                span,
                &format!("configuration \"{name}\""),
                format!("`{}` has no configuration `{name}` to add to", extends.get_ref()),
            ));
        };
        target.values.extend(c.values);
        target.range_deg.extend(c.range_deg);
        target.range_m.extend(c.range_m);
    }
    let mut coordinate = ext.coordinate;
    coordinate.extend(base.coordinate);
    let mut frame = ext.frame;
    frame.extend(base.frame);
    base.parameter.extend(ext.parameter);
    base.body.extend(ext.body);
    base.point.extend(ext.point);
    base.link.extend(ext.link);
    base.point_mass.extend(ext.point_mass);
    base.drive_inertia.extend(ext.drive_inertia);
    Ok(SpecFile {
        extends: ext.extends,
        attach: Some(attach),
        description: ext.description,
        gravity: base.gravity,
        coordinate,
        parameter: base.parameter,
        frame,
        body: base.body,
        point: base.point,
        link: base.link,
        point_mass: base.point_mass,
        drive_inertia: base.drive_inertia,
        configuration: base.configuration,
    })
}
