//! The study file format (TOML, see [`crate::study`]): its tables as they are read,
//! with the spans of their values, and the reader that validates them into a
//! [`Study`] in named steps (kind and configurations, fixed parameters, `[[vary]]`
//! tables, the scenario or the poses, the point count, the points' values), each error
//! at the line of the key or table at fault.

use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use crate::naming::{closest, did_you_mean};
use crate::spec::{crane, Configuration};
use crate::study::ranges::{poses_of, AngleRange};
use crate::study::{Protocol, Study, StudyError, StudyKind, Vary, DEFAULT_MAX_POINTS, MAX_VALUES, MAX_VARY};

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

use crate::naming::line_of;

/// A `[[vary]]` table's values before they are made: a list as written, or a range.
type Values<'t> = Result<AngleRange, &'t Vec<f64>>;

/// Reads one study file's text; errors name `file` and a line of `text`.
struct Reader<'a> {
    text: &'a str,
    file: &'a str,
}

impl<'a> Reader<'a> {
    fn err(&self, line: usize, message: String) -> StudyError {
        StudyError { file: self.file.into(), line, message }
    }

    fn at(&self, span: std::ops::Range<usize>, message: String) -> StudyError {
        self.err(line_of(self.text, span.start), message)
    }

    /// The study's kind and configurations.
    fn kind_and_configurations(&self, raw: &FileStudy) -> Result<(StudyKind, Vec<Configuration>), StudyError> {
        let kind = match raw.kind.get_ref().as_str() {
            "static" => StudyKind::Static,
            "scenario" => StudyKind::Scenario,
            other => {
                return Err(self.at(raw.kind.span(), format!("unknown study kind `{other}`; known: static, scenario")))
            }
        };
        let names = match raw.configuration.get_ref() {
            OneOrMany::One(n) => vec![n.clone()],
            OneOrMany::Many(v) => v.clone(),
        };
        if names.is_empty() {
            return Err(self.at(raw.configuration.span(), "configuration: name at least one".into()));
        }
        let mut configurations = Vec::new();
        for n in &names {
            let c = Configuration::from_name(n).ok_or_else(|| {
                let known: Vec<&str> = crane().info.configurations.iter().map(|c| c.name).collect();
                self.at(raw.configuration.span(), format!("unknown configuration `{n}`; known: {}", known.join(", ")))
            })?;
            configurations.push(c);
        }
        Ok((kind, configurations))
    }

    /// `name` is a spec or drive parameter (`what` names the key in errors); `m0` may
    /// be varied (with and without the load) but is fixed by `load_kg`.
    fn known(&self, name: &Spanned<String>, what: &str) -> Result<(), StudyError> {
        let n = name.get_ref();
        if crane().info.parameter_index(n).is_some() || crate::sim::parameters::drive_parameter_index(n).is_some() {
            if n == "m0" && !what.starts_with("[[vary]] parameter") {
                return Err(self.at(name.span(), format!("{what}: set the load with load_kg, not m0")));
            }
            Ok(())
        } else {
            let suggestions = closest(n, crate::sim::crane::parameter_names());
            Err(self.at(name.span(), format!("{what}: unknown parameter `{n}`{}", did_you_mean(&suggestions))))
        }
    }

    /// The `[parameters]` table, in file order.
    fn fixed_parameters(&self, raw: &FileStudy) -> Result<Vec<(String, f64)>, StudyError> {
        let mut fixed: Vec<(&Spanned<String>, &Spanned<f64>)> = raw.parameters.iter().collect();
        fixed.sort_by_key(|(k, _)| k.span().start);
        let mut parameters = Vec::new();
        for (k, v) in fixed {
            self.known(k, "[parameters]")?;
            if !v.get_ref().is_finite() {
                let message = format!("{} = {}: not a finite number", k.get_ref(), crate::naming::number(*v.get_ref()));
                return Err(self.at(v.span(), message));
            }
            parameters.push((k.get_ref().clone(), *v.get_ref()));
        }
        Ok(parameters)
    }

    /// Each `[[vary]]` table with its values as a list or a range, counted, not made.
    fn vary_tables<'t>(&self, raw: &'t FileStudy) -> Result<Vec<(&'t FileVary, Values<'t>)>, StudyError> {
        if raw.vary.len() > MAX_VARY {
            return Err(self.at(raw.vary[MAX_VARY].span(), format!("[[vary]]: at most {MAX_VARY} tables")));
        }
        let mut tables = Vec::new();
        for v in &raw.vary {
            let table = v.get_ref();
            self.known(&table.parameter, "[[vary]] parameter")?;
            for t in &table.tied {
                self.known(t, "[[vary]] tied")?;
            }
            let values = match (&table.values, &table.from, &table.step, &table.count) {
                (Some(values), None, None, None) => Err(self.value_list(values)?),
                (None, Some(from), Some(step), Some(count)) => Ok(self.value_range(from, step, count)?),
                _ => {
                    let message = "[[vary]] needs either `values` or all of `from`, `step` and `count`";
                    return Err(self.at(v.span(), message.into()));
                }
            };
            tables.push((table, values));
        }
        Ok(tables)
    }

    /// A `[[vary]]` table's `values = [...]`.
    fn value_list<'t>(&self, values: &'t Spanned<Vec<f64>>) -> Result<&'t Vec<f64>, StudyError> {
        let list = values.get_ref();
        if list.is_empty() {
            return Err(self.at(values.span(), "[[vary]] values: the list is empty".into()));
        }
        if list.len() > MAX_VALUES {
            return Err(self.at(values.span(), format!("[[vary]] values: more than {MAX_VALUES}")));
        }
        if let Some(x) = list.iter().find(|x| !x.is_finite()) {
            return Err(self.at(values.span(), format!("[[vary]] values: {x} is not a finite number")));
        }
        Ok(list)
    }

    /// A `[[vary]]` table's `from`, `step` and `count`.
    fn value_range(
        &self,
        from: &Spanned<f64>,
        step: &Spanned<f64>,
        count: &Spanned<i64>,
    ) -> Result<AngleRange, StudyError> {
        let n = *count.get_ref();
        if n < 1 || n as u64 > MAX_VALUES as u64 {
            return Err(self.at(count.span(), format!("[[vary]] count = {n}: must be 1 to {MAX_VALUES}")));
        }
        let (f, s) = (*from.get_ref(), *step.get_ref());
        if !(f.is_finite() && s.is_finite()) || (s == 0.0 && n > 1) {
            let message = format!("[[vary]] step = {}: must be a finite non-zero number", crate::naming::number(s));
            return Err(self.at(step.span(), message));
        }
        if !(f + s * (n - 1) as f64).is_finite() {
            return Err(self.at(step.span(), "[[vary]]: the last value is not a finite number".into()));
        }
        Ok(AngleRange { from: f, step: s, count: n as usize })
    }

    /// A scenario study's scenario (with the study's `load`), or a static study's
    /// `[poses]` tables.
    fn scenario_or_poses<'t>(
        &self,
        raw: &'t FileStudy,
        kind: StudyKind,
        load: f64,
    ) -> Result<(Option<Box<crate::scenario::Scenario>>, Vec<&'t FileProtocol>), StudyError> {
        match (kind, &raw.poses, &raw.scenario) {
            (StudyKind::Static, None, _) => Err(self.err(1, "a static study needs a [poses] table".into())),
            (StudyKind::Static, Some(_), Some(sc)) => {
                Err(self.at(sc.span(), "`scenario` does not apply to kind = \"static\"".into()))
            }
            (StudyKind::Scenario, Some(p), _) => {
                Err(self
                    .at(p.span(), "[poses] does not apply to kind = \"scenario\" (the scenario has its pose)".into()))
            }
            (StudyKind::Scenario, None, None) => {
                Err(self.at(raw.kind.span(), "kind = \"scenario\" needs `scenario` (a built-in name or a file)".into()))
            }
            (StudyKind::Scenario, None, Some(sc)) => {
                let mut found = Box::new(self.scenario(sc)?);
                found.load = load;
                Ok((Some(found), Vec::new()))
            }
            (StudyKind::Static, Some(p), None) => {
                let tables: Vec<&FileProtocol> = match p.get_ref() {
                    FilePoses::One(p) => vec![p],
                    FilePoses::Many(v) => v.iter().collect(),
                };
                if tables.is_empty() {
                    return Err(self.at(p.span(), "[[poses]]: give at least one table".into()));
                }
                Ok((None, tables))
            }
        }
    }

    /// The scenario `sc` names: a built-in one, or a file relative to the study's.
    fn scenario(&self, sc: &Spanned<String>) -> Result<crate::scenario::Scenario, StudyError> {
        use crate::scenario::Scenario;
        let given = sc.get_ref();
        if given.ends_with(".toml") {
            let dir = Path::new(self.file).parent().unwrap_or(Path::new("."));
            Scenario::read(&dir.join(given)).map_err(|e| self.at(sc.span(), format!("scenario `{given}`: {e}")))
        } else {
            Scenario::built_in(given).ok_or_else(|| {
                let known: Vec<String> = Scenario::list().into_iter().map(|(n, _)| n).collect();
                self.at(sc.span(), format!("unknown scenario `{given}`; built in: {}", known.join(", ")))
            })
        }
    }

    /// Each protocol's label and the ranges of its three angles, counted, not made.
    fn pose_ranges(
        &self,
        raw: &FileStudy,
        tables: &[&FileProtocol],
    ) -> Result<Vec<(String, [AngleRange; 3])>, StudyError> {
        let mut ranges = Vec::new();
        for (i, p) in tables.iter().enumerate() {
            let label = p.label.clone().unwrap_or_default();
            if tables.len() > 1 && label.is_empty() {
                return Err(self.at(
                    raw.poses.as_ref().expect("static").span(),
                    format!("[[poses]] table {}: several tables need a `label` each", i + 1),
                ));
            }
            let angles = [
                self.angles(&p.theta1_deg, "theta1_deg")?,
                self.angles(&p.theta2_deg, "theta2_deg")?,
                self.angles(&p.theta3_deg, "theta3_deg")?,
            ];
            ranges.push((label, angles));
        }
        Ok(ranges)
    }

    /// One angle of `[poses]`: a number or `{ from, to, step }` [deg].
    fn angles(&self, a: &Spanned<toml::Value>, key: &str) -> Result<AngleRange, StudyError> {
        let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
        let shown = crate::naming::number;
        let toml::Value::Table(t) = a.get_ref() else {
            return match number(a.get_ref()) {
                Some(x) if x.is_finite() => Ok(AngleRange { from: x, step: 0.0, count: 1 }),
                _ => Err(self.at(a.span(), format!("{key}: a finite angle in degrees or {{ from, to, step }}"))),
            };
        };
        if let Some(k) = t.keys().find(|k| !["from", "to", "step"].contains(&k.as_str())) {
            return Err(self.at(a.span(), format!("{key}: unknown key `{k}`; a range has from, to, step")));
        }
        let get = |k: &str| {
            t.get(k).and_then(number).ok_or_else(|| self.at(a.span(), format!("{key}: the range needs a number `{k}`")))
        };
        let (f, to, s) = (get("from")?, get("to")?, get("step")?);
        if !(f.is_finite() && to.is_finite() && s.is_finite()) {
            return Err(self.at(a.span(), format!("{key}: from, to and step must be finite")));
        }
        if to == f {
            return Ok(AngleRange { from: f, step: 0.0, count: 1 });
        }
        if s == 0.0 || (to - f).signum() != s.signum() {
            let message = format!(
                "{key}: step {} does not lead from {} to {} (it must be non-zero, of the sign of to − from)",
                shown(s),
                shown(f),
                shown(to)
            );
            return Err(self.at(a.span(), message));
        }
        let n = ((to - f) / s + 1e-9).floor() + 1.0;
        if n.is_nan() || n > MAX_VALUES as f64 {
            return Err(self.at(a.span(), format!("{key}: {} angles, more than {MAX_VALUES}", shown(n))));
        }
        Ok(AngleRange { from: f, step: s, count: n as usize })
    }

    /// The study's point count from the tables' sizes, with checked arithmetic, within
    /// `max_points` (an error at the first `[[vary]]` or `[poses]` line otherwise).
    fn check_point_count(
        &self,
        raw: &FileStudy,
        configurations: usize,
        vary: &[(&FileVary, Values)],
        poses: Option<usize>,
        max_points: usize,
    ) -> Result<(), StudyError> {
        let grid =
            vary.iter().try_fold(1usize, |a, (_, v)| a.checked_mul(v.as_ref().map_or_else(|l| l.len(), |r| r.count)));
        let total = grid.zip(poses).and_then(|(g, p)| g.checked_mul(p)?.checked_mul(configurations));
        if total.is_some_and(|t| t <= max_points) {
            return Ok(());
        }
        let line = raw
            .vary
            .first()
            .map(|v| line_of(self.text, v.span().start))
            .or_else(|| raw.poses.as_ref().map(|p| line_of(self.text, p.span().start)))
            .unwrap_or(1);
        let size = |n: Option<usize>| n.map_or("more than 2^64".to_string(), |n| n.to_string());
        Err(self.err(
            line,
            format!(
                "the study has {} points ({configurations} configurations × {} grid points × {} poses), more than the \
                 limit of {max_points}; raise it with --max-points",
                size(total),
                size(grid),
                size(poses)
            ),
        ))
    }

    /// The line of the `[[vary]]` table or `[parameters]` key that sets the parameter
    /// the message `m` names (1 if none).
    fn line_named(&self, raw: &FileStudy, m: &str) -> usize {
        let named = |n: &str| m.contains(&format!("parameter `{n}` =")) || m.contains(&format!("{n} = "));
        raw.vary
            .iter()
            .find(|v| {
                let v = v.get_ref();
                named(v.parameter.get_ref()) || v.tied.iter().any(|t| named(t.get_ref()))
            })
            .map(|v| line_of(self.text, v.span().start))
            .or_else(|| raw.parameters.keys().find(|k| named(k.get_ref())).map(|k| line_of(self.text, k.span().start)))
            .unwrap_or(1)
    }

    /// The whole study, its points checked.
    fn study(&self, max_points: usize) -> Result<Study, StudyError> {
        let raw: FileStudy = toml::from_str(self.text).map_err(|e| {
            let line = e.span().map_or(1, |s| line_of(self.text, s.start));
            self.err(line, e.message().to_string())
        })?;
        let (kind, configurations) = self.kind_and_configurations(&raw)?;
        let load = *raw.load_kg.get_ref();
        if !(load.is_finite() && load >= 0.0) {
            let message = format!("load_kg = {}: must be a finite mass ≥ 0", crate::naming::number(load));
            return Err(self.at(raw.load_kg.span(), message));
        }
        let parameters = self.fixed_parameters(&raw)?;
        let vary_tables = self.vary_tables(&raw)?;
        let (scenario, tables) = self.scenario_or_poses(&raw, kind, load)?;
        let ranges = self.pose_ranges(&raw, &tables)?;
        let poses = match &scenario {
            Some(_) => Some(1),
            None => ranges.iter().try_fold(0usize, |a, (_, r)| {
                a.checked_add(r[0].count.checked_mul(r[1].count)?.checked_mul(r[2].count)?)
            }),
        };
        self.check_point_count(&raw, configurations.len(), &vary_tables, poses, max_points)?;
        let vary = vary_tables
            .into_iter()
            .map(|(table, values)| Vary {
                parameter: table.parameter.get_ref().clone(),
                tied: table.tied.iter().map(|t| t.get_ref().clone()).collect(),
                values: values.map_or_else(|l| l.clone(), |r| r.values().collect()),
            })
            .collect();
        let mut protocols: Vec<Protocol> =
            ranges.into_iter().map(|(label, angles)| Protocol { label, poses: poses_of(&angles) }).collect();
        if let Some(sc) = &scenario {
            protocols.push(Protocol { label: String::new(), poses: vec![sc.initial_pose.map(f64::to_degrees)] });
        }
        let name = raw.name.get_ref().clone();
        if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') || name.contains(char::is_control) {
            return Err(self.at(raw.name.span(), format!("name `{name}`: must be a plain file name")));
        }
        let study = Study {
            name,
            description: raw.description.clone(),
            file: self.file.into(),
            kind,
            configurations,
            load,
            parameters,
            vary,
            protocols,
            scenario,
            sha256: crate::io::sha256_hex(self.text.as_bytes()),
        };
        // Every point's values must be admissible before anything runs.
        study.check(&[]).map_err(|m| self.err(self.line_named(&raw, &m), m))?;
        Ok(study)
    }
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
        Reader { text, file }.study(max_points)
    }
}
