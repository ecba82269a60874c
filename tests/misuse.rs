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
