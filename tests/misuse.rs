//! Misuse that must end in a clear message, not a panic (issue "Hardened and quick to
//! start", the classes done so far): a closed or full standard output, scenario names
//! that would escape the output directory, a directory named like a built-in scenario,
//! and the summary of a run whose stop trips before any travel.

use std::process::{Command, Stdio};

fn knuckle() -> Command {
    Command::new(env!("CARGO_BIN_EXE_knuckle"))
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("knuckle-misuse-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_disk_is_one_line() {
    for args in [&["kinematics", "--config", "long", "--q-deg", "0,45,-57", "--json"][..], &["parameters"][..]] {
        let mut child = knuckle().args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        drop(child.stdout.take()); // the reader goes away before anything is written
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(141), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: quiet, but printed {err}");
    }
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let out = knuckle().arg("parameters").stdout(full).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("cannot write to standard output") && err.contains("No space left"), "{err}");
}

#[test]
fn scenario_names_are_file_stems() {
    let dir = temp_dir("names");
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/lab-test-1.toml")).unwrap();
    let line = base.lines().position(|l| l.starts_with("name =")).unwrap() + 1;
    let out = dir.join("out");
    for (i, name) in ["../x", "/tmp/abs", "", "a/b", ".hidden", "a\\\\b"].into_iter().enumerate() {
        let path = dir.join(format!("bad-{i}.toml"));
        std::fs::write(&path, base.replace("name = \"lab-test-1\"", &format!("name = \"{name}\""))).unwrap();
        let o = knuckle().args(["simulate", path.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name:?}: {err}");
        assert!(err.contains(&format!("{}:{line}: name", path.display())), "{name:?}: {err}");
        assert!(!out.exists() && !dir.join("x.csv").exists(), "{name:?}: nothing written");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_directory_named_like_a_built_in_does_not_shadow_it() {
    let dir = temp_dir("shadow");
    for _ in 0..2 {
        let o = knuckle().args(["simulate", "lab-test-1", "--out", "lab-test-1"]).current_dir(&dir).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert!(dir.join("lab-test-1").join("lab-test-1.csv").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_stop_that_trips_at_once_is_reported_as_such() {
    // Lab test 1 starts 0.2 mm below A1Min: its lower stop has tripped at t = 0.
    let dir = temp_dir("stop");
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/lab-test-1.toml")).unwrap();
    let path = dir.join("at-stop.toml");
    std::fs::write(&path, base.replace("stop_at = \"lower-upper-stop\"", "stop_at = \"lower-lower-stop\"")).unwrap();
    let o = knuckle().args(["simulate", path.to_str().unwrap(), "--out", dir.to_str().unwrap()]).output().unwrap();
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(summary.contains("lower-lower-stop tripped at 0.000 s after 0.00 mm of travel"), "{summary}");
    assert!(!summary.contains("not reached"), "{summary}");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn stderr_of(args: &[&str]) -> String {
    let out = knuckle().args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.is_empty(), "{args:?}: no output on failure");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn one_validation_for_every_command() {
    let dir = temp_dir("validation");
    let out = dir.join("out");
    let pose = ["--config", "short", "--q-deg", "0,45,-57"];
    // Refused by both commands, naming the parameter.
    for (set, says) in [
        ("m0=-16", "cannot be negative"),
        ("m1=-67", "cannot be negative"),
        ("I_2x=-1", "cannot be negative"),
        ("TSL=0", "must be in (0, 0.1] m"),
        ("LAGR=0", "must be in (0, 10000] 1"),
        ("SRSGT=0", "must be in [1, 10000] 1"),
        ("n_lower=0", "must be in [1, 2] 1"),
        ("L1=1e160", "must be in (0, 20] m"),
    ] {
        let name = set.split('=').next().unwrap();
        let mut args: Vec<&str> = vec!["kinematics"];
        args.extend(pose);
        args.extend(["--set", set]);
        let err = stderr_of(&args);
        assert!(err.contains(&format!("parameter `{name}`")) && err.contains(says), "kinematics {set}: {err}");
        let err = stderr_of(&["simulate", "lab-test-1", "--set", set, "--out", out.to_str().unwrap()]);
        assert!(err.contains(&format!("parameter `{name}`")) && err.contains(says), "simulate {set}: {err}");
        // The argument is named, not a line of the scenario file.
        assert!(err.starts_with(&format!("error: command line: --set {set}")), "{err}");
        assert!(!out.exists());
    }
    // Drive parameters that would make the solver crawl are outside their ranges.
    for set in ["K=1e9", "RE50TC=1e6", "CL_Incline=1e12", "TS_s=1e12", "SR_s=1e12", "LAGE=1.5"] {
        let err = stderr_of(&["simulate", "lab-test-1", "--set", set, "--out", out.to_str().unwrap()]);
        assert!(err.contains("must be in") && !err.contains("0000000000"), "{set}: ranges print compactly: {err}");
    }
    // A pose at which the kinematics are not finite is an error, never `inf` printed.
    let err = stderr_of(&[
        "kinematics",
        "--config",
        "short",
        "--q",
        "0,0,-1",
        "--set",
        "a=0.461",
        "--set",
        "h=0",
        "--set",
        "u=0",
    ]);
    assert!(err.contains("degenerates"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn scenario_numbers_outside_what_means_something_are_refused_at_their_line() {
    let dir = temp_dir("numbers");
    let base =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/wave-follow-upper.toml")).unwrap();
    let cases = [
        ("theta1_deg = 0.0", "theta1_deg = 1e300", "within ±360 deg"),
        ("period_s = 2.8", "period_s = 1e-9", "period_s = 1e-9: must be in [0.1, 10000]"),
        ("period_s = 2.8", "period_s = 2.8\nn = 1e9", "n = 1e9: must be in (0, 100]"),
        ("period_s = 2.8", "period_s = 2.8\ngain_per_m = 1e9", "must be in (0, 10000]"),
    ];
    for (i, (from, to, says)) in cases.into_iter().enumerate() {
        assert!(base.contains(from));
        let text = base.replacen(from, to, 1);
        let line = text.lines().position(|l| l.starts_with(to.lines().last().unwrap())).unwrap() + 1;
        let path = dir.join(format!("case-{i}.toml"));
        std::fs::write(&path, &text).unwrap();
        let err = stderr_of(&["simulate", path.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
        assert!(err.contains(&format!("{}:{line}:", path.display())) && err.contains(says), "{to}: {err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
