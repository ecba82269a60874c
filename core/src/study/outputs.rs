//! What a sweep writes: its CSV (or a shard's), the figure and the manifest of a whole
//! run ([`SweepManifest`]) or a shard's [`ShardManifest`], under the run's name, published
//! together.

use std::path::{Path, PathBuf};

use crate::io::manifest::{Figure, FileRef, OutputFile, Overrides, SweepManifest};
use crate::study::merge::ShardManifest;
use crate::study::sweep::SweepResult;
use crate::study::Study;

/// File name of shard `k` of `n` of the study `name`.
pub fn shard_file(name: &str, k: usize, n: usize) -> String {
    format!("{name}.shard-{k}-of-{n}.csv")
}

/// Writes the sweep's files into `dir`, published together: the CSV, and for a whole
/// run its figure (in `format`) and its manifest [`SweepManifest`] (with the command line's
/// `recorded` overrides), for a shard its [`ShardManifest`] (with the overrides as
/// words, `overrides`). Returns the paths written and the manifest's text.
pub fn write_outputs(
    study: &Study,
    result: &SweepResult,
    dir: &Path,
    shard: Option<(usize, usize)>,
    (overrides, recorded): (&[String], &Overrides),
    format: crate::io::figure::Format,
) -> Result<(Vec<PathBuf>, String), crate::io::atomic::WriteError> {
    use crate::io::atomic::{publish, Pending};
    let stage = Pending::with_text;
    let csv_path = output_path(dir, study, shard);
    let mut paths = vec![csv_path.clone()];
    let mut files = vec![stage(&csv_path, &result.csv)?];
    let manifest = match shard {
        None => {
            if let Some(figure) = result.figure(study, &recorded.text()) {
                let figure_paths = format.paths(dir, &study.name);
                files.extend(crate::io::figure::figure_files(&figure, &figure_paths)?);
                paths.extend(figure_paths);
            }
            let outputs = files.iter().map(Pending::output_file).collect::<Result<Vec<_>, _>>()?;
            sweep_manifest(study, result, recorded, outputs).to_json()
        }
        Some(shard) => {
            let manifest = ShardManifest::new(study, overrides, shard, &result.csv, result.wall_seconds);
            serde_json::to_string_pretty(&manifest).expect("a manifest is JSON") + "\n"
        }
    };
    let json_path = csv_path.with_extension("json");
    files.push(stage(&json_path, &manifest)?);
    paths.push(json_path);
    publish(files)?;
    Ok((paths, manifest))
}

/// The manifest of a whole sweep of `study` with its `result`, the command line's
/// `recorded` overrides and its files `outputs`.
fn sweep_manifest(
    study: &Study,
    result: &SweepResult,
    recorded: &Overrides,
    outputs: Vec<OutputFile>,
) -> SweepManifest {
    let figure = |name: String, value: f64, unit: &str| Figure { name, value, unit: unit.into() };
    let mut summary = Vec::new();
    for (label, [lower, upper]) in &result.peaks {
        summary.push(figure(format!("peak_lower_actuator_force {label}"), *lower, "N"));
        summary.push(figure(format!("peak_upper_actuator_force {label}"), *upper, "N"));
    }
    if result.highest_tip.iter().all(|v| v.is_finite()) {
        summary.push(figure("highest_tip_z".into(), result.highest_tip[0], "m"));
        summary.push(figure("highest_tip_reach".into(), result.highest_tip[1], "m"));
    }
    SweepManifest {
        knuckle: env!("CARGO_PKG_VERSION").into(),
        conventions: crate::io::manifest::CONVENTIONS.into(),
        run: study.name.clone(),
        spec: crate::io::manifest::spec_ref(),
        study: FileRef { name: study.name.clone(), file: study.file.clone(), sha256: study.sha256.clone() },
        configurations: study.configurations.iter().map(|c| c.name().to_string()).collect(),
        overrides: recorded.clone(),
        solver: result.solver.as_ref().map(|(t, s)| crate::io::manifest::SolverRecord::new(t, s)),
        points: result.points,
        failed_points: result.failed,
        points_outside_the_strokes: result.outside,
        summary,
        outputs,
        wall_seconds: result.wall_seconds,
    }
}

/// Every file a sweep of `study` into `dir` may write: the CSV, the figure of a whole run
/// and the manifest.
pub fn output_paths(
    study: &Study,
    dir: &Path,
    shard: Option<(usize, usize)>,
    format: crate::io::figure::Format,
) -> Vec<PathBuf> {
    let csv = output_path(dir, study, shard);
    let json = csv.with_extension("json");
    match shard {
        None => std::iter::once(csv).chain(format.paths(dir, &study.name)).chain([json]).collect(),
        Some(_) => vec![csv, json],
    }
}

/// Where a sweep of `study` writes: `DIR/NAME.csv`, or the shard's file.
pub fn output_path(dir: &Path, study: &Study, shard: Option<(usize, usize)>) -> PathBuf {
    match shard {
        None => dir.join(format!("{}.csv", study.name)),
        Some((k, n)) => dir.join(shard_file(&study.name, k, n)),
    }
}
