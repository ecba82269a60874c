//! The one table of outputs: every CSV column carries a unit suffix and a description,
//! the header and every row come from the table, the SVG panels and `simulate --help`
//! read it, and its values are the observation's.

use std::process::Command;

use knuckle::io::outputs::{output, outputs, unit_suffix};
use knuckle::scenario::run::run;
use knuckle::scenario::Scenario;

#[test]
fn every_column_has_a_unit_suffix_and_a_description() {
    let table = outputs();
    assert!(table.len() >= 50);
    for q in table {
        let suffix = format!("_{}", unit_suffix(q.unit));
        assert!(q.name.ends_with(&suffix), "`{}` ends with its unit `{}`", q.name, q.unit);
        assert!(q.name.len() > suffix.len(), "`{}` has a stem", q.name);
        assert!(q.description.len() > 5, "`{}` is described", q.name);
    }
    let mut names: Vec<&str> = table.iter().map(|q| q.name.as_str()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), table.len(), "no column twice");
    assert_eq!(unit_suffix("rad/s^2"), "rad_s2");
    assert_eq!(unit_suffix("N m"), "Nm");
}

#[test]
fn the_csv_header_and_rows_come_from_the_table() {
    let tmp = tempfile::Builder::new().prefix("knuckle-outputs").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let out = Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["simulate", "wave-follow-upper", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("wave-follow-upper.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let names: Vec<&str> = outputs().iter().map(|q| q.name.as_str()).collect();
    assert_eq!(header, names);
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert!(rows.len() > 100 && rows.iter().all(|r| r.len() == names.len()));
    // The values are the observation's: the last row against a run of the same scenario.
    let s = Scenario::built_in("wave-follow-upper").unwrap();
    let result = run(&s, &s.model(None, &[]).unwrap()).unwrap();
    let last = result.samples.last().unwrap();
    let row = rows.last().unwrap();
    let col = |name: &str| row[names.iter().position(|n| *n == name).unwrap()];
    assert_eq!(col("time_s"), last.t);
    assert_eq!(col("theta3_rad"), last.observation.q[2]);
    assert_eq!(col("upper_motor_current_A"), last.observation.currents[1]);
    assert_eq!(col("upper_tracking_error_m"), last.observation.tracking_errors[1]);
    assert_eq!(col("tip_az_m_s2"), last.tip_acceleration[2]);
    assert_eq!(output("lower_stop_high_1").value(last), 0.0);
    assert!(col("lower_reference_m").is_nan(), "no position controller on the lower motor");
    // The figure's panels are quantities of the table (a name it lacks would panic).
    let svg = std::fs::read_to_string(dir.join("wave-follow-upper.svg")).unwrap();
    assert!(svg.contains("tip z and its reference (upper motor)") && svg.contains("tip z [m]"));
    assert!(svg.contains("motor currents") && svg.contains("current [A]"));
}

#[test]
fn simulate_help_lists_every_column() {
    let out = Command::new(env!("CARGO_BIN_EXE_knuckle")).args(["simulate", "--help"]).output().unwrap();
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    for q in outputs() {
        let line = help.lines().find(|l| l.trim_start().starts_with(&format!("{} ", q.name)));
        let line = line.unwrap_or_else(|| panic!("--help lacks `{}`:\n{help}", q.name));
        assert!(line.contains(&format!("[{}]", q.unit)) && line.contains(&q.description), "{line}");
    }
}

/// A CSV as its header and numeric columns (a text field as NaN).
fn read_columns(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_string).collect();
    let mut columns = vec![Vec::new(); header.len()];
    for r in reader.records() {
        for (k, v) in r.unwrap().iter().enumerate() {
            columns[k].push(v.parse().unwrap_or(f64::NAN));
        }
    }
    (header, columns)
}

/// The wire table beside a wire run's CSV (`NAME.wire.csv`): the CSV's rows, listed in
/// the manifest; its last node is the CSV's load; at t = 0 the wire hangs at rest under
/// the tip, so each element carries the weight below it, g·(m0 + (N − j + 1)·ρA·L/N),
/// and each node hangs its elements' stretched lengths, l·(1 + T/EA), below the one
/// above (closed forms from E.1's wire). A rigid run has no wire table.
#[test]
fn a_wire_run_writes_its_nodes_beside_its_csv() {
    let tmp = tempfile::Builder::new().prefix("knuckle-wire-table").tempdir().unwrap();
    let dir = tmp.path();
    let out = Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["simulate", "lab-test-1-wire", "--set", "NWE=4", "--name", "w", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("w.wire.csv"));
    let (h, c) = read_columns(&dir.join("w.csv"));
    let (wh, w) = read_columns(&dir.join("w.wire.csv"));
    let col = |name: &str| &c[h.iter().position(|x| x == name).unwrap_or_else(|| panic!("{name}"))];
    let wcol = |name: &str| &w[wh.iter().position(|x| x == name).unwrap_or_else(|| panic!("{name}"))];
    let n = 4;
    assert_eq!(wh.len(), 1 + 5 * n);
    assert_eq!(wcol("time_s"), col("time_s"), "the CSV's rows");
    assert!(col("time_s").len() > 100);
    for axis in ["x", "y", "z"] {
        assert_eq!(wcol(&format!("node{n}_{axis}_m")), col(&format!("load_{axis}_m")), "node {n} is the load");
    }
    assert_eq!(wcol("element1_tension_N"), col("wire_tension_N"), "element 1 at the tip");
    // At rest at t = 0: E.1's wire (Dw 2 mm, RhoWire 7200, Ew 2e11), 1 m paid out, 16 kg, g 9.81.
    let (g, m0, length) = (9.81, 16.0, 1.0);
    let area = std::f64::consts::PI * 0.002f64.powi(2) / 4.0;
    let (rho_a, ea, l) = (7200.0 * area, 2e11 * area, length / n as f64);
    let mut z = col("tip_z_m")[0];
    for j in 1..=n {
        let tension = g * (m0 + (n - j + 1) as f64 * rho_a * l);
        let got = wcol(&format!("element{j}_tension_N"))[0];
        assert!((got - tension).abs() < 1e-9 * tension, "element {j}: {got} N vs {tension} N");
        assert_eq!(wcol(&format!("element{j}_slack_1"))[0], 0.0);
        z -= l * (1.0 + tension / ea);
        let node_z = wcol(&format!("node{j}_z_m"))[0];
        assert!((node_z - z).abs() < 1e-9, "node {j} at z {node_z} m vs {z} m");
        for axis in ["x", "y"] {
            assert_eq!(wcol(&format!("node{j}_{axis}_m"))[0], col(&format!("tip_{axis}_m"))[0], "under the tip");
        }
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("w.json")).unwrap()).unwrap();
    let listed = manifest["outputs"].as_array().unwrap().iter().find(|o| o["file"] == "w.wire.csv").unwrap();
    assert_eq!(listed["bytes"], std::fs::metadata(dir.join("w.wire.csv")).unwrap().len());
    let out = Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["simulate", "lab-test-1", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(!dir.join("lab-test-1.wire.csv").exists(), "a rigid load has no wire");
}
