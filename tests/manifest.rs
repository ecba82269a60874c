//! A run's manifest (`NAME.json`, `simulate --json`): what it records is checked against
//! the files it names (their SHA-256 computed here, with the sha2 crate), the spec and
//! scenario files on disk, and the summary line of the same run; runs of other
//! overrides land beside each other under names of their own.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

fn knuckle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_knuckle")).args(args).output().unwrap()
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn sha256(path: &Path) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(std::fs::read(path).unwrap()).iter().map(|b| format!("{b:02x}")).collect()
}

fn figure(manifest: &Value, name: &str) -> f64 {
    manifest["summary"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == name)
        .unwrap_or_else(|| panic!("no figure `{name}`"))["value"]
        .as_f64()
        .unwrap()
}

/// The number after `before` and before `after` in `text`.
fn number_in(text: &str, before: &str, after: &str) -> f64 {
    let rest = &text[text.find(before).unwrap_or_else(|| panic!("no `{before}` in {text}")) + before.len()..];
    rest[..rest.find(after).unwrap()].trim().parse().unwrap()
}

#[test]
fn the_manifest_records_the_run_and_names_its_files_by_content() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().to_str().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let printed =
        ok(&knuckle(&["simulate", "lab-test-1", "--set", "LAGR=30", "--rtol", "1e-7", "--out", out, "--json"]));
    let m: Value = serde_json::from_str(&printed).unwrap();
    let name = m["run"].as_str().unwrap();
    assert!(name.starts_with("lab-test-1-") && name.len() == "lab-test-1-".len() + 8, "{name}");
    assert_eq!(
        std::fs::read_to_string(tmp.path().join(format!("{name}.json"))).unwrap(),
        printed,
        "--json prints the file"
    );
    assert_eq!(m["knuckle"], env!("CARGO_PKG_VERSION"));
    assert_eq!(m["spec"]["name"], "knuckle_boom");
    assert_eq!(m["spec"]["sha256"].as_str().unwrap(), sha256(&root.join("kinematics-spec/knuckle_boom.toml")));
    assert_eq!(m["scenario"]["file"], "scenarios/lab-test-1.toml");
    assert_eq!(m["scenario"]["sha256"].as_str().unwrap(), sha256(&root.join("scenarios/lab-test-1.toml")));
    assert_eq!(m["configuration"], "short");
    assert_eq!(m["overrides"]["set"], serde_json::json!([{"name": "LAGR", "value": 30.0, "unit": "1"}]));
    assert_eq!(m["overrides"]["solver"], serde_json::json!(["--rtol 1e-7"]));
    assert_eq!(m["solver"]["relative_tolerance"], 1e-7);
    let files: Vec<&str> = m["outputs"].as_array().unwrap().iter().map(|f| f["file"].as_str().unwrap()).collect();
    assert_eq!(files, [format!("{name}.csv"), format!("{name}.svg")]);
    for f in m["outputs"].as_array().unwrap() {
        let path = tmp.path().join(f["file"].as_str().unwrap());
        assert_eq!(f["sha256"].as_str().unwrap(), sha256(&path), "{}", path.display());
        assert_eq!(f["bytes"].as_u64().unwrap(), std::fs::metadata(&path).unwrap().len());
    }
    let csv = std::fs::read_to_string(tmp.path().join(format!("{name}.csv"))).unwrap();
    assert_eq!(figure(&m, "samples") as usize, csv.lines().count() - 1, "a sample per row");
    let svg = std::fs::read_to_string(tmp.path().join(format!("{name}.svg"))).unwrap();
    assert!(svg.contains("overrides: LAGR = 30, --rtol 1e-7"), "the figure names the overrides");

    // The same run without --json: its summary line says what the manifest records.
    let again = tempfile::tempdir().unwrap();
    let line = ok(&knuckle(&[
        "simulate",
        "lab-test-1",
        "--set",
        "LAGR=30",
        "--rtol",
        "1e-7",
        "--out",
        again.path().to_str().unwrap(),
    ]));
    let m2: Value = serde_json::from_slice(&std::fs::read(again.path().join(format!("{name}.json"))).unwrap()).unwrap();
    assert_eq!(m2["outputs"], m["outputs"], "the same overrides give the same name and the same files");
    assert!((figure(&m, "travel_time") - number_in(&line, "travel ", " s")).abs() < 5e-4, "{line}");
    assert!((figure(&m, "peak_lower_motor_current_A") - number_in(&line, "peak currents ", "/")).abs() < 5e-3);
    assert_eq!(m["solver"]["steps"].as_f64().unwrap(), number_in(&line, "state; ", " steps"));
}

#[test]
fn runs_of_other_overrides_land_beside_each_other() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().to_str().unwrap();
    let name_of = |args: &[&str]| -> String {
        let mut all = vec!["simulate", "lab-test-2", "--out", out, "--json"];
        all.extend(args);
        let m: Value = serde_json::from_str(&ok(&knuckle(&all))).unwrap();
        m["run"].as_str().unwrap().to_string()
    };
    let plain = name_of(&[]);
    let slow = name_of(&["--set", "UAGR=20"]);
    let fast = name_of(&["--set", "UAGR=10"]);
    let sampled = name_of(&["--output-interval", "0.01"]);
    assert_eq!(plain, "lab-test-2", "no override, the scenario's name");
    let names = [&plain, &slow, &fast, &sampled];
    for (i, a) in names.iter().enumerate() {
        for b in &names[i + 1..] {
            assert_ne!(a, b);
        }
        for ext in ["csv", "svg", "json"] {
            assert!(tmp.path().join(format!("{a}.{ext}")).is_file(), "{a}.{ext}");
        }
    }
    let plain_svg = std::fs::read_to_string(tmp.path().join("lab-test-2.svg")).unwrap();
    assert!(!plain_svg.contains("overrides:"));
    // A name given is the files' stem.
    assert_eq!(name_of(&["--set", "UAGR=20", "--name", "slow-upper"]), "slow-upper");
    assert!(tmp.path().join("slow-upper.csv").is_file());
}

#[test]
fn a_bad_run_name_is_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("runs");
    for bad in ["../escape", ".hidden", "a b", ""] {
        let o = knuckle(&["simulate", "lab-test-1", "--name", bad, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "--name {bad:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--name"), "{err}");
        assert!(!out.exists(), "nothing written for --name {bad:?}");
    }
}

#[test]
fn a_sweep_writes_its_manifest_beside_its_csv_and_figure() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let printed = ok(&knuckle(&[
        "sweep",
        "fig-5.28",
        "--set",
        "m0=20",
        "--out",
        tmp.path().to_str().unwrap(),
        "--quiet",
        "--json",
    ]));
    let m: Value = serde_json::from_str(&printed).unwrap();
    let name = m["run"].as_str().unwrap();
    assert!(name.starts_with("fig-5.28-") && name.len() == "fig-5.28-".len() + 8, "{name}");
    assert_eq!(std::fs::read_to_string(tmp.path().join(format!("{name}.json"))).unwrap(), printed);
    assert_eq!(m["study"]["sha256"].as_str().unwrap(), sha256(&root.join("studies/fig-5.28.toml")));
    assert_eq!(m["spec"]["sha256"].as_str().unwrap(), sha256(&root.join("kinematics-spec/knuckle_boom.toml")));
    assert_eq!(m["configurations"], serde_json::json!(["long", "short"]));
    assert_eq!(m["overrides"]["set"], serde_json::json!([{"name": "m0", "value": 20.0, "unit": "kg"}]));
    for f in m["outputs"].as_array().unwrap() {
        assert_eq!(f["sha256"].as_str().unwrap(), sha256(&tmp.path().join(f["file"].as_str().unwrap())));
    }
    // The counts and the highest tip, read again from the CSV's own rows.
    let mut reader = csv::Reader::from_path(tmp.path().join(format!("{name}.csv"))).unwrap();
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (status, within, tip_z) = (col("status"), col("within_strokes"), col("tip_z_m"));
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(m["points"].as_u64().unwrap() as usize, rows.len());
    let outside = rows.iter().filter(|r| r[status].starts_with("outside the strokes")).count();
    assert_eq!(m["points_outside_the_strokes"].as_u64().unwrap() as usize, outside);
    let highest =
        rows.iter().filter(|r| &r[within] == "1").map(|r| r[tip_z].parse::<f64>().unwrap()).fold(f64::MIN, f64::max);
    assert!(
        (figure(&m, "highest_tip_z") - highest).abs() <= 1e-12 * highest.abs(),
        "to an ulp of serde_json's reading"
    );
}

#[test]
fn the_hoist_summary_gives_the_lift_the_csv_shows() {
    let tmp = tempfile::tempdir().unwrap();
    let m: Value =
        serde_json::from_str(&ok(&knuckle(&["simulate", "hoist", "--out", tmp.path().to_str().unwrap(), "--json"])))
            .unwrap();
    let mut reader = csv::Reader::from_path(tmp.path().join("hoist.csv")).unwrap();
    let z = reader.headers().unwrap().iter().position(|h| h == "load_z_m").unwrap();
    let heights: Vec<f64> = reader.records().map(|r| r.unwrap()[z].parse().unwrap()).collect();
    let lift = heights.iter().fold(f64::MIN, |a, &b| a.max(b)) - heights[0];
    let fall = heights[0] - heights.iter().fold(f64::MAX, |a, &b| a.min(b));
    assert!(lift > 0.5, "the hoist scenario lifts its load: {lift} m");
    // To 1e-12 relative: serde_json reads floats to within an ulp, not always exactly.
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (a.abs() + b.abs()) + 1e-300;
    assert!(close(figure(&m, "load_lift"), lift), "{} vs {lift}", figure(&m, "load_lift"));
    assert!(close(figure(&m, "load_fall"), fall.max(0.0)), "{} vs {fall}", figure(&m, "load_fall"));
    let line = ok(&knuckle(&["simulate", "hoist", "--out", tmp.path().to_str().unwrap()]));
    assert!((number_in(&line, "and rose up to ", " mm") - lift * 1e3).abs() < 0.05, "{line}");
}

#[test]
fn sweeps_of_other_overrides_and_their_shards_land_beside_each_other() {
    let tmp = tempfile::tempdir().unwrap();
    let out = |d: &str| tmp.path().join(d).to_str().unwrap().to_string();
    let run_name = |args: &[&str]| -> String {
        let m: Value = serde_json::from_str(&ok(&knuckle(args))).unwrap();
        m["run"].as_str().unwrap().to_string()
    };
    let (all, shards) = (out("all"), out("shards"));
    let plain = run_name(&["sweep", "fig-5.4", "--out", &all, "--quiet", "--json"]);
    let loaded = run_name(&["sweep", "fig-5.4", "--set", "m0=20", "--out", &all, "--quiet", "--json"]);
    assert_eq!(plain, "fig-5.4");
    assert!(loaded.starts_with("fig-5.4-") && loaded != plain);
    for name in [&plain, &loaded] {
        assert!(tmp.path().join("all").join(format!("{name}.csv")).is_file());
    }
    let svg = |name: &str| std::fs::read_to_string(tmp.path().join("all").join(format!("{name}.svg"))).unwrap();
    assert!(svg(&loaded).contains("overrides: m0 = 20 kg"), "the figure names the overrides");
    assert!(!svg(&plain).contains("overrides:"));
    // Shards of the same overrides carry the same name; their merge is that run's CSV.
    for k in 1..=2 {
        let shard = format!("{k}/2");
        ok(&knuckle(&["sweep", "fig-5.4", "--set", "m0=20", "--shard", &shard, "--out", &shards, "--quiet"]));
    }
    let shard: Value = serde_json::from_slice(
        &std::fs::read(tmp.path().join("shards").join(format!("{loaded}.shard-1-of-2.json"))).unwrap(),
    )
    .unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    assert_eq!(shard["study"], loaded.as_str());
    assert_eq!(shard["study_file"], "studies/fig-5.4.toml");
    assert_eq!(shard["study_sha256"].as_str().unwrap(), sha256(&root.join("studies/fig-5.4.toml")));
    assert_eq!(shard["spec"]["sha256"].as_str().unwrap(), sha256(&root.join("kinematics-spec/knuckle_boom.toml")));
    assert!(shard["wall_seconds"].as_f64().unwrap() > 0.0);
    let merged = out("merged");
    let line = ok(&knuckle(&["sweep", "merge", &merged, &shards]));
    assert!(line.contains(&format!("{loaded}.csv")), "{line}");
    assert_eq!(
        std::fs::read(tmp.path().join("merged").join(format!("{loaded}.csv"))).unwrap(),
        std::fs::read(tmp.path().join("all").join(format!("{loaded}.csv"))).unwrap()
    );
}

/// A scenario study's manifest sums its points' solver counts: a two-point study of lab
/// test 1 over `LAGR` against the two `simulate` runs of those values.
#[test]
fn a_scenario_study_records_its_runs_solver_counts_summed() {
    let tmp = tempfile::Builder::new().prefix("knuckle-manifest-solver").tempdir().unwrap();
    let dir = tmp.path();
    let study = dir.join("two.toml");
    std::fs::write(
        &study,
        "name = \"two\"\ndescription = \"lab test 1 at two gear ratios\"\nkind = \"scenario\"\n\
         scenario = \"lab-test-1\"\nconfiguration = \"short\"\nload_kg = 16.0\n\n\
         [[vary]]\nparameter = \"LAGR\"\nvalues = [20.0, 30.0]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let m: Value = serde_json::from_str(&ok(&knuckle(&[
        "sweep",
        study.to_str().unwrap(),
        "--json",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ])))
    .unwrap();
    let mut sum = [0u64; 4];
    for lagr in ["20", "30"] {
        let run: Value = serde_json::from_str(&ok(&knuckle(&[
            "simulate",
            "lab-test-1",
            "--set",
            &format!("LAGR={lagr}"),
            "--json",
            "--out",
            out.to_str().unwrap(),
        ])))
        .unwrap();
        for (k, key) in ["steps", "right_hand_sides", "factorizations", "newton_iterations"].iter().enumerate() {
            sum[k] += run["solver"][key].as_u64().unwrap();
        }
    }
    let got: Vec<u64> = ["steps", "right_hand_sides", "factorizations", "newton_iterations"]
        .iter()
        .map(|k| m["solver"][k].as_u64().unwrap_or_else(|| panic!("{k} in {}", m["solver"])))
        .collect();
    assert_eq!(got, sum, "the study's counts are its runs'");
    assert_eq!(m["solver"]["method"], "BDF");
    // A static study solves nothing in time: no solver record.
    let s: Value =
        serde_json::from_str(&ok(&knuckle(&["sweep", "fig-5.2", "--json", "--quiet", "--out", out.to_str().unwrap()])))
            .unwrap();
    assert!(s.get("solver").is_none(), "{}", s["solver"]);
}
