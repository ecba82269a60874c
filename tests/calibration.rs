//! `knuckle calibrate` (issue 33) against known truths: synthetic lab-test recordings
//! made with stated parameters, quantisation and noise (`examples/calibration/`), from
//! which the fit must recover those parameters within 3 % and two standard errors;
//! a pair the recording cannot tell apart reported as such; the calibrated parameter
//! file reproducing the residual RMS calibrate printed when `simulate --params` runs
//! it; the recording's units converted by hand-computed factors; bad input refused.

use std::path::{Path, PathBuf};

use knuckle::calibration::synthetic::{encoder_quantum, synthetic_recording, SensorColumn, EXAMPLES};
use knuckle::calibration::{calibrate, CalibrationSetup, Recording};
use knuckle::scenario::Scenario;

fn example(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/calibration").join(file)
}

fn setup(scenario: &str, fit: &[&str], fixed: &[(&str, f64)]) -> CalibrationSetup {
    let mut setup = CalibrationSetup::new(Scenario::built_in(scenario).unwrap(), fit);
    setup.fixed = fixed.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    setup
}

fn knuckle(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_knuckle")).args(args).output().unwrap()
}

/// `knuckle calibrate` of lab test 1's example recording with the tied screw friction
/// into `out`, and `extra` arguments.
fn calibrate_lab_test_1(out: &str, extra: &[&str]) -> std::process::Output {
    let rec = example("lab-test-1.csv");
    let mut args = vec!["calibrate", "--recording", rec.to_str().unwrap(), "--scenario", "lab-test-1"];
    args.extend(["--fit", "TS_mu_s=TS_mu_c", "--out", out]);
    args.extend(extra);
    knuckle(&args)
}

/// Table 6.2's μ = 0.0023 raised 30 %, the truth of `examples/calibration/lab-test-1.csv`.
const SCREW_TRUTH: f64 = 0.0023 * 1.3;

#[test]
fn the_example_recordings_are_reproduced_from_their_seeds() {
    for e in EXAMPLES {
        let (_, text) = e.recording().unwrap();
        let committed = std::fs::read_to_string(example(e.file)).unwrap();
        assert!(committed == text, "{} differs from what `cargo run --example calibration` writes", e.file);
    }
    assert_eq!(EXAMPLES[0].truth, [("TS_mu_s", SCREW_TRUTH), ("TS_mu_c", SCREW_TRUTH)]);
}

/// The synthetic sensors: the current's noise has its stated σ and no mean; the angle
/// is within half its quantum of the noiseless run, and on its grid.
#[test]
fn a_synthetic_recording_has_its_sensors_noise_and_resolution() {
    let scenario = Scenario::built_in("lab-test-1").unwrap();
    let clean = [
        SensorColumn { name: "theta2_rad".into(), quantum: 0.0, noise: 0.0 },
        SensorColumn { name: "lower_motor_current_A".into(), quantum: 0.0, noise: 0.0 },
    ];
    let quantum = encoder_quantum(&scenario, None, &[], "theta2_dot_rad_s", "lower_motor_speed_rad_s").unwrap();
    // The motor's turns per joint radian: n · 2π/TSL · dℓ/dθ2; one count is 2π/500 of a turn.
    assert!(quantum > 1e-6 && quantum < 1e-4, "{quantum}");
    let sensed = [
        SensorColumn { name: "theta2_rad".into(), quantum, noise: 0.0 },
        SensorColumn { name: "lower_motor_current_A".into(), quantum: 0.0, noise: 0.05 },
    ];
    let a = synthetic_recording(&scenario, None, &[], 0.01, &clean, 7).unwrap();
    let b = synthetic_recording(&scenario, None, &[], 0.01, &sensed, 7).unwrap();
    assert_eq!(a.times, b.times);
    assert!(a.times.windows(2).all(|w| (w[1] - w[0] - 0.01).abs() < 1e-12));
    let n = a.times.len() as f64;
    let d: Vec<f64> = a.values[1].iter().zip(&b.values[1]).map(|(x, y)| y - x).collect();
    let mean = d.iter().sum::<f64>() / n;
    let sd = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!((sd / 0.05 - 1.0).abs() < 0.1, "noise σ {sd}");
    assert!(mean.abs() < 4.0 * 0.05 / n.sqrt(), "noise mean {mean}");
    for (x, y) in a.values[0].iter().zip(&b.values[0]) {
        assert!((x - y).abs() <= 0.5 * quantum * (1.0 + 1e-9), "{x} {y}");
        assert!(((y / quantum) - (y / quantum).round()).abs() < 1e-6);
    }
}

/// Acceptance: from lab-test-1 with the screw's μ 30 % above table 6.2's, the tied fit
/// `TS_mu_s=TS_mu_c` (μs = μc, as table 6.2 has them) recovers μ within 3 % and two
/// standard errors, with a standard error that says something (under 1 %).
#[test]
fn the_screw_friction_is_recovered_from_a_noisy_lab_test_1_recording() {
    let recording = Recording::read(&example("lab-test-1.csv"), false).unwrap();
    assert_eq!(recording.columns.len(), 2);
    let fit = calibrate(&setup("lab-test-1", &["TS_mu_s=TS_mu_c"], &[]), &recording).unwrap();
    assert!(fit.converged, "{}", fit.termination);
    let p = &fit.parameters[0];
    assert_eq!(p.names, ["TS_mu_s", "TS_mu_c"]);
    assert_eq!(p.start, 0.0023);
    assert!((p.value / SCREW_TRUTH - 1.0).abs() < 0.03, "{}", p.value);
    assert!((p.value - SCREW_TRUTH).abs() < 2.0 * p.standard_error, "{} ± {}", p.value, p.standard_error);
    assert!(p.standard_error < 0.01 * p.value, "{}", p.standard_error);
    assert!(fit.warnings.is_empty(), "{:?}", fit.warnings);
    // The residuals fall to the sensors' own: the current's to its 0.05 A noise.
    let current = fit.residual_rms.iter().find(|c| c.name == "lower_motor_current_A").unwrap();
    assert!(current.before > 0.5 && (current.after / 0.05 - 1.0).abs() < 0.1, "{current:?}");
}

/// Acceptance: μs and μc apart from the same recording are not identifiable. In eq.
/// 4.24 as printed the sliding level is ½(μs + μc), and lab-test-1's thread breaks
/// away within a sample of the start, so the run might as well never stick: the
/// estimates' correlation is below −0.99 and the warning names both. The fit moves
/// from the start (μs = μc = 0.0023) only along the combination the recording fixes,
/// so each comes out at the truth within 3 % and two standard errors, as the issue's
/// first acceptance point asks of `--fit TS_mu_s,TS_mu_c`.
#[test]
fn mu_s_and_mu_c_apart_from_lab_test_1_are_reported_not_identifiable() {
    let recording = Recording::read(&example("lab-test-1.csv"), false).unwrap();
    let fit = calibrate(&setup("lab-test-1", &["TS_mu_s", "TS_mu_c"], &[]), &recording).unwrap();
    let rho = fit.correlation[(0, 1)];
    assert!(rho < -0.99, "correlation {rho}");
    assert_eq!(fit.correlation[(1, 0)], rho);
    let warning = fit.warnings.iter().find(|w| w.contains("not identifiable")).expect("a warning");
    assert!(warning.contains("TS_mu_s") && warning.contains("TS_mu_c"), "{warning}");
    assert!(fit.warnings.iter().any(|w| w.contains("the least change")), "{:?}", fit.warnings);
    for p in &fit.parameters {
        assert!((p.value / SCREW_TRUTH - 1.0).abs() < 0.03, "{}: {}", p.name, p.value);
        assert!((p.value - SCREW_TRUTH).abs() < 2.0 * p.standard_error, "{} ± {}", p.value, p.standard_error);
    }
}

/// More starts: each is run from its own point (the first the parameters as set, the
/// others spread over a factor of two either side), and the fit keeps the lowest sum of
/// squares. A weight of 0 leaves a column out: the current alone still gives μ.
#[test]
fn starts_are_spread_and_the_best_kept_and_weights_weigh() {
    let recording = Recording::read(&example("lab-test-1.csv"), false).unwrap();
    let mut s = setup("lab-test-1", &["TS_mu_s=TS_mu_c"], &[]);
    s.starts = 3;
    let fit = calibrate(&s, &recording).unwrap();
    assert_eq!(fit.starts.len(), 3);
    assert_eq!(fit.starts[0].start, [0.0023]);
    for o in &fit.starts[1..] {
        assert!(o.start[0] >= 0.0023 / 2.0 && o.start[0] <= 0.0023 * 2.0 && o.start[0] != 0.0023, "{:?}", o.start);
    }
    let best = fit.starts.iter().map(|o| o.sum_of_squares).fold(f64::INFINITY, f64::min);
    let kept = fit.starts.iter().find(|o| o.sum_of_squares == best).unwrap();
    assert_eq!(fit.parameters[0].value, kept.end[0]);
    s.starts = 1;
    s.weights = vec![("theta2_rad".into(), 0.0)];
    let current_only = calibrate(&s, &recording).unwrap();
    let p = &current_only.parameters[0];
    assert!((p.value / SCREW_TRUTH - 1.0).abs() < 0.03, "{}", p.value);
    assert_ne!(p.value, fit.parameters[0].value);
}

/// A start where the screw never breaks away (μ = 0.006: the stalled motor cannot turn
/// it) has no gradient: the fit says it did not converge and why; spread starts reach
/// the truth from there.
#[test]
fn a_start_without_a_gradient_is_not_converged_and_spread_starts_leave_it() {
    let recording = Recording::read(&example("lab-test-1.csv"), false).unwrap();
    let mut s = setup("lab-test-1", &["TS_mu_s=TS_mu_c"], &[("TS_mu_s", 0.006), ("TS_mu_c", 0.006)]);
    let stuck = calibrate(&s, &recording).unwrap();
    assert!(!stuck.converged);
    assert!(stuck.termination.contains("do not depend on TS_mu_s=TS_mu_c"), "{}", stuck.termination);
    assert_eq!(stuck.parameters[0].value, 0.006);
    s.starts = 4;
    let spread = calibrate(&s, &recording).unwrap();
    assert!(spread.converged, "{}", spread.termination);
    assert!((spread.parameters[0].value / SCREW_TRUTH - 1.0).abs() < 0.03, "{}", spread.parameters[0].value);
}

/// Acceptance: the slewing ring's μc from lab-test-3 (table 6.3's 0.06 the truth), the
/// fit started at 0.045, within 3 % and two standard errors.
#[test]
fn the_slewing_ring_friction_is_recovered_from_lab_test_3() {
    let recording = Recording::read(&example("lab-test-3.csv"), false).unwrap();
    let fit = calibrate(&setup("lab-test-3", &["SR_mu_c"], &[("SR_mu_c", 0.045)]), &recording).unwrap();
    assert!(fit.converged, "{}", fit.termination);
    let p = &fit.parameters[0];
    assert_eq!(p.start, 0.045);
    assert!((p.value / 0.06 - 1.0).abs() < 0.03, "{}", p.value);
    assert!((p.value - 0.06).abs() < 2.0 * p.standard_error, "{} ± {}", p.value, p.standard_error);
}

/// Acceptance: the parameter file calibrate writes, run by `simulate --params`,
/// reproduces the residual RMS calibrate printed (computed here from simulate's CSV at
/// the recording's times, its last row standing for the times after its stop).
#[test]
fn a_calibrated_parameter_file_reproduces_the_residual_rms() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let rec = example("lab-test-1.csv");
    let c = calibrate_lab_test_1(out, &["--json"]);
    assert_eq!(c.status.code(), Some(0), "{}", String::from_utf8_lossy(&c.stderr));
    let json: serde_json::Value = serde_json::from_slice(&c.stdout).unwrap();
    assert_eq!(json["converged"], true);
    let params = dir.path().join("lab-test-1-calibration.toml");
    let text = std::fs::read_to_string(&params).unwrap();
    assert!(text.contains("converged = true") && text.contains("TS_mu_s = ") && text.contains("TS_mu_c = "), "{text}");
    for ext in ["svg", "json"] {
        assert!(dir.path().join(format!("lab-test-1-calibration.{ext}")).is_file());
    }
    let s = knuckle(&[
        "simulate",
        "lab-test-1",
        "--params",
        params.to_str().unwrap(),
        "--output-interval",
        "0.02",
        "--out",
        out,
        "--name",
        "calibrated",
    ]);
    assert_eq!(s.status.code(), Some(0), "{}", String::from_utf8_lossy(&s.stderr));
    let recording = Recording::read(&rec, false).unwrap();
    let mut reader = csv::Reader::from_path(dir.path().join("calibrated.csv")).unwrap();
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<Vec<f64>> =
        reader.records().map(|r| r.unwrap().iter().map(|v| v.parse::<f64>().unwrap()).collect()).collect();
    for c in &recording.columns {
        let mut simulated = Vec::new();
        for &t in &recording.times {
            // The row at t, or the run's last row after its stop.
            let row = rows.iter().find(|r| r[0] == t).unwrap_or_else(|| rows.last().unwrap());
            simulated.push(row[col(&c.name)]);
        }
        let rms = (simulated.iter().zip(&c.values).map(|(s, r)| (s - r).powi(2)).sum::<f64>()
            / recording.times.len() as f64)
            .sqrt();
        let printed = json["residual_rms"][&c.name]["after"].as_f64().unwrap();
        assert!((rms / printed - 1.0).abs() < 1e-6, "{}: {rms} against {printed}", c.name);
    }
}

/// The recording's units: a column in deg, mA, counts or a time in ms is the SI one
/// times the factor computed here by hand.
#[test]
fn a_recording_in_other_units_is_converted_to_the_output_tables() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.csv");
    std::fs::write(
        &path,
        "# a comment\ntime_ms,theta2_deg,lower_motor_current_mA,theta1_counts,gyro_rad_s\n0,30,1500,250,0.1\n20,,1600,500,0.2\n",
    )
    .unwrap();
    let r = Recording::read(&path, false).unwrap();
    assert_eq!(r.times, [0.0, 0.02]);
    let deg = std::f64::consts::PI / 180.0;
    assert_eq!(r.column("theta2_rad").unwrap().values[0], 30.0 * deg);
    assert!(r.column("theta2_rad").unwrap().values[1].is_nan(), "an empty cell is missing");
    assert_eq!(r.column("lower_motor_current_A").unwrap().values, [1.5, 1.6]);
    // 500 counts are one turn of the encoder (table 5.19).
    assert!((r.column("theta1_rad").unwrap().values[1] - std::f64::consts::TAU).abs() < 1e-15);
    assert_eq!(r.ignored.len(), 1);
    assert!(r.ignored[0].starts_with("gyro_rad_s"), "{:?}", r.ignored);
}

fn args(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn refused(files: &[(&str, &str)], args: &[&str], expected: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let out_dir = dir.path().join("out");
    let mut all: Vec<String> = args.iter().map(|a| a.replace("DIR", dir.path().to_str().unwrap())).collect();
    all.extend(["--out".into(), out_dir.to_str().unwrap().into()]);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle")).args(&all).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{all:?}\n{stderr}");
    assert!(!out_dir.exists(), "output written: {stderr}");
    for e in expected {
        assert!(stderr.contains(e), "`{e}` not in: {stderr}");
    }
}

#[test]
fn bad_recordings_fits_and_parameter_files_are_refused() {
    let calibrate = |rec: &str, fit: &str| -> Vec<String> {
        ["calibrate", "--recording", rec, "--scenario", "lab-test-1", "--fit", fit].map(String::from).to_vec()
    };
    let c = calibrate("DIR/r.csv", "TS_mu_c");
    refused(
        &[("r.csv", "time_s,gyro_rad_s\n0,1\n1,2\n")],
        &args(&c),
        &["r.csv:1", "no column knuckle knows", "gyro_rad_s"],
    );
    refused(
        &[("r.csv", "time_s,theta2_furlongs\n0,1\n1,2\n")],
        &args(&c),
        &["r.csv:1", "cannot convert `furlongs`", "rad, deg"],
    );
    refused(&[("r.csv", "time_s,theta2_rad\n0,0.5\n0.2,0.6\n0.1,0.7\n")], &args(&c), &["r.csv:4", "does not increase"]);
    refused(&[("r.csv", "time_s,theta2_rad\n0,0.5\n0.2,abc\n")], &args(&c), &["r.csv:3", "`abc`", "theta2_rad"]);
    refused(&[("r.csv", "theta2_rad,time_s\n0,0.5\n0.2,0.6\n")], &args(&c), &["r.csv:1", "must be the time"]);
    let rec = "time_s,theta2_rad\n0,0.5\n0.2,0.6\n";
    refused(
        &[("r.csv", rec)],
        &args(&calibrate("DIR/r.csv", "TS_mu_x")),
        &["--fit TS_mu_x", "not a parameter", "TS_mu_s"],
    );
    let mut start = calibrate("DIR/r.csv", "TS_mu_c");
    start.extend(["--set".into(), "TS_mu_c=2".into()]);
    refused(&[("r.csv", rec)], &args(&start), &["TS_mu_c", "2", "[0, 1]"]);
    let mut weights = calibrate("DIR/r.csv", "TS_mu_c");
    weights.extend(["--weights".into(), "tension_N=2".into()]);
    refused(&[("r.csv", rec)], &args(&weights), &["--weights", "tension_N is not a column"]);
    // A parameter file with a name that is none, or a value outside its range.
    for (text, expected) in [
        ("[parameters]\nTS_mu_s = 0.003\nTS_mu_z = 0.002\n", ["p.toml:3", "unknown parameter `TS_mu_z`"]),
        ("[parameters]\nTS_mu_s = 3.0\n", ["p.toml:2", "outside its range"]),
        ("[params]\nTS_mu_s = 0.003\n", ["p.toml:1", "params"]),
    ] {
        refused(&[("p.toml", text)], &["simulate", "lab-test-1", "--params", "DIR/p.toml"], &expected);
    }
}

/// A fit that runs out of its budget ends with status 1, its files written and marked
/// as unconverged, with the best point so far.
#[test]
fn a_fit_out_of_its_budget_writes_its_files_marked_unconverged() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let c = calibrate_lab_test_1(out.to_str().unwrap(), &["--max-runs", "4"]);
    let stderr = String::from_utf8_lossy(&c.stderr);
    assert_eq!(c.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("did not converge"), "{stderr}");
    let stdout = String::from_utf8_lossy(&c.stdout);
    assert!(stdout.contains("budget of 4 runs"), "{stdout}");
    let toml = std::fs::read_to_string(out.join("lab-test-1-calibration.toml")).unwrap();
    assert!(toml.contains("converged = false"), "{toml}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("lab-test-1-calibration.json")).unwrap()).unwrap();
    assert_eq!(json["converged"], false);
    // The best point so far is better than the start.
    let rms = &json["residual_rms"]["theta2_rad"];
    assert!(rms["after"].as_f64().unwrap() < rms["before"].as_f64().unwrap(), "{rms}");
    // simulate --params says the file is unconverged, and runs it.
    let s = knuckle(&[
        "simulate",
        "lab-test-1",
        "--params",
        out.join("lab-test-1-calibration.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(s.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&s.stderr).contains("did not converge"));
}
