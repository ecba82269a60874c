//! A spec that extends another (`kinematics-spec/knuckle_boom_at_sea.toml`, the crane
//! on a floating platform): the merged coordinates, parameters, frames and configurations,
//! translation coordinates and sliding frames, and each error naming the extending file
//! and its line (or the extended file's for an error there). Phases 1-2 only: Symbolica
//! never starts.

// The generator's error type is large by design (file, line, entity, kind).
#![allow(clippy::result_large_err)]

use knuckle_codegen::model::CoordinateKind;
use knuckle_codegen::{compile, compile_with, Model, SpecError};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../kinematics-spec");

fn read(name: &str) -> String {
    std::fs::read_to_string(format!("{DIR}/{name}")).unwrap()
}

/// The at-sea spec's text with `from` replaced by `to` (which must occur), compiled
/// against the crane spec (or `base`'s text if given).
fn at_sea(from: &str, to: &str, base: Option<String>) -> Result<Model, SpecError> {
    let text = read("knuckle_boom_at_sea.toml");
    assert!(text.contains(from), "{from}");
    let base = base.unwrap_or_else(|| read("knuckle_boom.toml"));
    let load = move |name: &str| -> Result<(String, String), String> {
        if name == "knuckle_boom.toml" {
            Ok(("kinematics-spec/knuckle_boom.toml".into(), base.clone()))
        } else {
            Err(format!("no spec {name}"))
        }
    };
    compile_with("kinematics-spec/knuckle_boom_at_sea.toml", &text.replacen(from, to, 1), &load)
}

/// The 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap_or_else(|| panic!("{needle}")) + 1
}

#[test]
fn the_floating_crane_has_the_platforms_six_coordinates_ahead_of_the_cranes_three() {
    let m = at_sea("", "", None).unwrap();
    let names: Vec<&str> = m.coordinates.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["surge", "sway", "heave", "roll", "pitch", "yaw", "theta1", "theta2", "theta3"]);
    let kinds: Vec<CoordinateKind> = m.coordinates.iter().map(|c| c.kind).collect();
    assert_eq!(kinds[..3], [CoordinateKind::Translation; 3]);
    assert_eq!(kinds[3..], [CoordinateKind::Rotation; 6]);
    let crane = compile("kinematics-spec/knuckle_boom.toml", &read("knuckle_boom.toml")).unwrap();
    // The crane's parameters first, in their order, then the platform's ten.
    let crane_names: Vec<&str> = crane.parameters.iter().map(|p| p.name.as_str()).collect();
    let names: Vec<&str> = m.parameters.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names[..crane_names.len()], crane_names[..]);
    assert_eq!(names.len(), crane_names.len() + 10);
    // The crane's base hangs from the mount, the mount from the platform's three turns
    // and three slides.
    let frame = |name: &str| m.frames.iter().find(|f| f.name == name).unwrap();
    let parent = |name: &str| m.frames[frame(name).parent.unwrap()].name.clone();
    assert_eq!(parent("base"), "crane_mount");
    assert_eq!(parent("crane_mount"), "platform");
    assert_eq!(parent("platform"), "platform_pitch");
    assert_eq!(parent("platform_yaw"), "platform_heave");
    assert!(frame("platform_surge").parent.is_none());
    assert_eq!(frame("platform_heave").slide.map(|(a, k)| (a.name(), k)), Some(("z", 2)));
    // Every configuration of the crane, with the platform's values and ranges added.
    for c in &m.configurations {
        let same = crane.configurations.iter().find(|x| x.name == c.name).unwrap();
        assert_eq!(c.values[..same.values.len()], same.values[..]);
        assert_eq!(c.values[m.parameter_index("m_platform").unwrap()], 400.0);
        assert_eq!(c.ranges[2], [-1.0, 1.0], "heave in metres");
        assert_eq!(c.ranges[3], [-30f64.to_radians(), 30f64.to_radians()], "roll in degrees");
        assert_eq!(c.ranges[6..], same.ranges[..]);
    }
    assert_eq!(m.name, "knuckle_boom_at_sea");
    assert_ne!(m.hash, crane.hash);
}

#[test]
fn errors_name_the_extending_file_and_its_line() {
    let text = read("knuckle_boom_at_sea.toml");
    let ext = "kinematics-spec/knuckle_boom_at_sea.toml";
    // (edit from, edit to, the edited text's line at fault, what the error says)
    let cases: [(&str, &str, &str, &str); 7] = [
        (
            "kind = \"translation\"\ndescription = \"platform origin along the earth's y",
            "kind = \"sliding\"\ndescription = \"platform origin along the earth's y",
            "kind = \"sliding\"",
            "kind `sliding`",
        ),
        ("slide = \"heave\"", "slide = \"roll\"", "slide = \"roll\"", "`roll` is a rotation"),
        ("angle = \"yaw\"", "angle = \"yaw + heave\"", "yaw + heave", "`heave` is a translation"),
        ("surge = [-5, 5]", "surge = [-5, 5]\nyaw = [-1, 1]", "yaw = [-1, 1]", "`yaw` is a rotation"),
        (
            "[configuration.short.values]",
            "[configuration.tall.values]",
            "[configuration.tall",
            "no configuration `tall`",
        ),
        ("attach = \"crane_mount\"", "attach = \"crane_mount\"\ngravity = \"g\"", "gravity = ", "`gravity` comes from"),
        ("axis = \"z\"\nslide = \"heave\"", "slide = \"heave\"", "slide = \"heave\"", "`slide` needs an `axis`"),
    ];
    for (from, to, at, says) in cases {
        let e = at_sea(from, to, None).expect_err(says);
        let shown = e.to_string();
        assert!(shown.contains(says), "{shown}");
        assert_eq!((e.file.as_str(), e.line), (ext, line_of(&text.replacen(from, to, 1), at)), "{shown}");
    }
    let e = at_sea("attach = \"crane_mount\"\n", "", None).expect_err("no attach");
    assert!(e.to_string().contains("`extends` needs `attach`"), "{e}");
    assert_eq!((e.file.as_str(), e.line), (ext, line_of(&text, "extends = ")));
    let e = at_sea("extends = \"knuckle_boom.toml\"", "extends = \"crane.toml\"", None).expect_err("no such spec");
    assert!(e.to_string().contains("no spec crane.toml"), "{e}");
    // An error of the extended spec names the extended file and its line.
    let crane = read("knuckle_boom.toml");
    let bad = crane.replacen("mass = \"m2\"", "mass = \"m22\"", 1);
    let e = at_sea("", "", Some(bad)).expect_err("unknown m22");
    assert_eq!(
        (e.file.as_str(), e.line),
        ("kinematics-spec/knuckle_boom.toml", line_of(&crane, "mass = \"m2\"")),
        "{e}"
    );
    // A configuration of the crane without the platform's values.
    let e = at_sea("[configuration.short.values]\nm_platform = 400.0\n", "[configuration.short.values]\n", None)
        .expect_err("m_platform missing");
    assert!(e.to_string().contains("m_platform"), "{e}");
    // Without a loader, `extends` is refused.
    let e = compile(ext, &text).expect_err("no loader");
    assert!(e.to_string().contains("generate it from its file"), "{e}");
}
