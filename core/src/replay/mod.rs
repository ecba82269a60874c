//! The 3-D replay of a run (`knuckle replay RUN.csv`, `simulate --replay`): one
//! self-contained HTML page that opens from `file://` with no network. The page inlines
//! the viewer (three.js and knuckle's own, `core/assets/replay-viewer.js`, bundled by
//! esbuild from `viewer/`, `scripts/build-viewer.sh`) and the run: the crane's geometry
//! from the spec file with the run's configuration and overrides ([`geometry`]), and the
//! CSV's joint angles, load, tension, slack and stop flags, resampled to at most
//! [`RATE_HZ`] rows per second. The viewer computes the pose from the angles through
//! the spec's frames and writes what it rendered into `<output id="replay-state">`.

pub mod geometry;
pub mod gltf;
pub mod study;

use std::path::Path;

use serde::Serialize;

use crate::io::compare::ComparedRun;

/// The most rows per second of run a replay keeps: the first row in each 1/`RATE_HZ` s
/// of the grid k/`RATE_HZ`,
/// and every row where a stop flag or the wire's slack (any element's) changes, and the last. A 600 s run
/// keeps at most 15 000 rows (about 2 MB of page besides the 0.6 MB viewer).
pub const RATE_HZ: f64 = 25.0;

/// The viewer, bundled (three.js r187 with OrbitControls, MIT, and `viewer/src/viewer.js`).
const VIEWER: &str = include_str!("../../assets/replay-viewer.js");

/// Why a replay cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The run could not be read back.
    #[error(transparent)]
    Run(#[from] crate::io::compare::CompareError),
    /// The run was made with another spec than this build's.
    #[error(
        "{csv}: the run was made with spec {spec} of SHA-256 {run_sha}, this build's is {build_sha}: \
         rerun the simulation with this build (or replay with the build that made it)"
    )]
    OtherSpec {
        /// The run's CSV.
        csv: String,
        /// The spec's name.
        spec: String,
        /// Its hash in the manifest.
        run_sha: String,
        /// This build's.
        build_sha: String,
    },
    /// A run at sea: the page does not draw the platform yet.
    #[error(
        "{csv}: a run at sea (its manifest's `sea`): the replay draws the crane on the floor and cannot show \
         the platform's motion yet; its CSV has the platform's columns (vessel_*_m, vessel_*_deg) to plot instead"
    )]
    AtSea {
        /// The run's CSV.
        csv: String,
    },
    /// The run's scenario, configuration or overrides cannot be rebuilt.
    #[error("{csv}: {why}")]
    Model {
        /// The run's CSV.
        csv: String,
        /// Why.
        why: String,
    },
    /// The CSV lacks a column the replay draws.
    #[error("{csv}: no column {column}, which the replay draws")]
    Column {
        /// The run's CSV.
        csv: String,
        /// The column.
        column: String,
    },
}

/// A column the page plots, with its label.
#[derive(Debug, Clone, Serialize)]
struct PlotColumn {
    label: String,
    values: Vec<f64>,
}

/// A stop flag's column.
#[derive(Debug, Clone, Serialize)]
struct StopColumn {
    name: String,
    values: Vec<f64>,
}

/// How the rows were resampled.
#[derive(Debug, Clone, Serialize)]
struct Resampling {
    rate_hz: f64,
    rows: usize,
    kept: usize,
}

/// The wire's columns the page draws ([`crate::io::wire_table`]), at the kept rows.
#[derive(Debug, Clone, Serialize)]
struct WireColumns {
    /// Each node's x, y and z \[m\] (nodes 1…N, node N at the load).
    nodes: Vec<[Vec<f64>; 3]>,
    /// Each element's slack flag (0/1).
    slack: Vec<Vec<f64>>,
}

/// What the page inlines (and the glTF animates).
#[derive(Debug, Clone, Serialize)]
pub struct ReplayData {
    name: String,
    title: String,
    overrides: String,
    geometry: geometry::Geometry,
    t: Vec<f64>,
    q: Vec<Vec<f64>>,
    tension: Option<Vec<f64>>,
    load: Option<[Vec<f64>; 3]>,
    slack: Option<Vec<f64>>,
    /// The wire's nodes and elements from the run's wire table, where it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    wire: Option<WireColumns>,
    stops: Vec<StopColumn>,
    plot: Vec<PlotColumn>,
    resampled: Resampling,
    /// `points` for a study's page, whose slider steps through its points.
    #[serde(skip_serializing_if = "Option::is_none")]
    mode: Option<&'static str>,
    /// A study's geometry per curve (its configuration and varied values).
    #[serde(skip_serializing_if = "Option::is_none")]
    geometries: Option<Vec<geometry::Geometry>>,
    /// Each point's curve, an index into `geometries` and `labels`.
    #[serde(skip_serializing_if = "Option::is_none")]
    geometry_of: Option<Vec<usize>>,
    /// Each curve's legend.
    #[serde(skip_serializing_if = "Option::is_none")]
    labels: Option<Vec<String>>,
    /// Each point: 1 within the strokes, 0 outside, null not evaluable.
    #[serde(skip_serializing_if = "Option::is_none")]
    within: Option<Vec<Option<u8>>>,
}

/// The rows a replay keeps of `t` with the event columns `events` (see [`RATE_HZ`]).
pub fn kept_rows(t: &[f64], events: &[&[f64]]) -> Vec<usize> {
    let mut kept = Vec::new();
    let mut next = f64::NEG_INFINITY;
    for (i, &ti) in t.iter().enumerate() {
        let changed = i > 0 && events.iter().any(|e| e[i] != e[i - 1]);
        if ti >= next || changed || i + 1 == t.len() {
            kept.push(i);
            if ti >= next {
                // The next slot of the grid k / RATE_HZ, not this row's time plus a period.
                next = ((ti * RATE_HZ).floor() + 1.0) / RATE_HZ;
            }
        }
    }
    kept
}

/// `v` rounded to `digits` significant digits (the page's numbers stay short).
fn significant(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return if v.is_finite() { 0.0 } else { f64::NAN };
    }
    let scale = 10f64.powi(digits - 1 - v.abs().log10().floor() as i32);
    (v * scale).round() / scale
}

/// What a replay of `run` (read with its manifest, [`crate::io::compare::read_run`])
/// shows, checked against this build's spec, with the columns `plot` in the page's small
/// plot (default: θ2 and θ3, or with the wire the tension and the load's height): for the
/// page ([`html`]) and the glTF ([`gltf::glb`]).
pub fn replay_data(run: &ComparedRun, plot: &[String]) -> Result<ReplayData, ReplayError> {
    let csv = run.csv.display().to_string();
    let spec = crate::spec::crane();
    if run.manifest.sea.is_some() {
        return Err(ReplayError::AtSea { csv });
    }
    if run.manifest.spec.sha256 != spec.info.sha256 {
        return Err(ReplayError::OtherSpec {
            csv,
            spec: run.manifest.spec.file.clone(),
            run_sha: run.manifest.spec.sha256.clone(),
            build_sha: spec.info.sha256.to_string(),
        });
    }
    let (scenario, model) = run_model(run).map_err(|why| ReplayError::Model { csv: csv.clone(), why })?;
    let value = |name: &str| model.get(name);
    let geometry =
        geometry::geometry(spec.source, &value).map_err(|why| ReplayError::Model { csv: csv.clone(), why })?;
    let column =
        |name: &str| run.column(name).ok_or_else(|| ReplayError::Column { csv: csv.clone(), column: name.to_string() });
    let t = column("time_s")?;
    let stop_names = ["lower_stop_low_1", "lower_stop_high_1", "upper_stop_low_1", "upper_stop_high_1"];
    let stops: Vec<&[f64]> = stop_names.iter().map(|n| column(n)).collect::<Result<_, _>>()?;
    let slack = run.column("wire_slack_1").filter(|s| s.iter().any(|v| v.is_finite()));
    let wire_table = crate::io::wire_table::read(run)?;
    let mut events = stops.clone();
    events.extend(slack);
    let kept = kept_rows(t, &events);
    let pick = |v: &[f64], digits: i32| kept.iter().map(|&i| significant(v[i], digits)).collect::<Vec<f64>>();
    let angles = geometry
        .coordinates
        .iter()
        .map(|c| column(&format!("{c}_rad")).map(|v| pick(v, 12)))
        .collect::<Result<Vec<_>, _>>()?;
    let on_wire = run.column("load_x_m").is_some_and(|v| v.iter().any(|x| x.is_finite()));
    let load = if on_wire {
        Some([pick(column("load_x_m")?, 10), pick(column("load_y_m")?, 10), pick(column("load_z_m")?, 10)])
    } else {
        None
    };
    let default_plot: Vec<String> = if on_wire {
        vec!["wire_tension_N".into(), "load_z_m".into()]
    } else {
        vec!["theta2_rad".into(), "theta3_rad".into()]
    };
    let plot = if plot.is_empty() { &default_plot } else { plot };
    let plot = plot
        .iter()
        .map(|name| {
            let values = column(name)?;
            let (label, scale) = crate::io::outputs::display_label(name);
            Ok(PlotColumn { label, values: kept.iter().map(|&i| significant(values[i] * scale, 6)).collect() })
        })
        .collect::<Result<Vec<_>, ReplayError>>()?;
    let data = ReplayData {
        name: run.manifest.run.clone(),
        title: format!("{}: {}", run.manifest.run, scenario.description),
        overrides: if run.manifest.overrides.is_empty() { String::new() } else { run.manifest.overrides.text() },
        geometry,
        t: pick(t, 12),
        q: angles,
        tension: on_wire.then(|| column("wire_tension_N").map(|v| pick(v, 6))).transpose()?,
        load,
        slack: slack.map(|s| pick(s, 1)),
        wire: wire_table.map(|w| WireColumns {
            nodes: w.nodes.iter().map(|n| [pick(&n[0], 10), pick(&n[1], 10), pick(&n[2], 10)]).collect(),
            slack: w.slack.iter().map(|v| pick(v, 1)).collect(),
        }),
        stops: stop_names
            .iter()
            .zip(&stops)
            .map(|(n, v)| StopColumn { name: n.trim_end_matches("_1").replace('_', " "), values: pick(v, 1) })
            .collect(),
        plot,
        resampled: Resampling { rate_hz: RATE_HZ, rows: t.len(), kept: kept.len() },
        mode: None,
        geometries: None,
        geometry_of: None,
        labels: None,
        within: None,
    };
    Ok(data)
}

/// The model the run ran: its scenario (built in, or its file, which must still have the
/// manifest's SHA-256), configuration and `--set` overrides.
fn run_model(run: &ComparedRun) -> Result<(crate::scenario::Scenario, crate::sim::crane::CraneModel), String> {
    use crate::scenario::Scenario;
    let m = &run.manifest;
    let scenario = match Scenario::built_in(&m.scenario.name).filter(|s| s.sha256 == m.scenario.sha256) {
        Some(s) => s,
        None => {
            let s = Scenario::read(Path::new(&m.scenario.file)).map_err(|e| format!("its scenario: {e}"))?;
            if s.sha256 != m.scenario.sha256 {
                return Err(format!(
                    "its scenario file {} changed since the run (its SHA-256 differs)",
                    m.scenario.file
                ));
            }
            s
        }
    };
    let overrides: Vec<(String, f64)> = m.overrides.set.iter().map(|p| (p.name.clone(), p.value)).collect();
    let model = scenario.model(Some(&m.configuration), &overrides).map_err(|e| e.to_string())?;
    Ok((scenario, model))
}

/// The page of `data`: the controls, the HUD, the plot's canvas, the state element, the
/// data (with `</` escaped) and the viewer.
pub fn html(data: &ReplayData) -> String {
    let json = serde_json::to_string(data).expect("replay data is JSON").replace("</", "<\\/");
    let title = crate::io::xml_escape(&data.title);
    let overrides = if data.overrides.is_empty() {
        String::new()
    } else {
        format!("<div>overrides: {}</div>", crate::io::xml_escape(&data.overrides))
    };
    let speeds: String = ["0.25", "0.5", "1", "2", "4"]
        .iter()
        .map(|s| format!("<option value=\"{s}\"{}>{s}x</option>", if *s == "1" { " selected" } else { "" }))
        .collect();
    format!(
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{title} (knuckle replay)</title>\n\
         <style>html,body{{margin:0;height:100%;overflow:hidden;font:13px sans-serif}}\
         #panel{{position:absolute;left:8px;top:8px;background:rgba(255,255,255,.88);padding:6px 9px;border-radius:4px;max-width:30em}}\
         #hud{{white-space:pre;font:12px monospace;margin-top:4px}}#plot{{position:absolute;right:8px;bottom:8px}}\
         #time{{width:22em;vertical-align:middle}}.note{{color:#555;font-size:11px}}</style>\n</head>\n<body>\n\
         <div id=\"panel\"><b>{title}</b>{overrides}\n<div><button id=\"play\">play</button> <select id=\"speed\" title=\"speed\">{speeds}</select> \
         <input id=\"time\" type=\"range\" title=\"time\"></div>\n<div id=\"hud\"></div>\n\
         <div class=\"note\">drag to orbit, wheel to zoom; {note} Axes x red, y green, z blue (up); \
         at theta1 = 0 the arm lies along +y.</div></div>\n\
         <canvas id=\"plot\" width=\"460\" height=\"130\"></canvas>\n<output id=\"replay-state\" hidden></output>\n\
         <script type=\"application/json\" id=\"replay-data\">{json}</script>\n<script>{VIEWER}</script>\n</body>\n</html>\n",
        note = if data.mode.is_some() {
            format!(
                "the slider steps through the study's {} points (#t=120 opens at point 120); the dots are the \
                 tips, blue within the strokes, orange outside.",
                data.resampled.rows
            )
        } else {
            format!(
                "#t=2.5 opens at 2.5 s. Rows kept: {} of {} (at most {RATE_HZ} per second).",
                data.resampled.kept, data.resampled.rows
            )
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_kept_at_the_rate_and_at_every_event() {
        let t: Vec<f64> = (0..=1000).map(|i| i as f64 * 1e-3).collect();
        let mut flag = vec![0.0; t.len()];
        flag[500..].iter_mut().for_each(|v| *v = 1.0);
        let kept = kept_rows(&t, &[&flag]);
        // 0, 0.04, ..., 0.96 (25 rows), the event at 0.5 and the last row.
        assert!(kept.contains(&500) && kept.contains(&1000) && kept.contains(&0));
        assert_eq!(kept.len(), 25 + 2, "{kept:?}");
        assert!(kept.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn significant_digits() {
        assert_eq!(significant(1471.9148503681583, 6), 1471.91);
        assert_eq!(significant(-0.000123456789, 3), -0.000123);
        assert_eq!(significant(0.0, 6), 0.0);
    }
}
