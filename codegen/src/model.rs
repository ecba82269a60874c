//! The resolved, validated model: names turned into indices, expressions parsed,
//! frames in topological order. Produced by [`crate::resolve`], consumed by
//! [`crate::derive`] and [`crate::emit`].

use crate::expr::Expr;

/// A principal axis of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// x
    X,
    /// y
    Y,
    /// z
    Z,
}

impl Axis {
    /// Index 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
    /// Name as written in specs.
    pub fn name(self) -> &'static str {
        ["x", "y", "z"][self.index()]
    }
}

/// A rotation angle `Σ kᵢ qᵢ + constant`.
#[derive(Debug, Clone)]
pub struct Angle {
    /// Integer multiples of the coordinates, by coordinate index.
    pub multiples: Vec<(usize, i64)>,
    /// The constant part (parameters only), if any.
    pub constant: Option<Expr>,
}

/// What a coordinate measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoordinateKind {
    /// An angle \[rad\]: it enters through its sine and cosine.
    Rotation,
    /// A distance \[m\]: it enters as itself (a frame's slide).
    Translation,
}

/// A generalized coordinate.
#[derive(Debug, Clone)]
pub struct Coordinate {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Angle or distance.
    pub kind: CoordinateKind,
}

/// A declared parameter.
#[derive(Debug, Clone)]
pub struct Parameter {
    /// Name.
    pub name: String,
    /// SI unit.
    pub unit: String,
    /// Description.
    pub description: String,
    /// Admissible values `[min, max]`, inclusive; a min of `f64::MIN_POSITIVE` means
    /// strictly positive.
    pub range: [f64; 2],
}

/// A frame, with its parent resolved (None: world).
#[derive(Debug, Clone)]
pub struct Frame {
    /// Name.
    pub name: String,
    /// Index of the parent frame in [`Model::frames`]; `None` is world.
    pub parent: Option<usize>,
    /// Origin in the parent.
    pub offset: [Expr; 3],
    /// Rotation about a parent axis.
    pub rotation: Option<(Axis, Angle)>,
    /// Translation along a parent axis by a translation coordinate (by index), after the
    /// offset.
    pub slide: Option<(Axis, usize)>,
}

/// A rigid body fixed in a frame.
#[derive(Debug, Clone)]
pub struct Body {
    /// Name.
    pub name: String,
    /// Frame index.
    pub frame: usize,
    /// Mass.
    pub mass: Expr,
    /// Centre of mass in the frame.
    pub com: [Expr; 3],
    /// Inertia tensor about the centre of mass in frame axes.
    pub inertia: [[Expr; 3]; 3],
}

/// A named point fixed in a frame.
#[derive(Debug, Clone)]
pub struct Point {
    /// Name.
    pub name: String,
    /// Frame index.
    pub frame: usize,
    /// Position in the frame.
    pub at: [Expr; 3],
}

/// A link body hinged at one pin and aimed at another.
#[derive(Debug, Clone)]
pub struct Link {
    /// Name.
    pub name: String,
    /// Point index of the hinge pin.
    pub from: usize,
    /// Point index of the aimed-at pin.
    pub to: usize,
    /// Hinge axis in the frame of `from`.
    pub hinge: Axis,
    /// Mass.
    pub mass: Expr,
    /// Distance of the centre of mass from `from` along the line.
    pub com_distance: Expr,
    /// Inertia tensor about the centre of mass in link axes.
    pub inertia: [[Expr; 3]; 3],
    /// Stroke limits `[min, max]` of the length.
    pub stroke: Option<[Expr; 2]>,
}

/// A point mass at a named point.
#[derive(Debug, Clone)]
pub struct PointMass {
    /// Name.
    pub name: String,
    /// Point index.
    pub at: usize,
    /// Mass.
    pub mass: Expr,
}

/// Where a reflected drive inertia acts.
#[derive(Debug, Clone, Copy)]
pub enum DriveTarget {
    /// On a coordinate's rate.
    Coordinate(usize),
    /// On a link's length rate.
    Link(usize),
}

/// A reflected drive inertia.
#[derive(Debug, Clone)]
pub struct DriveInertia {
    /// Name.
    pub name: String,
    /// Where it acts.
    pub target: DriveTarget,
    /// The inertia [kg m²] on a coordinate, \[kg\] on a link.
    pub inertia: Expr,
}

/// A named configuration.
#[derive(Debug, Clone)]
pub struct Configuration {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Value of every parameter, by parameter index.
    pub values: Vec<f64>,
    /// Range of every coordinate, \[rad\] or \[m\] by its kind, by coordinate index.
    pub ranges: Vec<[f64; 2]>,
}

impl Configuration {
    /// Evaluates a parameter expression in this configuration.
    pub fn eval(&self, model: &Model, e: &Expr) -> f64 {
        e.eval(&|n| self.values[model.parameter_index(n).expect("resolved name")])
    }
}

/// The resolved model of one spec file.
#[derive(Debug, Clone)]
pub struct Model {
    /// Spec file path as given.
    pub file: String,
    /// Module name (the file stem).
    pub name: String,
    /// Description.
    pub description: String,
    /// Hex SHA-256 of the spec text (with `extends`: of the extended text, a newline and
    /// its own).
    pub hash: String,
    /// The spec file this one extends, as its `extends` names it (beside it).
    pub extends: Option<String>,
    /// Gravitational acceleration.
    pub gravity: Expr,
    /// Coordinates.
    pub coordinates: Vec<Coordinate>,
    /// Parameters.
    pub parameters: Vec<Parameter>,
    /// Frames, parents before children.
    pub frames: Vec<Frame>,
    /// Bodies.
    pub bodies: Vec<Body>,
    /// Points.
    pub points: Vec<Point>,
    /// Links.
    pub links: Vec<Link>,
    /// Point masses.
    pub point_masses: Vec<PointMass>,
    /// Drive inertias.
    pub drive_inertias: Vec<DriveInertia>,
    /// Configurations, sorted by name.
    pub configurations: Vec<Configuration>,
}

impl Model {
    /// Index of a parameter by name.
    pub fn parameter_index(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }
    /// Index of a coordinate by name.
    pub fn coordinate_index(&self, name: &str) -> Option<usize> {
        self.coordinates.iter().position(|c| c.name == name)
    }
}
