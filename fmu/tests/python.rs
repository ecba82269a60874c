//! The FMU in the importers its users run: builds `knuckle.fmu` from the library cargo
//! just built, writes the reference run of lab test 1 (as `knuckle simulate` runs it,
//! sampled every millisecond), and runs the Python suite `fmu/tests/python/` (FMPy's
//! validator and simulator, FMPy's step-by-step `FMU2Slave`, libcosim through
//! libcosimpy, an OSP case with a pythonfmu set-point source) in a venv with the pinned
//! packages of `requirements.txt` and `constraints.txt`.
//!
//! The venv is `target/fmu-venv` (or `$KNUCKLE_FMU_VENV`); it is created with
//! `python3 -m venv` and filled from PyPI when it is missing or its pins changed.

use std::path::{Path, PathBuf};
use std::process::Command;

use knuckle::scenario::run::{run_streamed, RunOptions};
use knuckle::scenario::Scenario;
use knuckle::spec::Configuration;

/// The FMU library cargo built for this test: the cdylib in `target/<profile>/deps/`
/// (where `cargo test` leaves it; `cargo build` also copies it up a level).
fn library() -> PathBuf {
    // This test is target/<profile>/deps/python-<hash>.
    let exe = std::env::current_exe().expect("the test's path");
    let deps = exe.parent().expect("target/<profile>/deps");
    let built = deps.join("libknuckle_fmu.so");
    if built.exists() {
        built
    } else {
        deps.parent().expect("target/<profile>").join("libknuckle_fmu.so")
    }
}

#[path = "../../tests/support/venv.rs"]
mod support;

/// The venv with the pinned packages, made or refreshed when the pins changed.
fn venv(root: &Path) -> PathBuf {
    let suite = root.join("fmu/tests/python");
    support::venv(
        "KNUCKLE_FMU_VENV",
        root.join("target").join("fmu-venv"),
        &suite.join("requirements.txt"),
        Some(&suite.join("constraints.txt")),
    )
}

/// Lab test 1 as `knuckle simulate lab-test-1` runs it, recorded every millisecond:
/// `t theta2 stop_high` per line, after a header with the initial pose, the trip time of
/// the lower actuator's upper stop and the duration.
fn reference(path: &Path) {
    let s = Scenario::built_in("lab-test-1").unwrap();
    let model = s.model(None, &[]).unwrap();
    let mut lines = Vec::new();
    let mut trip = None;
    let options = RunOptions { output_interval: Some(1e-3), ..RunOptions::default() };
    let stats = run_streamed(&s, &model, options, |sample, _| {
        let o = &sample.observation;
        let high = o.stops[0].at_upper_stop;
        if high && trip.is_none() {
            trip = Some(sample.t);
        }
        lines.push(format!("{:.17e} {:.17e} {}", sample.t, o.q[1], high as u8));
        Ok(())
    })
    .unwrap();
    let [q1, q2, q3] = s.initial_pose;
    let header = format!(
        "# configuration {} m0 {} q0 {q1:.17e} {q2:.17e} {q3:.17e} trip {:.17e} duration {:.17e}\n",
        model.configuration.name(),
        s.load,
        trip.expect("lab test 1 trips its stop"),
        stats.simulated_seconds
    );
    std::fs::write(path, header + &lines.join("\n") + "\n").unwrap();
}

#[test]
fn the_python_suite_runs_the_fmu_in_fmpy_and_libcosim() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let work = root.join("target").join("fmu-test");
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).unwrap();
    let library = library();
    let fmu = work.join("knuckle.fmu");
    knuckle::fmi::archive::write_fmu(Configuration::from_name("short").unwrap(), &library, &fmu)
        .expect("the FMU builds");
    reference(&work.join("lab-test-1.txt"));
    let python = venv(&root);
    let status = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root.join("fmu/tests/python"))
        .env("KNUCKLE_FMU", &fmu)
        .env("KNUCKLE_REFERENCE", work.join("lab-test-1.txt"))
        .env("KNUCKLE_WORK", &work)
        .env("KNUCKLE_OSP_CASE", root.join("fmu/osp"))
        .status()
        .expect("pytest runs");
    assert!(status.success(), "the FMU's Python suite failed (its report is above)");
}
