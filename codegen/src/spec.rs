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
    /// One line saying what machine this is.
    pub description: String,
    /// Magnitude of the gravitational acceleration [m/s²]; gravity acts along -z of `world`.
    pub gravity: SExpr,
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

/// A generalized coordinate (an angle, radians).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoordinateDecl {
    /// Name, for example `theta1`.
    pub name: Spanned<String>,
    /// What it measures.
    #[serde(default)]
    pub description: String,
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
    pub values: BTreeMap<String, Spanned<f64>>,
    /// Range `[min, max]` of each coordinate in degrees, for sampling and sweeps.
    #[serde(default)]
    pub range_deg: BTreeMap<String, Spanned<[f64; 2]>>,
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
