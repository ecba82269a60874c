//! docs/conventions.md says which way the axes point, where the origin is, how the angles
//! turn and in which order the FMU lists motors and actuators: its checks, run here on
//! the generated kinematics, the FMU's variable table and a run's manifest.

use std::process::Command;

fn tip(q_deg: &str) -> [f64; 3] {
    let out = Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["kinematics", "--config", "long", "--q-deg", q_deg, "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let t = v["tip"].as_array().unwrap();
    [0, 1, 2].map(|i| t[i].as_f64().unwrap())
}

#[test]
fn the_documented_frame_is_the_kinematics_frame() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/conventions.md")).unwrap();
    let spec = knuckle::specs::knuckle_boom::SPEC.configuration("long").unwrap();
    let value = |name: &str| spec.value(&knuckle::specs::knuckle_boom::SPEC, name).unwrap();
    let close = |a: f64, b: f64| (a - b).abs() < 5e-4;
    // Both arms level at θ1 = 0: along +y, at the lower arm joint's height h above the origin.
    let level = tip("0,0,0");
    assert!(close(level[0], 0.0) && close(level[1], value("L1") + value("L2")) && close(level[2], value("h")));
    assert!(doc.contains("tip z = 0.495 m = `h`") && doc.contains("y = 3.914 m = `L1 + L2`"));
    assert!(close(level[1], 3.914) && close(level[2], 0.495));
    // θ1 = 90°: anticlockwise seen from above, +y towards −x.
    let slewed = tip("90,0,0");
    assert!(close(slewed[0], -3.914) && close(slewed[1], 0.0), "{slewed:?}");
    assert!(doc.contains("`--q-deg 90,0,0`: tip at x = −3.914 m"));
    // θ2 > 0 raises the lower arm; θ3 < 0 folds the upper arm down.
    assert!(close(tip("0,30,0")[2], 2.452) && doc.contains("`--q-deg 0,30,0`: tip z 2.452 m"));
    assert!(close(tip("0,0,-30")[2], 0.015) && doc.contains("`--q-deg 0,0,-30`: tip z 0.015 m"));
}

#[test]
fn the_fmus_set_points_and_stop_flags_pair_as_documented() {
    use knuckle::fmi::variables::by_name;
    // The motor that moves state[k] is craneSetPoint1[k]; the lower and upper motors drive
    // actuators 1 and 2.
    for (k, coordinate) in [(1, "theta1"), (2, "theta2"), (3, "theta3")] {
        let motor = ["slew", "lower", "upper"][k - 1];
        let set_point = by_name(&format!("craneSetPoint1[{k}]")).unwrap();
        assert!(set_point.description.starts_with(&format!("{motor} motor")), "{}", set_point.description);
        let moved = knuckle::sim::Motor::from_name(motor).unwrap().topology().coordinate;
        assert_eq!(knuckle::spec::crane().info.coordinates[moved], coordinate);
    }
    for (j, actuator, set_point) in [(1, "lower", 2), (2, "upper", 3)] {
        let stop = by_name(&format!("stopHigh[{j}]")).unwrap();
        assert!(stop.description.starts_with(&format!("{actuator} actuator")), "{}", stop.description);
        assert!(stop.description.contains(&format!("craneSetPoint1[{set_point}], the {actuator} motor")));
    }
}

#[test]
fn a_manifest_refers_to_the_conventions() {
    let tmp = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["simulate", "lab-test-1", "--json", "--out", tmp.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let m: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(m["conventions"].as_str().unwrap().starts_with("docs/conventions.md: "));
    let help = Command::new(env!("CARGO_BIN_EXE_knuckle")).args(["simulate", "--help"]).output().unwrap();
    assert!(String::from_utf8_lossy(&help.stdout).contains("docs/conventions.md"));
}
