//! `modelDescription.xml` and the variable documentation, written from the variable
//! table ([`crate::fmi::variables`]), and the units' SI base-unit exponents.

use std::fmt::Write;

use crate::fmi::variables::{start, variables, Causality, Start, Type, Variable};
use crate::fmi::{guid, MODEL_IDENTIFIER};
use crate::spec::{crane, Configuration};

/// Exponents of kg, m, s, A, K, mol, cd, rad and a factor: an FMI 2 `BaseUnit`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseUnit {
    /// Exponents of kg, m, s, A, K, mol, cd, rad.
    pub exponents: [i32; 8],
    /// Factor to the base units (1 for SI-coherent units; 2π/60 for rpm).
    pub factor: f64,
}

const BASE_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

/// The base units of one symbol.
fn symbol(s: &str) -> Option<BaseUnit> {
    let e = |kg, m, s, a, rad| BaseUnit { exponents: [kg, m, s, a, 0, 0, 0, rad], factor: 1.0 };
    Some(match s {
        "kg" => e(1, 0, 0, 0, 0),
        "m" => e(0, 1, 0, 0, 0),
        "s" => e(0, 0, 1, 0, 0),
        "A" => e(0, 0, 0, 1, 0),
        "rad" => e(0, 0, 0, 0, 1),
        "N" => e(1, 1, -2, 0, 0),
        "J" => e(1, 2, -2, 0, 0),
        "W" => e(1, 2, -3, 0, 0),
        "Pa" => e(1, -1, -2, 0, 0),
        "V" => e(1, 2, -3, -1, 0),
        "ohm" => e(1, 2, -3, -2, 0),
        "H" => e(1, 2, -2, -2, 0),
        "rpm" => BaseUnit { factor: 2.0 * std::f64::consts::PI / 60.0, ..e(0, 0, -1, 0, 1) },
        "1" => e(0, 0, 0, 0, 0),
        _ => return None,
    })
}

/// The base units of a unit as knuckle writes them: symbols separated by spaces, each
/// with an optional `^n`, one optional `/` after which everything divides (`N m s/rad`,
/// `m/s^2`, `kg/m^3`, `1/A`).
pub fn base_unit(unit: &str) -> Option<BaseUnit> {
    let mut out = BaseUnit { exponents: [0; 8], factor: 1.0 };
    let (num, den) = match unit.split_once('/') {
        Some((n, d)) => (n, Some(d)),
        None => (unit, None),
    };
    for (part, sign) in [(num, 1), (den.unwrap_or(""), -1)] {
        for token in part.split_whitespace() {
            let (s, power) = match token.split_once('^') {
                Some((s, p)) => (s, p.parse::<i32>().ok()?),
                None => (token, 1),
            };
            let b = symbol(s)?;
            for (o, e) in out.exponents.iter_mut().zip(b.exponents) {
                *o += sign * power * e;
            }
            out.factor *= b.factor.powi(sign * power);
        }
    }
    Some(out)
}

use crate::io::xml_escape as escape;

/// A real as XML text: the shortest that round-trips.
fn real(v: f64) -> String {
    format!("{v:?}").trim_end_matches(".0").to_string()
}

/// The start value of `v` as text (none for a calculated output).
fn start_text(v: &Variable, configuration: Configuration) -> Option<String> {
    match start(v, configuration) {
        Start::None => None,
        Start::Real(r) => Some(real(r)),
        Start::Boolean(b) => Some(b.to_string()),
        Start::String(s) => Some(s),
    }
}

fn units() -> Vec<&'static str> {
    let mut units: Vec<&'static str> = variables().iter().map(|v| v.unit).filter(|u| !u.is_empty()).collect();
    units.sort_unstable();
    units.dedup();
    units
}

/// 1-based index of the variable in `ModelVariables`.
fn index(v: &Variable) -> usize {
    v.value_reference as usize + 1
}

/// `modelDescription.xml` for an FMU whose parameters start at `configuration`'s values.
pub fn model_description(configuration: Configuration) -> String {
    let mut x = String::new();
    let spec = crane().info;
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="knuckle" guid="{}" description="{}" author="knuckle" version="{}" generationTool="knuckle {} (knuckle fmu)" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        guid(configuration),
        escape(&format!(
            "3-DOF marine knuckle-boom crane (slew, lower arm, upper arm) with screw actuators, slewing ring, PID \
             motor controllers and optional hoisting wire, winch and brake; spec {} (sha256 {}); parameters start \
             at configuration `{}`",
            spec.file,
            spec.sha256,
            configuration.name()
        )),
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#
    );
    let _ = writeln!(x, "  <UnitDefinitions>");
    for u in units() {
        let b = base_unit(u).unwrap_or_else(|| panic!("unit `{u}` has no base-unit definition"));
        let mut attrs = String::new();
        for (name, e) in BASE_NAMES.iter().zip(b.exponents) {
            if e != 0 {
                let _ = write!(attrs, r#" {name}="{e}""#);
            }
        }
        if b.factor != 1.0 {
            let _ = write!(attrs, r#" factor="{}""#, real(b.factor));
        }
        let _ = writeln!(x, r#"    <Unit name="{}"><BaseUnit{attrs}/></Unit>"#, escape(u));
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    let _ = writeln!(x, "  <LogCategories>");
    for (name, what) in [
        ("logStatusWarning", "warnings: a set-point clamped to -1..1"),
        ("logStatusError", "errors: a bad parameter, a call in the wrong state, a step that failed"),
        ("logStatusFatal", "a panic caught at the FMU boundary"),
        ("logCalls", "every call of the FMI functions that changes the simulation (with debug logging on)"),
    ] {
        let _ = writeln!(x, r#"    <Category name="{name}" description="{what}"/>"#);
    }
    let _ = writeln!(x, "  </LogCategories>");
    let _ = writeln!(x, r#"  <DefaultExperiment startTime="0" stopTime="10" tolerance="1e-6"/>"#);
    let _ = writeln!(x, "  <ModelVariables>");
    for v in variables() {
        let (causality, variability, initial) = match (v.causality, v.kind) {
            (Causality::Parameter, _) => ("parameter", "fixed", Some("exact")),
            (Causality::Input, _) => ("input", "continuous", None),
            (Causality::Output, Type::Boolean) => ("output", "discrete", Some("calculated")),
            (Causality::Output, _) => ("output", "continuous", Some("calculated")),
        };
        let _ = write!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{causality}" variability="{variability}""#,
            escape(&v.name),
            v.value_reference,
            escape(&v.description)
        );
        if let Some(i) = initial {
            let _ = write!(x, r#" initial="{i}""#);
        }
        let _ = write!(x, ">");
        let start = start_text(v, configuration).map_or(String::new(), |t| format!(r#" start="{}""#, escape(&t)));
        let unit = if v.unit.is_empty() { String::new() } else { format!(r#" unit="{}""#, escape(v.unit)) };
        let element = match v.kind {
            Type::Real => format!("<Real{unit}{start}/>"),
            Type::Boolean => format!("<Boolean{start}/>"),
            Type::String => format!("<String{start}/>"),
        };
        let _ = writeln!(x, "{element}</ScalarVariable>");
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let _ = writeln!(x, "  <ModelStructure>");
    let _ = writeln!(x, "    <Outputs>");
    let outputs: Vec<&Variable> = variables().iter().filter(|v| v.causality == Causality::Output).collect();
    for v in &outputs {
        // Outputs of the state alone do not feed through from the inputs.
        let deps = if v.feedthrough { String::new() } else { r#" dependencies="""#.to_string() };
        let _ = writeln!(x, r#"      <Unknown index="{}"{deps}/>"#, index(v));
    }
    let _ = writeln!(x, "    </Outputs>");
    let _ = writeln!(x, "    <InitialUnknowns>");
    for v in &outputs {
        let _ = writeln!(x, r#"      <Unknown index="{}"/>"#, index(v));
    }
    let _ = writeln!(x, "    </InitialUnknowns>");
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}

/// The variable table as a Markdown document (`documentation/variables.md` in the FMU).
pub fn documentation(configuration: Configuration) -> String {
    let mut d = String::new();
    let _ = writeln!(d, "# knuckle FMU: variables\n");
    let _ = writeln!(
        d,
        "FMI 2.0 co-simulation, model identifier `{MODEL_IDENTIFIER}`, GUID `{}`. Parameters start at \
         configuration `{}`. SI units throughout (angles in rad). Arrays over motors are in the order slew, \
         lower, upper (the coordinate each moves, as `state[1..3]`); arrays over actuators lower, upper, so \
         `craneSetPoint1[2]` (the lower motor) runs into `stopHigh[1]`; axes x, y, z of the world frame (z up, \
         origin at the slewing ring's centre, the arm along +y at theta1 = 0; knuckle's docs/conventions.md). \
         Outputs marked *feedthrough* change with the inputs without a step.\n",
        guid(configuration),
        configuration.name()
    );
    let _ = writeln!(d, "| name | causality | type | unit | start | description |");
    let _ = writeln!(d, "|---|---|---|---|---|---|");
    for v in variables() {
        let causality = match v.causality {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output if v.feedthrough => "output (feedthrough)",
            Causality::Output => "output",
        };
        let kind = match v.kind {
            Type::Real => "Real",
            Type::Boolean => "Boolean",
            Type::String => "String",
        };
        let start = start_text(v, configuration).unwrap_or_default();
        let _ = writeln!(
            d,
            "| `{}` | {causality} | {kind} | {} | {start} | {} |",
            v.name,
            v.unit,
            v.description.replace('|', "\\|")
        );
    }
    d
}
