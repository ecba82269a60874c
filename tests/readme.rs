//! The README's commands work in the order a user runs them: every `knuckle` command it
//! shows (the table's examples and the code blocks' lines) runs on the built program and
//! exits 0, in a folder of its own, after the set-up's main job (which builds the FMU
//! library beside the program, so `knuckle fmu` finds it). The README is the front door:
//! at most 250 lines, the two set-up commands first.

use std::process::Command;

fn readme() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap()
}

/// The `knuckle ...` commands of `text`: lines of fenced code blocks and backticked spans
/// of table rows, a trailing `# comment` removed.
fn commands(text: &str) -> Vec<String> {
    let mut found = Vec::new();
    let mut in_code = false;
    for line in text.lines() {
        if line.starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code {
            let command = line.split(" # ").next().unwrap().trim();
            if command.starts_with("knuckle ") {
                found.push(command.to_string());
            }
        } else if line.starts_with('|') {
            for (i, span) in line.split('`').enumerate() {
                if i % 2 == 1 && span.starts_with("knuckle ") {
                    found.push(span.to_string());
                }
            }
        }
    }
    found
}

#[test]
fn the_readme_is_short_and_starts_with_the_two_commands() {
    let text = readme();
    assert!(text.lines().count() <= 250, "{} lines", text.lines().count());
    let setup: Vec<&str> = text.lines().skip_while(|l| *l != "```sh").skip(1).take(2).collect();
    assert!(setup[0].starts_with("cargo build --release --workspace && target/release/knuckle simulate lab-test-1"));
    assert!(setup[1].starts_with("cargo test --release --workspace -- --test-threads=1"));
    assert!(text.lines().position(|l| l.starts_with("cargo build")).unwrap() < 25, "on the first screen");
    assert!(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/img/lab-test-1.svg")).is_file());
    // Every file it sends the reader to exists.
    for span in text.split('`').skip(1).step_by(2) {
        if span.ends_with(".md") {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(span);
            assert!(path.is_file(), "the README points to {span}, which is missing");
        }
    }
}

#[test]
fn every_knuckle_command_the_readme_shows_runs() {
    let program = std::path::PathBuf::from(env!("CARGO_BIN_EXE_knuckle"));
    let library = program.with_file_name("libknuckle_fmu.so");
    assert!(
        library.is_file(),
        "{} is missing: run the README's main job (cargo build --release --workspace ...) before the tests",
        library.display()
    );
    let found = commands(&readme());
    assert!(found.len() >= 12, "{found:?}");
    for subcommand in ["kinematics", "simulate", "scenarios", "parameters", "sweep", "studies", "fmu", "calibrate"] {
        assert!(found.iter().any(|c| c.starts_with(&format!("knuckle {subcommand}"))), "no example of {subcommand}");
    }
    for command in &found {
        let dir = tempfile::tempdir().unwrap();
        let words = shlex::split(command).unwrap();
        let o = Command::new(&program).args(&words[1..]).current_dir(dir.path()).output().unwrap();
        assert!(o.status.success(), "`{command}` failed: {}", String::from_utf8_lossy(&o.stderr));
    }
}
