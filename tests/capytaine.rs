//! The lab barge's hydrodynamic database against Capytaine itself (issue 31): re-runs
//! Capytaine 3.0.0 (pinned in `tools/capytaine/requirements.txt`) on the box with the
//! committed database's mesh and frequencies (`tools/capytaine/check.py`), checks the
//! committed `vessels/lab-barge.hydro.json` against the fresh run (added mass, damping
//! and excitation within 2 %), and knuckle's motion RAOs from the committed database
//! against Capytaine's own RAOs (`capytaine.post_pro.rao`) of the fresh run with the same
//! inertia, restoring, viscous damping and mooring at every frequency and heading of the
//! database: with the database's matrices as computed, to 1e-9 of each coordinate's
//! peak; with the symmetrised added mass and damping knuckle's runs use, within 2 % on
//! the coordinates the waves move.
//!
//! The venv is `target/capytaine-venv` (or `$KNUCKLE_CAPYTAINE_VENV`), made with
//! `python3 -m venv` and filled from PyPI when it is missing or its pins changed.

use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::{Matrix6, Vector3};

use knuckle::kinematics::registry::{spec, Variant};
use knuckle::scenario::Scenario;

/// The arguments the committed database was computed with (its `source`).
const BOX_BARGE_ARGUMENTS: [&str; 4] = ["--omega", "0.25:10:0.25", "--headings", "0,30,60,90,120,150,180"];

#[path = "support/venv.rs"]
mod support;

fn venv(root: &Path) -> PathBuf {
    support::venv(
        "KNUCKLE_CAPYTAINE_VENV",
        root.join("target").join("capytaine-venv"),
        &root.join("tools/capytaine/requirements.txt"),
        None,
    )
}

fn matrix_json(m: &Matrix6<f64>) -> serde_json::Value {
    serde_json::json!((0..6).map(|i| (0..6).map(|j| m[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>())
}

#[test]
fn the_database_and_knuckles_raos_agree_with_capytaine() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let python = venv(&root);
    // knuckle's matrices: the barge of barge-heave-decay at rest.
    let scenario = Scenario::built_in("barge-heave-decay").unwrap();
    let model = scenario.model(None, &[]).unwrap();
    let platform = &model.base.as_ref().unwrap().platform;
    let mut q = vec![0.0; 6];
    q.extend(Vector3::from(scenario.initial_pose).iter());
    let k = (spec("knuckle_boom_at_sea").unwrap().evaluate_any)(Variant::Parametric(&platform.parameters), &q)
        .unwrap()
        .unwrap();
    let m = Matrix6::from_fn(|i, j| k.mass_matrix[(i, j)]);
    let vessel = &platform.vessel;
    let g = model.get("g").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let matrices = dir.path().join("matrices.json");
    let raos = dir.path().join("raos.json");
    let json = serde_json::json!({
        "inertia_matrix": matrix_json(&m),
        "hydrostatic_stiffness": matrix_json(&vessel.hydrostatic_stiffness(g)),
        "dissipation": matrix_json(&vessel.other_damping()),
        "stiffness": matrix_json(&vessel.mooring_stiffness_matrix()),
    });
    std::fs::write(&matrices, json.to_string()).unwrap();
    let out = Command::new(&python)
        .arg(root.join("tools/capytaine/check.py"))
        .arg("--database")
        .arg(root.join("vessels/lab-barge.hydro.json"))
        .arg("--matrices")
        .arg(&matrices)
        .arg("--out")
        .arg(&raos)
        .arg("--")
        .args(BOX_BARGE_ARGUMENTS)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("database: within 2 %"), "{stdout}");
    let theirs: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&raos).unwrap()).unwrap();
    let number = |v: &serde_json::Value| v.as_f64().unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for (h, heading) in theirs["headings_deg"].as_array().unwrap().iter().enumerate() {
        let beta = number(heading).to_radians();
        let rows: Vec<_> = theirs["omega_rad_s"].as_array().unwrap().iter().enumerate().collect();
        // Each coordinate's scale: its largest RAO over the frequencies at this heading.
        let capytaine: Vec<[nalgebra::Complex<f64>; 6]> = rows
            .iter()
            .map(|(w, _)| {
                std::array::from_fn(|d| {
                    nalgebra::Complex::new(number(&theirs["re"][h][*w][d]), number(&theirs["im"][h][*w][d]))
                })
            })
            .collect();
        let scale: [f64; 6] = std::array::from_fn(|d| capytaine.iter().map(|r| r[d].norm()).fold(0.0, f64::max));
        for ((_, omega), expected) in rows.iter().zip(&capytaine) {
            let omega = number(omega);
            // knuckle's RAO of the database's matrices as Capytaine computed them, and
            // of the symmetrised added mass and damping its runs use.
            let as_computed = vessel.database.radiation_at(omega);
            let exact = knuckle::sea::rao::motion_rao(vessel, &m, omega, beta, g, as_computed).expect("inside");
            let symmetric = knuckle::sea::rao::motion_rao(vessel, &m, omega, beta, g, None).expect("inside");
            for d in 0..6 {
                let error = (exact[d] - expected[d]).norm() / scale[d].max(f64::MIN_POSITIVE);
                worst.0 = worst.0.max(error);
                assert!(
                    error < 1e-9,
                    "heading {} deg, {omega} rad/s, coordinate {d}: {} against {}",
                    number(heading),
                    exact[d],
                    expected[d]
                );
                // The symmetrisation moves the coordinates the waves at this heading
                // barely move (below a tenth of their group's peak: translations in
                // m/m, rotations in rad/m; sway, roll and yaw in head seas, pitch in
                // beam seas), which the BEM's asymmetry drives; the others within 2 %.
                let group = if d < 3 { &scale[..3] } else { &scale[3..] };
                if scale[d] >= 0.1 * group.iter().copied().fold(0.0, f64::max) {
                    let error = (symmetric[d] - expected[d]).norm() / scale[d];
                    worst.1 = worst.1.max(error);
                    assert!(
                        error < 0.02,
                        "heading {} deg, {omega} rad/s, coordinate {d}: knuckle {} against Capytaine {}",
                        number(heading),
                        symmetric[d],
                        expected[d]
                    );
                }
            }
        }
    }
    println!(
        "knuckle's RAOs against Capytaine's, largest difference of each coordinate's peak: {:.1e} as computed, {:.1e} symmetrised",
        worst.0, worst.1
    );
}
