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
