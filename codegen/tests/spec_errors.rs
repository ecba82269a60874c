//! One test per kind of spec error: each names the file, the line and the entity.
//! These run phases 1-2 only, so they never start Symbolica.

use knuckle_codegen::{compile, ErrorKind, SpecError};

const VALID: &str = r#"
description = "two-link test crane"
gravity = "g"

[[coordinate]]
name = "theta1"
[[coordinate]]
name = "theta2"

[[parameter]]
name = "g"
unit = "m/s^2"
[[parameter]]
name = "L"
unit = "m"
[[parameter]]
name = "m"
unit = "kg"
[[parameter]]
name = "J"
unit = "kg m^2"

[[frame]]
name = "base"
parent = "world"
axis = "z"
angle = "theta1"

[[frame]]
name = "arm"
parent = "base"
offset = [0, 0, "L"]
axis = "x"
angle = "theta2"

[[body]]
name = "arm"
frame = "arm"
mass = "m"
com = [0, "L/2", 0]
inertia = [["J", 0, 0], [0, 0, 0], [0, 0, "J"]]

[[point]]
name = "pin_base"
frame = "base"
at = [0, "L/4", 0]

[[point]]
name = "pin_arm"
frame = "arm"
at = [0, "L/2", "-L/10"]

[[link]]
name = "actuator"
from = "pin_base"
to = "pin_arm"
hinge_axis = "x"
mass = "m/10"
com_distance = "L/5"
inertia_diag = ["J/10", 0, "J/10"]

[[point_mass]]
name = "rod"
at = "pin_arm"
mass = "m/20"

[[drive_inertia]]
name = "slew"
coordinate = "theta1"
inertia = "2*pi*J"

[configuration.lab.values]
g = 9.81
L = 1.0
m = 10.0
J = 0.5
"#;

fn compile_with(from: &str, to: &str) -> SpecError {
    assert!(VALID.contains(from), "fixture lacks `{from}`");
    let src = VALID.replacen(from, to, 1);
    compile("specs/test_crane.toml", &src).expect_err("the edited spec must be rejected")
}

fn line_of(src: &str, needle: &str) -> usize {
    src.lines().position(|l| l.contains(needle)).expect("needle in source") + 1
}

#[test]
fn the_fixture_is_valid() {
    let m = compile("specs/test_crane.toml", VALID).expect("valid spec");
    assert_eq!(m.name, "test_crane");
    assert_eq!(m.frames.len(), 2);
    assert_eq!(m.configurations[0].values, vec![9.81, 1.0, 10.0, 0.5]);
}

#[test]
fn unknown_frame() {
    let e = compile_with("parent = \"base\"", "parent = \"bsae\"");
    assert!(
        matches!(&e.kind, ErrorKind::UnknownFrame { name, suggestions } if name == "bsae" && suggestions[0] == "base"),
        "{e}"
    );
    assert_eq!(e.entity, "frame \"arm\"");
    assert_eq!(e.line, line_of(&VALID.replacen("parent = \"base\"", "parent = \"bsae\"", 1), "bsae"));
    let text = e.to_string();
    assert!(text.starts_with("specs/test_crane.toml:"), "{text}");
    assert!(text.contains("did you mean `base`"), "{text}");
}

#[test]
fn unknown_point() {
    let e = compile_with("at = \"pin_arm\"", "at = \"pin_elbow\"");
    assert!(matches!(&e.kind, ErrorKind::UnknownPoint { name, .. } if name == "pin_elbow"), "{e}");
    assert_eq!(e.entity, "point mass \"rod\"");
}

#[test]
fn unknown_parameter_in_an_expression() {
    let e = compile_with("mass = \"m/20\"", "mass = \"mm/20\"");
    assert!(
        matches!(&e.kind, ErrorKind::UnknownParameter { name, suggestions } if name == "mm" && suggestions.contains(&"m".to_string())),
        "{e}"
    );
    assert_eq!(e.line, line_of(VALID, "mass = \"m/20\""));
}

#[test]
fn unknown_parameter_in_a_configuration() {
    let e = compile_with("J = 0.5", "J = 0.5\nK = 1.0");
    assert!(matches!(&e.kind, ErrorKind::UnknownParameter { name, .. } if name == "K"), "{e}");
    assert_eq!(e.entity, "configuration \"lab\"");
}

#[test]
fn cycle_among_frame_parents() {
    let e = compile_with("parent = \"world\"", "parent = \"arm\"");
    match &e.kind {
        ErrorKind::FrameCycle { cycle } => assert_eq!(cycle.first(), cycle.last()),
        other => panic!("{other}"),
    }
    assert!(e.to_string().contains("cycle"), "{e}");
}

#[test]
fn duplicate_names() {
    let e = compile_with("name = \"pin_arm\"", "name = \"pin_base\"");
    assert!(
        matches!(&e.kind, ErrorKind::DuplicateName { name, first_line } if name == "pin_base" && *first_line == line_of(VALID, "name = \"pin_base\"")),
        "{e}"
    );
    let e = compile_with("name = \"base\"\nparent", "name = \"world\"\nparent");
    assert!(matches!(&e.kind, ErrorKind::DuplicateName { name, .. } if name == "world"), "{e}");
}

#[test]
fn unparsable_expression() {
    let e = compile_with("com_distance = \"L/5\"", "com_distance = \"L/*5\"");
    assert!(matches!(&e.kind, ErrorKind::BadExpression { text, .. } if text == "L/*5"), "{e}");
    assert_eq!(e.entity, "link \"actuator\"");
    assert_eq!(e.line, line_of(VALID, "com_distance"));
}

#[test]
fn non_positive_mass() {
    let e = compile_with("mass = \"m/10\"", "mass = \"m/10 - m\"");
    assert!(
        matches!(&e.kind, ErrorKind::NonPositiveMass { value, configuration, .. } if *value == -9.0 && configuration == "lab"),
        "{e}"
    );
    assert_eq!(e.entity, "link \"actuator\"");
}

#[test]
fn negative_point_mass() {
    let e = compile_with("mass = \"m/20\"", "mass = \"-m/20\"");
    assert!(
        matches!(&e.kind, ErrorKind::NegativePointMass { value, configuration, .. } if *value == -0.5 && configuration == "lab"),
        "{e}"
    );
    assert_eq!(e.entity, "point mass \"rod\"");
    assert_eq!(e.line, line_of(VALID, "mass = \"m/20\""));
    // Zero is an absent load, not an error.
    compile("specs/test_crane.toml", &VALID.replacen("mass = \"m/20\"", "mass = \"0*m\"", 1)).expect("zero point mass");
}

#[test]
fn asymmetric_inertia_tensor() {
    let e = compile_with("[[\"J\", 0, 0], [0, 0, 0]", "[[\"J\", 0.1, 0], [0, 0, 0]");
    assert!(matches!(&e.kind, ErrorKind::AsymmetricInertia { i: 0, j: 1, .. }), "{e}");
    assert_eq!(e.entity, "body \"arm\"");
}

#[test]
fn link_pins_on_the_same_body() {
    let e = compile_with("to = \"pin_arm\"", "to = \"pin_base\"");
    assert!(matches!(&e.kind, ErrorKind::LinkPinsOnSameBody { frame, .. } if frame == "base"), "{e}");
    assert_eq!(e.entity, "link \"actuator\"");
}

#[test]
fn configuration_missing_a_parameter() {
    let e = compile_with("J = 0.5\n", "");
    assert!(
        matches!(&e.kind, ErrorKind::MissingParameter { name, configuration } if name == "J" && configuration == "lab"),
        "{e}"
    );
}

#[test]
fn rotation_angle_must_be_linear_in_the_coordinates() {
    let e = compile_with("angle = \"theta2\"", "angle = \"sin(theta2)\"");
    assert!(matches!(&e.kind, ErrorKind::NonlinearAngle { .. }), "{e}");
    // Integer multiples and parameter offsets are fine.
    let src = VALID.replacen("angle = \"theta2\"", "angle = \"2*theta2 - theta1 + pi/2\"", 1);
    compile("specs/test_crane.toml", &src).expect("linear angle accepted");
}

#[test]
fn offsets_must_not_depend_on_coordinates() {
    let e = compile_with("offset = [0, 0, \"L\"]", "offset = [0, 0, \"L*theta1\"]");
    assert!(matches!(&e.kind, ErrorKind::DependsOnCoordinate { coordinate, .. } if coordinate == "theta1"), "{e}");
}

#[test]
fn toml_schema_errors_carry_a_line() {
    let e = compile_with("hinge_axis = \"x\"", "hinge_axis = \"x\"\ncolour = \"red\"");
    assert!(matches!(e.kind, ErrorKind::Syntax(_)), "{e}");
    assert_eq!(
        e.line,
        line_of(&VALID.replacen("hinge_axis = \"x\"", "hinge_axis = \"x\"\ncolour = \"red\"", 1), "colour")
    );
}

#[test]
fn a_configuration_value_outside_its_parameters_range() {
    let src = VALID
        .replacen("unit = \"m\"", "unit = \"m\"\npositive = true\nrange = [0, 10]", 1)
        .replacen("L = 1.0", "L = 12.0", 1);
    let e = compile("specs/test_crane.toml", &src).expect_err("L = 12 is outside (0, 10]");
    assert!(
        matches!(&e.kind, ErrorKind::OutOfRange { name, value, range, configuration }
            if name == "L" && *value == 12.0 && range == "(0, 10]" && configuration == "lab"),
        "{e}"
    );
    assert_eq!(e.line, line_of(&src, "L = 12.0"));
    let ranged = compile("specs/test_crane.toml", &src.replacen("L = 12.0", "L = 1.0", 1)).unwrap();
    assert_eq!(ranged.parameters[1].range, [f64::MIN_POSITIVE, 10.0]);
    assert_eq!(ranged.parameters[0].range, [f64::NEG_INFINITY, f64::INFINITY], "no range: any value");
    let e = compile_with("unit = \"kg\"", "unit = \"kg\"\nrange = [5, 1]");
    assert!(matches!(&e.kind, ErrorKind::EmptyRange { name, .. } if name == "m"), "{e}");
}
