//! Errors of the spec compiler. Every error names the spec file, the line and
//! the entity at fault.

use crate::expr::ParseError;

/// An error found while compiling a kinematics spec.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{file}:{line}: {entity}: {kind}")]
pub struct SpecError {
    /// The spec file, as given to the compiler.
    pub file: String,
    /// 1-based line in the spec file (0 when the fault has no single line).
    pub line: usize,
    /// The entity at fault, for example `frame "lower_arm"`.
    pub entity: String,
    /// What is wrong.
    pub kind: ErrorKind,
}

/// What is wrong with a spec entity.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ErrorKind {
    /// The TOML itself could not be read or does not follow the schema.
    #[error("{0}")]
    Syntax(String),
    /// Two entities of the same kind (or a frame and `world`) share a name.
    #[error("duplicate name `{name}` (first defined on line {first_line})")]
    DuplicateName {
        /// The repeated name.
        name: String,
        /// Line of the first definition.
        first_line: usize,
    },
    /// A reference to a frame that does not exist.
    #[error("unknown frame `{name}`{}", suggest(.suggestions))]
    UnknownFrame {
        /// The unknown name.
        name: String,
        /// Known names close to it.
        suggestions: Vec<String>,
    },
    /// A reference to a point that does not exist.
    #[error("unknown point `{name}`{}", suggest(.suggestions))]
    UnknownPoint {
        /// The unknown name.
        name: String,
        /// Known names close to it.
        suggestions: Vec<String>,
    },
    /// A reference to a link that does not exist.
    #[error("unknown link `{name}`{}", suggest(.suggestions))]
    UnknownLink {
        /// The unknown name.
        name: String,
        /// Known names close to it.
        suggestions: Vec<String>,
    },
    /// An expression or configuration names a parameter that is not declared.
    #[error("unknown parameter `{name}`{}", suggest(.suggestions))]
    UnknownParameter {
        /// The unknown name.
        name: String,
        /// Known names close to it.
        suggestions: Vec<String>,
    },
    /// A reference to a generalized coordinate that does not exist.
    #[error("unknown coordinate `{name}`{}", suggest(.suggestions))]
    UnknownCoordinate {
        /// The unknown name.
        name: String,
        /// Known names close to it.
        suggestions: Vec<String>,
    },
    /// The parents of some frames form a cycle.
    #[error("frame parents form a cycle: {}", .cycle.join(" -> "))]
    FrameCycle {
        /// The frames on the cycle, first repeated at the end.
        cycle: Vec<String>,
    },
    /// An expression could not be parsed.
    #[error("cannot parse expression `{text}`: {error}")]
    BadExpression {
        /// The expression text.
        text: String,
        /// Why.
        error: ParseError,
    },
    /// An expression that must be constant in q refers to a coordinate.
    #[error("`{field}` depends on coordinate `{coordinate}`; only parameters are allowed here")]
    DependsOnCoordinate {
        /// The field.
        field: String,
        /// The coordinate.
        coordinate: String,
    },
    /// A rotation angle that is not an integer combination of coordinates plus a constant.
    #[error("rotation angle `{text}` must be an integer combination of coordinates plus a parameter expression")]
    NonlinearAngle {
        /// The angle text.
        text: String,
    },
    /// A mass that is zero or negative in some configuration.
    #[error("mass `{text}` is {value} kg in configuration `{configuration}`; masses must be positive")]
    NonPositiveMass {
        /// The mass expression.
        text: String,
        /// Its value.
        value: f64,
        /// The configuration.
        configuration: String,
    },
    /// A point mass that is negative (or not a number) in some configuration.
    #[error(
        "point mass `{text}` is {value} kg in configuration `{configuration}`; point masses must be zero or positive"
    )]
    NegativePointMass {
        /// The mass expression.
        text: String,
        /// Its value.
        value: f64,
        /// The configuration.
        configuration: String,
    },
    /// A parameter's range that is empty or not a range.
    #[error("range {min}..{max} of `{name}` is empty")]
    EmptyRange {
        /// The parameter.
        name: String,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// A configuration value outside its parameter's range.
    #[error("`{name}` = {value} in configuration `{configuration}` is outside its range {range}")]
    OutOfRange {
        /// The parameter.
        name: String,
        /// Its value.
        value: f64,
        /// The range, as text.
        range: String,
        /// The configuration.
        configuration: String,
    },
    /// An inertia (or reflected drive inertia) that is negative in some configuration.
    #[error("`{field}` is {value} in configuration `{configuration}`; it must not be negative")]
    NegativeInertia {
        /// The field.
        field: String,
        /// Its value.
        value: f64,
        /// The configuration.
        configuration: String,
    },
    /// An inertia tensor whose (i, j) and (j, i) entries differ.
    #[error("inertia tensor is not symmetric: entry ({i}, {j}) = {a} but ({j}, {i}) = {b} in configuration `{configuration}`")]
    AsymmetricInertia {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// Value at (i, j).
        a: f64,
        /// Value at (j, i).
        b: f64,
        /// The configuration.
        configuration: String,
    },
    /// Both pins of a link are on the same frame, so its length never changes.
    #[error("both pins `{from}` and `{to}` are on frame `{frame}`; a link must join two bodies")]
    LinkPinsOnSameBody {
        /// First pin.
        from: String,
        /// Second pin.
        to: String,
        /// Their common frame.
        frame: String,
    },
    /// The pin-to-pin line of a link leaves the plane normal to its hinge axis.
    #[error("the line from `{from}` to `{to}` is not perpendicular to the hinge axis `{axis}` of frame `{frame}`")]
    LinkOffHingePlane {
        /// First pin.
        from: String,
        /// Second pin.
        to: String,
        /// The hinge axis.
        axis: String,
        /// The frame of the first pin.
        frame: String,
    },
    /// A configuration lacks a value for a parameter.
    #[error("configuration `{configuration}` gives no value for parameter `{name}`")]
    MissingParameter {
        /// The configuration.
        configuration: String,
        /// The parameter.
        name: String,
    },
    /// A value or field is out of its allowed set.
    #[error("{0}")]
    Invalid(String),
}

/// A range as text: `[a, b]`, `(0, b]` for a strictly positive one, `∞` for no bound.
pub fn range_text([lo, hi]: [f64; 2]) -> String {
    let bound = |v: f64| {
        if v.is_infinite() {
            if v > 0.0 {
                "∞".to_string()
            } else {
                "-∞".to_string()
            }
        } else {
            format!("{v}")
        }
    };
    let open = if lo == f64::MIN_POSITIVE {
        "(0".to_string()
    } else if lo.is_infinite() {
        "(-∞".to_string()
    } else {
        format!("[{}", bound(lo))
    };
    let close = if hi.is_infinite() { "∞)".to_string() } else { format!("{}]", bound(hi)) };
    format!("{open}, {close}")
}

fn suggest(s: &[String]) -> String {
    if s.is_empty() {
        String::new()
    } else {
        format!(" (did you mean {}?)", s.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "))
    }
}

/// Names in `known` closest to `name`, best first (the one implementation the runtime
/// shares: `knuckle_naming::closest`).
pub fn closest_names<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    knuckle_naming::closest(name, known)
}

/// Something went wrong in the derivation or emission, after the spec was accepted.
#[derive(Debug, Clone, thiserror::Error)]
pub enum CodegenError {
    /// The spec is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// The symbolic back end failed.
    #[error("{file}: symbolic derivation failed: {message}")]
    Derivation {
        /// The spec file.
        file: String,
        /// What failed.
        message: String,
    },
    /// The emitted Rust did not parse back (a generator bug).
    #[error("{file}: emitted code does not parse: {message}")]
    Emission {
        /// The spec file.
        file: String,
        /// What failed.
        message: String,
    },
    /// Reading a spec or writing generated code failed.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The error.
        message: String,
    },
}
