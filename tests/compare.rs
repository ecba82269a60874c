//! Issue 29, item 3: `knuckle compare` and `simulate --set NAME=A,B`: two geometries
//! overlaid, labelled by their overrides, their summary figures side by side with the
//! differences; the tip's offset between them against the closed form; and the
//! refusals (no manifest, a CSV changed after its run, no common column, an unknown
//! column) at exit 2 with nothing written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use knuckle::io::compare::{choose_columns, figure, read_run};

fn knuckle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_knuckle")).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs lab-test-1 with `L2` at `l2` into `dir` and returns its CSV.
fn run_l2(dir: &Path, l2: &str) -> PathBuf {
    let o = knuckle(&[
        "simulate",
        "lab-test-1",
        "--set",
        &format!("L2={l2}"),
        "--name",
        &format!("l2-{l2}"),
        "--out",
        s(dir),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir.join(format!("l2-{l2}.csv"))
}

fn refused(o: &Output, expected: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for e in expected {
        assert!(err.contains(e), "expected `{e}` in: {err}");
    }
}

#[test]
fn two_geometries_compare_side_by_side() {
    let tmp = tempfile::Builder::new().prefix("knuckle-compare").tempdir().unwrap();
    let runs = tmp.path().join("runs");
    let (a, b) = (run_l2(&runs, "1"), run_l2(&runs, "1.2"));
    let out = tmp.path().join("cmp");
    let o = knuckle(&["compare", s(&a), s(&b), "--out", s(&out), "--name", "l2", "--format", "both"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("L2 = 1 m") && stdout.contains("L2 = 1.2 m") && stdout.contains("travel_time [s]"),
        "{stdout}"
    );
    // The table: each run's figure from its manifest, and the difference.
    let manifest = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p.with_extension("json")).unwrap()).unwrap()
    };
    let travel = |m: &serde_json::Value| {
        m["summary"].as_array().unwrap().iter().find(|f| f["name"] == "travel_time").unwrap()["value"].as_f64().unwrap()
    };
    let (ta, tb) = (travel(&manifest(&a)), travel(&manifest(&b)));
    let table = std::fs::read_to_string(out.join("l2.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(table.as_bytes());
    assert_eq!(
        reader.headers().unwrap().iter().collect::<Vec<_>>(),
        ["figure", "unit", "L2 = 1 m", "L2 = 1.2 m", "L2 = 1.2 m - L2 = 1 m"]
    );
    let row = reader.records().map(|r| r.unwrap()).find(|r| &r[0] == "travel_time").unwrap();
    let v = |k: usize| row[k].parse::<f64>().unwrap();
    assert_eq!((v(2), v(3)), (ta, tb));
    assert_eq!(v(4), tb - ta);
    assert!(ta != tb, "the geometries differ in travel time");
    // The comparison's manifest names both inputs with their hashes.
    let m = manifest(&out.join("l2.csv"));
    let compared = m["compared"].as_array().unwrap();
    assert_eq!(compared.len(), 2);
    use sha2::Digest;
    let sha = |p: &Path| {
        sha2::Sha256::digest(std::fs::read(p).unwrap()).iter().map(|b| format!("{b:02x}")).collect::<String>()
    };
    assert_eq!(compared[1]["sha256"].as_str().unwrap(), sha(&b));
    assert_eq!(compared[1]["overrides"]["set"][0]["value"].as_f64(), Some(1.2));
    for f in ["l2.svg", "l2.png", "l2.json"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // The figure: a curve per run, the upper arm 0.2 m longer moves the tip by
    // 0.2 m along the arm's direction theta2 + theta3 (closed form, at t = 0).
    let runs = [read_run(&a).unwrap(), read_run(&b).unwrap()];
    let columns = choose_columns(&runs, &[]).unwrap();
    assert!(columns.contains(&"tip_y_m".to_string()) && columns.contains(&"theta2_rad".to_string()), "{columns:?}");
    let fig = figure(&runs, &columns, "test");
    let first = |title_col: &str, k: usize| {
        let i = columns.iter().position(|c| c == title_col).unwrap();
        fig.panels[i].series()[k].points[0].1
    };
    let direction = runs[0].column("theta2_rad").unwrap()[0] + runs[0].column("theta3_rad").unwrap()[0];
    assert!((first("tip_y_m", 1) - first("tip_y_m", 0) - 0.2 * direction.cos()).abs() < 1e-9);
    assert!((first("tip_z_m", 1) - first("tip_z_m", 0) - 0.2 * direction.sin()).abs() < 1e-9);
    assert_eq!(fig.panels[0].series().iter().map(|s| s.label.as_str()).collect::<Vec<_>>(), ["L2 = 1 m", "L2 = 1.2 m"]);
}

#[test]
fn a_list_in_set_runs_each_value_and_compares_them() {
    let tmp = tempfile::Builder::new().prefix("knuckle-compare-list").tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = knuckle(&[
        "simulate",
        "lab-test-1",
        "--set",
        "L2=1.0,1.1,1.2",
        "--set",
        "LAGR=30",
        "--replay",
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(stdout.matches("lab-test-1: simulated").count(), 3, "{stdout}");
    let csvs: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".csv"))
        .collect();
    assert_eq!(csvs.len(), 4, "three runs and the comparison's table: {csvs:?}");
    let pages = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "html"));
    assert_eq!(pages.count(), 3, "--replay: a page per run");
    let table = csvs.iter().find(|n| n.starts_with("lab-test-1-compare-")).unwrap();
    let text = std::fs::read_to_string(out.join(table)).unwrap();
    assert!(text.lines().next().unwrap().contains("\"L2 = 1.1 m, LAGR = 30\""), "{text}");
    // A list in sweep's --set is refused with the reason.
    let o = knuckle(&["sweep", "fig-5.2", "--set", "L2=1.0,1.1", "--out", s(&out)]);
    refused(&o, &["a list of values is for `simulate`"]);
}

#[test]
fn bad_comparisons_are_refused_and_write_nothing() {
    let tmp = tempfile::Builder::new().prefix("knuckle-compare-bad").tempdir().unwrap();
    let runs = tmp.path().join("runs");
    let (a, b) = (run_l2(&runs, "1"), run_l2(&runs, "1.2"));
    let out = tmp.path().join("cmp");
    // A CSV without its manifest.
    let lone = runs.join("lone.csv");
    std::fs::copy(&a, &lone).unwrap();
    refused(&knuckle(&["compare", s(&a), s(&lone), "--out", s(&out)]), &["lone.json: no manifest"]);
    // A CSV changed after its run.
    let mut text = std::fs::read_to_string(&b).unwrap();
    let last = text.lines().last().unwrap().to_owned();
    text.push_str(&last);
    text.push('\n');
    std::fs::write(&b, &text).unwrap();
    refused(&knuckle(&["compare", s(&a), s(&b), "--out", s(&out)]), &["l2-1.2.csv: does not match its manifest"]);
    // Runs without a common column: a run's manifest made to list a CSV of other columns.
    let other = runs.join("other.csv");
    std::fs::write(&other, "time_s,something_else_m\n0,1\n1,2\n").unwrap();
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.with_extension("json")).unwrap()).unwrap();
    use sha2::Digest;
    let bytes = std::fs::read(&other).unwrap();
    m["outputs"][0]["file"] = "other.csv".into();
    m["outputs"][0]["bytes"] = bytes.len().into();
    m["outputs"][0]["sha256"] =
        sha2::Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect::<String>().into();
    std::fs::write(runs.join("other.json"), serde_json::to_string(&m).unwrap()).unwrap();
    refused(&knuckle(&["compare", s(&a), s(&other), "--out", s(&out)]), &["share no column besides time_s"]);
    // An unknown column, with the closest.
    refused(
        &knuckle(&["compare", s(&a), s(&a), "--columns", "tip_zz_m", "--out", s(&out)]),
        &["--columns tip_zz_m", "tip_z_m"],
    );
    assert!(!out.exists(), "nothing written");
}
