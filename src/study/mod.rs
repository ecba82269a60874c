//! Design studies (thesis chapter 5): a study file names a configuration (or several),
//! the load, fixed parameter overrides, parameters to vary (a grid) and the poses to
//! evaluate; [`statics`] computes each point, [`sweep`] runs the points in parallel,
//! in shards, and writes them.
//!
//! ```toml
//! name = "fig-5.3"
//! description = "lower actuator force and length over theta2 for ten h"
//! kind = "static"
//! configuration = "long"          # or ["long", "short"]: one series each
//! load_kg = 16.0
//!
//! [parameters]                    # fixed overrides, as in scenario files (SI units)
//! L1 = 2.9
//!
//! [[vary]]                        # several tables make a grid (the first varies slowest)
//! parameter = "h"                 # any spec or drive parameter
//! from = 0.1                      # from/step/count, or values = [...]
//! step = 0.1
//! count = 10
//! # tied = ["w"]                  # parameters set to the same value
//!
//! [poses]                         # or [[poses]] with a `label` each: several protocols
//! theta1_deg = 0.0                # a number or { from, to, step }
//! theta2_deg = { from = 5.0, to = 85.0, step = 0.5 }
//! theta3_deg = -45.0
//! ```
//!
//! `kind = "scenario"` runs a scenario per point instead (`scenario = "lab-test-1"`, a
//! built-in name or a file relative to the study; no `[poses]`: the scenario's own), over
//! the `[[vary]]` grid of any spec or drive parameter, and records its key figures.
//!
//! Points are ordered configuration, then the `[[vary]]` values (the first table
//! slowest), then protocol and pose: the same order whatever the thread count or shard.

pub mod figure;
pub mod merge;
pub mod statics;
pub mod sweep;

use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use crate::naming::{closest, did_you_mean};
use crate::specs::knuckle_boom::{self, Configuration};

/// The built-in studies: file name and text.
pub const BUILT_IN: &[(&str, &str)] = &[
    ("fig-5.2.toml", include_str!("../../studies/fig-5.2.toml")),
    ("fig-5.3.toml", include_str!("../../studies/fig-5.3.toml")),
    ("fig-5.4.toml", include_str!("../../studies/fig-5.4.toml")),
    ("fig-5.5.toml", include_str!("../../studies/fig-5.5.toml")),
    ("fig-5.6.toml", include_str!("../../studies/fig-5.6.toml")),
    ("fig-5.7.toml", include_str!("../../studies/fig-5.7.toml")),
    ("fig-5.8.toml", include_str!("../../studies/fig-5.8.toml")),
    ("fig-5.9.toml", include_str!("../../studies/fig-5.9.toml")),
    ("fig-5.10.toml", include_str!("../../studies/fig-5.10.toml")),
    ("fig-5.11.toml", include_str!("../../studies/fig-5.11.toml")),
    ("fig-5.12.toml", include_str!("../../studies/fig-5.12.toml")),
    ("fig-5.13.toml", include_str!("../../studies/fig-5.13.toml")),
    ("fig-5.28.toml", include_str!("../../studies/fig-5.28.toml")),
    ("lift-height.toml", include_str!("../../studies/lift-height.toml")),
    ("workspace.toml", include_str!("../../studies/workspace.toml")),
    ("tilting-moment.toml", include_str!("../../studies/tilting-moment.toml")),
    ("drive-sizing.toml", include_str!("../../studies/drive-sizing.toml")),
];

/// A study file that cannot be used: where and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct StudyError {
    /// The file.
    pub file: String,
    /// Line (1-based).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// What a study computes per point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudyKind {
    /// Statics at each pose ([`statics::StaticPoint`]).
    Static,
    /// A scenario run per point ([`Study::scenario`]), its key figures.
    Scenario,
}

/// One varied parameter: its values, and the parameters tied to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// The parameter's name (spec or drive table).
    pub parameter: String,
    /// Parameters set to the same value.
    pub tied: Vec<String>,
    /// Its values, in order.
    pub values: Vec<f64>,
}

/// A set of poses with a label (a protocol of the thesis: the lower arm lifted at a
/// fixed θ3, the upper arm at a fixed θ2).
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    /// The label (empty for a single unlabelled `[poses]` table).
    pub label: String,
    /// Its poses [deg, as written], θ1 slowest, θ3 fastest.
    pub poses: Vec<[f64; 3]>,
}

/// A validated study.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// Name (the output files' stem).
    pub name: String,
    /// One line.
    pub description: String,
    /// The file it came from.
    pub file: String,
    /// What it computes.
    pub kind: StudyKind,
    /// The configurations, a series each.
    pub configurations: Vec<Configuration>,
    /// The load at the tip \[kg\] (`m0`).
    pub load: f64,
    /// Fixed overrides (name, value), in file order.
    pub parameters: Vec<(String, f64)>,
    /// The varied parameters.
    pub vary: Vec<Vary>,
    /// The protocols (a scenario study: one, the scenario's initial pose).
    pub protocols: Vec<Protocol>,
    /// The scenario a `kind = "scenario"` study runs, with the study's load.
    pub scenario: Option<Box<crate::scenario::Scenario>>,
    /// The SHA-256 of the study's text (hexadecimal): shards of one study carry it.
    pub sha256: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileStudy {
    name: Spanned<String>,
    description: String,
    kind: Spanned<String>,
    configuration: Spanned<OneOrMany>,
    load_kg: Spanned<f64>,
    #[serde(default)]
    parameters: std::collections::BTreeMap<Spanned<String>, Spanned<f64>>,
    #[serde(default)]
    vary: Vec<Spanned<FileVary>>,
    poses: Option<Spanned<FilePoses>>,
    scenario: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum OneOrMany {
    One(String),
    Many(Vec<String>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileVary {
    parameter: Spanned<String>,
    from: Option<Spanned<f64>>,
    step: Option<Spanned<f64>>,
    count: Option<Spanned<i64>>,
    values: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    tied: Vec<Spanned<String>>,
}

/// `[poses]` or `[[poses]]`: one protocol or several. Deserialized by a visitor (an
/// untagged enum would buffer the tables and lose the spans inside).
enum FilePoses {
    One(FileProtocol),
    Many(Vec<FileProtocol>),
}

impl<'de> Deserialize<'de> for FilePoses {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<FilePoses, D::Error> {
        struct Poses;
        impl<'de> serde::de::Visitor<'de> for Poses {
            type Value = FilePoses;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a [poses] table or [[poses]] tables")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<FilePoses, A::Error> {
                FileProtocol::deserialize(serde::de::value::MapAccessDeserializer::new(map)).map(FilePoses::One)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<FilePoses, A::Error> {
                Vec::<FileProtocol>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq)).map(FilePoses::Many)
            }
        }
        d.deserialize_any(Poses)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileProtocol {
    label: Option<String>,
    theta1_deg: Spanned<toml::Value>,
    theta2_deg: Spanned<toml::Value>,
    theta3_deg: Spanned<toml::Value>,
}

/// `x` rounded to 12 significant digits: `from + i·step` without the binary rounding
/// of the step (0.1 + 2·0.1 is 0.3, not 0.30000000000000004).
fn tidy(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(11 - x.abs().log10().floor() as i32);
    let y = (x * scale).round() / scale;
    if y.is_finite() {
        y
    } else {
        x
    }
}

/// Most `[[vary]]` tables a study may have.
pub const MAX_VARY: usize = 8;

/// Most values a `[[vary]]` table or an angle range may have.
pub const MAX_VALUES: usize = 1_000_000;

/// Most points a study may have unless `--max-points` raises it: a static study's
/// million points take about 0.3 GB of memory for their CSV and statics and a few
/// seconds; a scenario study's a run each.
pub const DEFAULT_MAX_POINTS: usize = 1_000_000;

/// A `{ from, to, step }` range of angles (or one angle), before its values are made.
#[derive(Debug, Clone, Copy)]
struct AngleRange {
    from: f64,
    step: f64,
    count: usize,
}

impl AngleRange {
    fn values(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.count).map(|k| tidy(self.from + self.step * k as f64))
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

impl Study {
    /// Parses and validates a study from `text` with at most [`DEFAULT_MAX_POINTS`]
    /// points; `file` names it in errors, and a scenario file it names is looked up
    /// relative to `file`'s directory.
    pub fn parse(text: &str, file: &str) -> Result<Study, StudyError> {
        Study::parse_limited(text, file, DEFAULT_MAX_POINTS)
    }

    /// [`Study::parse`] with at most `max_points` points: the count is computed with
    /// checked arithmetic from the tables' sizes before any value or pose is made.
    pub fn parse_limited(text: &str, file: &str, max_points: usize) -> Result<Study, StudyError> {
        let err = |line: usize, message: String| StudyError { file: file.into(), line, message };
        let at = |span: std::ops::Range<usize>, message: String| err(line_of(text, span.start), message);
        let raw: FileStudy = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(1, |s| line_of(text, s.start));
            err(line, e.message().to_string())
        })?;
        let kind = match raw.kind.get_ref().as_str() {
            "static" => StudyKind::Static,
            "scenario" => StudyKind::Scenario,
            other => return Err(at(raw.kind.span(), format!("unknown study kind `{other}`; known: static, scenario"))),
        };
        let names = match raw.configuration.get_ref() {
            OneOrMany::One(n) => vec![n.clone()],
            OneOrMany::Many(v) => v.clone(),
        };
        if names.is_empty() {
            return Err(at(raw.configuration.span(), "configuration: name at least one".into()));
        }
        let mut configurations = Vec::new();
        for n in &names {
            let c = Configuration::from_name(n).ok_or_else(|| {
                let known: Vec<&str> = knuckle_boom::SPEC.configurations.iter().map(|c| c.name).collect();
                at(raw.configuration.span(), format!("unknown configuration `{n}`; known: {}", known.join(", ")))
            })?;
            configurations.push(c);
        }
        let load = *raw.load_kg.get_ref();
        if !(load.is_finite() && load >= 0.0) {
            return Err(at(
                raw.load_kg.span(),
                format!("load_kg = {}: must be a finite mass ≥ 0", crate::naming::number(load)),
            ));
        }
        // `m0` may be varied (with and without the load) but is fixed by load_kg.
        let known = |name: &Spanned<String>, what: &str| -> Result<(), StudyError> {
            let n = name.get_ref();
            if knuckle_boom::SPEC.parameter_index(n).is_some()
                || crate::sim::parameters::drive_parameter_index(n).is_some()
            {
                if n == "m0" && !what.starts_with("[[vary]] parameter") {
                    return Err(at(name.span(), format!("{what}: set the load with load_kg, not m0")));
                }
                Ok(())
            } else {
                Err(at(
                    name.span(),
                    format!(
                        "{what}: unknown parameter `{n}`{}",
                        did_you_mean(&closest(n, crate::sim::crane::parameter_names()))
                    ),
                ))
            }
        };
        let mut parameters = Vec::new();
        let mut fixed: Vec<(&Spanned<String>, &Spanned<f64>)> = raw.parameters.iter().collect();
        fixed.sort_by_key(|(k, _)| k.span().start);
        for (k, v) in fixed {
            known(k, "[parameters]")?;
            if !v.get_ref().is_finite() {
                return Err(at(
                    v.span(),
                    format!("{} = {}: not a finite number", k.get_ref(), crate::naming::number(*v.get_ref())),
                ));
            }
            parameters.push((k.get_ref().clone(), *v.get_ref()));
        }
        if raw.vary.len() > MAX_VARY {
            return Err(at(raw.vary[MAX_VARY].span(), format!("[[vary]]: at most {MAX_VARY} tables")));
        }
        // Each table's values as (from, step, count) or a list, counted before made.
        let mut vary_tables = Vec::new();
        for v in &raw.vary {
            let table = v.get_ref();
            known(&table.parameter, "[[vary]] parameter")?;
            for t in &table.tied {
                known(t, "[[vary]] tied")?;
            }
            let values = match (&table.values, &table.from, &table.step, &table.count) {
                (Some(values), None, None, None) => {
                    if values.get_ref().is_empty() {
                        return Err(at(values.span(), "[[vary]] values: the list is empty".into()));
                    }
                    if values.get_ref().len() > MAX_VALUES {
                        return Err(at(values.span(), format!("[[vary]] values: more than {MAX_VALUES}")));
                    }
                    if let Some(x) = values.get_ref().iter().find(|x| !x.is_finite()) {
                        return Err(at(values.span(), format!("[[vary]] values: {x} is not a finite number")));
                    }
                    Err(values.get_ref())
                }
                (None, Some(from), Some(step), Some(count)) => {
                    let n = *count.get_ref();
                    if n < 1 || n as u64 > MAX_VALUES as u64 {
                        return Err(at(count.span(), format!("[[vary]] count = {n}: must be 1 to {MAX_VALUES}")));
                    }
                    let (f, s) = (*from.get_ref(), *step.get_ref());
                    if !(f.is_finite() && s.is_finite()) || (s == 0.0 && n > 1) {
                        return Err(at(
                            step.span(),
                            format!("[[vary]] step = {}: must be a finite non-zero number", crate::naming::number(s)),
                        ));
                    }
                    if !(f + s * (n - 1) as f64).is_finite() {
                        return Err(at(step.span(), "[[vary]]: the last value is not a finite number".into()));
                    }
                    Ok(AngleRange { from: f, step: s, count: n as usize })
                }
                _ => {
                    return Err(at(
                        v.span(),
                        "[[vary]] needs either `values` or all of `from`, `step` and `count`".into(),
                    ))
                }
            };
            vary_tables.push((table, values));
        }
        let mut scenario = None;
        let tables = match (kind, &raw.poses, &raw.scenario) {
            (StudyKind::Static, None, _) => return Err(err(1, "a static study needs a [poses] table".into())),
            (StudyKind::Static, Some(_), Some(sc)) => {
                return Err(at(sc.span(), "`scenario` does not apply to kind = \"static\"".into()))
            }
            (StudyKind::Scenario, Some(p), _) => {
                return Err(at(
                    p.span(),
                    "[poses] does not apply to kind = \"scenario\" (the scenario has its pose)".into(),
                ))
            }
            (StudyKind::Scenario, None, None) => {
                return Err(at(
                    raw.kind.span(),
                    "kind = \"scenario\" needs `scenario` (a built-in name or a file)".into(),
                ))
            }
            (StudyKind::Scenario, None, Some(sc)) => {
                let given = sc.get_ref();
                let found = if given.ends_with(".toml") {
                    let dir = Path::new(file).parent().unwrap_or(Path::new("."));
                    crate::scenario::Scenario::read(&dir.join(given))
                        .map_err(|e| at(sc.span(), format!("scenario `{given}`: {e}")))?
                } else {
                    crate::scenario::Scenario::built_in(given).ok_or_else(|| {
                        let known: Vec<String> =
                            crate::scenario::Scenario::list().into_iter().map(|(n, _)| n).collect();
                        at(sc.span(), format!("unknown scenario `{given}`; built in: {}", known.join(", ")))
                    })?
                };
                let mut found = Box::new(found);
                found.load = load;
                scenario = Some(found);
                Vec::new()
            }
            (StudyKind::Static, Some(p), None) => match p.get_ref() {
                FilePoses::One(p) => vec![p],
                FilePoses::Many(v) => v.iter().collect(),
            },
        };
        if kind == StudyKind::Static && tables.is_empty() {
            return Err(at(raw.poses.as_ref().expect("static").span(), "[[poses]]: give at least one table".into()));
        }
        let mut ranges = Vec::new();
        for (i, p) in tables.iter().enumerate() {
            let angles = |a: &Spanned<toml::Value>, key: &str| -> Result<AngleRange, StudyError> {
                let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
                let shown = crate::naming::number;
                match a.get_ref() {
                    toml::Value::Table(t) => {
                        if let Some(k) = t.keys().find(|k| !["from", "to", "step"].contains(&k.as_str())) {
                            return Err(at(a.span(), format!("{key}: unknown key `{k}`; a range has from, to, step")));
                        }
                        let get = |k: &str| {
                            t.get(k)
                                .and_then(number)
                                .ok_or_else(|| at(a.span(), format!("{key}: the range needs a number `{k}`")))
                        };
                        let (f, t, s) = (get("from")?, get("to")?, get("step")?);
                        if !(f.is_finite() && t.is_finite() && s.is_finite()) {
                            return Err(at(a.span(), format!("{key}: from, to and step must be finite")));
                        }
                        if t == f {
                            return Ok(AngleRange { from: f, step: 0.0, count: 1 });
                        }
                        if s == 0.0 || (t - f).signum() != s.signum() {
                            return Err(at(
                                a.span(),
                                format!(
                                    "{key}: step {} does not lead from {} to {} (it must be non-zero, of the sign of to − from)",
                                    shown(s),
                                    shown(f),
                                    shown(t)
                                ),
                            ));
                        }
                        let n = ((t - f) / s + 1e-9).floor() + 1.0;
                        if n.is_nan() || n > MAX_VALUES as f64 {
                            return Err(at(a.span(), format!("{key}: {} angles, more than {MAX_VALUES}", shown(n))));
                        }
                        Ok(AngleRange { from: f, step: s, count: n as usize })
                    }
                    v => match number(v) {
                        Some(x) if x.is_finite() => Ok(AngleRange { from: x, step: 0.0, count: 1 }),
                        _ => Err(at(a.span(), format!("{key}: a finite angle in degrees or {{ from, to, step }}"))),
                    },
                }
            };
            let label = p.label.clone().unwrap_or_default();
            if tables.len() > 1 && label.is_empty() {
                return Err(at(
                    raw.poses.as_ref().expect("static").span(),
                    format!("[[poses]] table {}: several tables need a `label` each", i + 1),
                ));
            }
            ranges.push((
                label,
                [
                    angles(&p.theta1_deg, "theta1_deg")?,
                    angles(&p.theta2_deg, "theta2_deg")?,
                    angles(&p.theta3_deg, "theta3_deg")?,
                ],
            ));
        }
        // The point count, checked, before any value or pose is made.
        let vary_counts: Vec<usize> =
            vary_tables.iter().map(|(_, v)| v.as_ref().map_or_else(|l| l.len(), |r| r.count)).collect();
        let grid = vary_counts.iter().try_fold(1usize, |a, &n| a.checked_mul(n));
        let poses = match &scenario {
            Some(_) => Some(1),
            None => ranges.iter().try_fold(0usize, |a, (_, r)| {
                a.checked_add(r[0].count.checked_mul(r[1].count)?.checked_mul(r[2].count)?)
            }),
        };
        let total = grid.zip(poses).and_then(|(g, p)| g.checked_mul(p)?.checked_mul(configurations.len()));
        if total.is_none_or(|t| t > max_points) {
            let line = raw
                .vary
                .first()
                .map(|v| line_of(text, v.span().start))
                .or_else(|| raw.poses.as_ref().map(|p| line_of(text, p.span().start)))
                .unwrap_or(1);
            let size = |n: Option<usize>| n.map_or("more than 2^64".to_string(), |n| n.to_string());
            return Err(err(
                line,
                format!(
                    "the study has {} points ({} configurations × {} grid points × {} poses), more than the limit of \
                     {max_points}; raise it with --max-points",
                    size(total),
                    configurations.len(),
                    size(grid),
                    size(poses)
                ),
            ));
        }
        let vary: Vec<Vary> = vary_tables
            .into_iter()
            .map(|(table, values)| Vary {
                parameter: table.parameter.get_ref().clone(),
                tied: table.tied.iter().map(|t| t.get_ref().clone()).collect(),
                values: values.map_or_else(|l| l.clone(), |r| r.values().collect()),
            })
            .collect();
        let mut protocols = Vec::new();
        for (label, [a1, a2, a3]) in ranges {
            let mut poses = Vec::with_capacity(a1.count * a2.count * a3.count);
            for t1 in a1.values() {
                for t2 in a2.values() {
                    for t3 in a3.values() {
                        poses.push([t1, t2, t3]);
                    }
                }
            }
            protocols.push(Protocol { label, poses });
        }
        if let Some(sc) = &scenario {
            protocols.push(Protocol { label: String::new(), poses: vec![sc.initial_pose.map(f64::to_degrees)] });
        }
        let name = raw.name.get_ref().clone();
        if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') || name.contains(char::is_control) {
            return Err(at(raw.name.span(), format!("name `{name}`: must be a plain file name")));
        }
        let study = Study {
            name,
            description: raw.description,
            file: file.into(),
            kind,
            configurations,
            load,
            parameters,
            vary,
            protocols,
            scenario,
            sha256: crate::io::sha256_hex(text.as_bytes()),
        };
        // Every point's values must be admissible before anything runs; a fault names
        // the line of the table or key that sets the parameter at fault.
        study.check(&[]).map_err(|m| {
            let named = |n: &str| m.contains(&format!("parameter `{n}` =")) || m.contains(&format!("{n} = "));
            let line = raw
                .vary
                .iter()
                .find(|v| {
                    let v = v.get_ref();
                    named(v.parameter.get_ref()) || v.tied.iter().any(|t| named(t.get_ref()))
                })
                .map(|v| line_of(text, v.span().start))
                .or_else(|| raw.parameters.keys().find(|k| named(k.get_ref())).map(|k| line_of(text, k.span().start)))
                .unwrap_or(1);
            err(line, m)
        })?;
        Ok(study)
    }

    /// Whether every point of the study is admissible with the command line's
    /// `overrides`: a static study's values (each varied value, with the others at
    /// their first), a scenario study's model at every grid point of every
    /// configuration. `Err` says why not.
    pub fn check(&self, overrides: &[(String, f64)]) -> Result<(), String> {
        for c in 0..self.configurations.len() {
            match self.kind {
                StudyKind::Static => {
                    statics::StaticModel::new(self, c, overrides)?;
                }
                StudyKind::Scenario => {
                    let first = c * self.grid_count() * self.pose_count();
                    for p in self.points(first..first + self.grid_count() * self.pose_count()) {
                        self.scenario_model(&p, overrides).map_err(|m| {
                            let values: Vec<String> = self
                                .vary
                                .iter()
                                .enumerate()
                                .map(|(j, v)| {
                                    format!("{} = {}", v.parameter, crate::naming::number(v.values[p.values[j]]))
                                })
                                .collect();
                            if values.is_empty() {
                                m
                            } else {
                                format!("point {} ({}): {m}", p.index, values.join(", "))
                            }
                        })?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Reads and validates a study file ([`Study::parse`]).
    pub fn read(path: &Path) -> Result<Study, StudyError> {
        Study::read_limited(path, DEFAULT_MAX_POINTS)
    }

    /// Reads and validates a study file of at most `max_points` points.
    pub fn read_limited(path: &Path, max_points: usize) -> Result<Study, StudyError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| StudyError {
            file: file.clone(),
            line: 1,
            message: format!("cannot read: {e}"),
        })?;
        Study::parse_limited(text.strip_prefix('\u{feff}').unwrap_or(&text), &file, max_points)
    }

    /// A built-in study by name.
    pub fn built_in(name: &str) -> Option<Study> {
        BUILT_IN.iter().find(|(f, _)| f.trim_end_matches(".toml") == name).map(|(f, text)| {
            Study::parse(text, &format!("studies/{f}")).unwrap_or_else(|e| panic!("built-in study: {e}"))
        })
    }

    /// Names and descriptions of the built-in studies.
    pub fn list() -> Vec<(String, String)> {
        BUILT_IN
            .iter()
            .map(|(f, _)| {
                let s = Study::built_in(f.trim_end_matches(".toml")).expect("listed");
                (s.name, s.description)
            })
            .collect()
    }

    /// The overrides of `point` of a scenario study: the study's `[parameters]`, then
    /// `overrides`, then the point's varied values (and their tied parameters).
    pub fn point_overrides(&self, point: &Point, overrides: &[(String, f64)]) -> Vec<(String, f64)> {
        let mut set: Vec<(String, f64)> = self.parameters.iter().chain(overrides).cloned().collect();
        for (j, v) in self.vary.iter().enumerate() {
            let value = v.values[point.values[j]];
            set.extend(std::iter::once(&v.parameter).chain(&v.tied).map(|n| (n.clone(), value)));
        }
        set
    }

    /// The model of `point` of a scenario study; `Err` says why its values are not
    /// admissible.
    pub fn scenario_model(&self, point: &Point, overrides: &[(String, f64)]) -> Result<crate::sim::CraneModel, String> {
        let scenario = self.scenario.as_ref().expect("a scenario study");
        let configuration = self.configurations[point.configuration].info().name;
        scenario.model_of_point(Some(configuration), &self.point_overrides(point, overrides)).map_err(|e| e.message)
    }

    /// Number of poses over all protocols.
    pub fn pose_count(&self) -> usize {
        self.protocols.iter().map(|p| p.poses.len()).sum()
    }

    /// Number of points of the grid of varied values.
    pub fn grid_count(&self) -> usize {
        self.vary.iter().map(|v| v.values.len()).product()
    }

    /// Number of points.
    pub fn point_count(&self) -> usize {
        self.configurations.len() * self.grid_count() * self.pose_count()
    }

    /// The point of index `i` (< [`Study::point_count`]).
    pub fn point(&self, i: usize) -> Point {
        let poses = self.pose_count();
        let grid = self.grid_count();
        let (mut rest, pose) = (i / poses, i % poses);
        let configuration = rest / grid;
        rest %= grid;
        let mut values = [0; MAX_VARY];
        for (j, v) in self.vary.iter().enumerate().rev() {
            values[j] = rest % v.values.len();
            rest /= v.values.len();
        }
        let (mut protocol, mut p) = (0, pose);
        while p >= self.protocols[protocol].poses.len() {
            p -= self.protocols[protocol].poses.len();
            protocol += 1;
        }
        Point {
            index: i,
            configuration,
            values,
            protocol,
            pose: p,
            degrees: self.protocols[protocol].poses[p],
            series: configuration * grid + i / poses % grid,
        }
    }

    /// The points of the indices `range`, in order: [`Study::point`] of each, found by
    /// stepping from the first (no divisions after it).
    pub fn points(&self, range: std::ops::Range<usize>) -> Points<'_> {
        let next = (range.start < range.end.min(self.point_count())).then(|| self.point(range.start));
        Points { study: self, next, end: range.end.min(self.point_count()) }
    }

    /// The point after `p` in the study's order (`p.index + 1 < point_count`).
    fn step(&self, p: &mut Point) {
        p.index += 1;
        p.pose += 1;
        while p.pose == self.protocols[p.protocol].poses.len() {
            p.pose = 0;
            p.protocol += 1;
            if p.protocol == self.protocols.len() {
                // The next grid point: the last varied parameter changes fastest.
                p.protocol = 0;
                p.series += 1;
                for (j, v) in self.vary.iter().enumerate().rev() {
                    p.values[j] += 1;
                    if p.values[j] < v.values.len() {
                        break;
                    }
                    p.values[j] = 0;
                }
                if p.series.is_multiple_of(self.grid_count()) {
                    p.configuration += 1;
                }
            }
        }
        p.degrees = self.protocols[p.protocol].poses[p.pose];
    }

    /// The range of point indices of shard `k` of `n` (1-based `k`): contiguous, in
    /// order, sizes differing by at most one.
    pub fn shard(&self, k: usize, n: usize) -> std::ops::Range<usize> {
        let total = self.point_count() as u128;
        let at = |k: usize| (k as u128 * total / n.max(1) as u128) as usize;
        at(k - 1)..at(k)
    }
}

/// The points of a range of indices of a study, in order: [`Study::points`].
#[derive(Debug, Clone)]
pub struct Points<'a> {
    study: &'a Study,
    next: Option<Point>,
    end: usize,
}

impl Iterator for Points<'_> {
    type Item = Point;

    fn next(&mut self) -> Option<Point> {
        let p = self.next.take()?;
        if p.index + 1 < self.end {
            let mut n = p.clone();
            self.study.step(&mut n);
            self.next = Some(n);
        }
        Some(p)
    }
}

impl Point {
    /// The pose \[rad\].
    pub fn q(&self) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::from(self.degrees.map(f64::to_radians))
    }
}

/// One point of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Its index in the study's order.
    pub index: usize,
    /// Index of its configuration in [`Study::configurations`].
    pub configuration: usize,
    /// Index of each varied parameter's value (the first `vary.len()`; the rest 0).
    pub values: [usize; MAX_VARY],
    /// Index of its protocol.
    pub protocol: usize,
    /// Index of its pose in its protocol's poses.
    pub pose: usize,
    /// The pose \[deg\].
    pub degrees: [f64; 3],
    /// Its curve: configuration and grid point (one curve per value, as the figures draw).
    pub series: usize,
}
