//! Design studies (thesis chapter 5): a study file names a configuration (or several),
//! the load, fixed parameter overrides, parameters to vary (a grid) and the poses to
//! evaluate. `file.rs` reads and validates the file (its ranges counted and made in
//! `ranges.rs`), [`statics`] computes each point, [`sweep`] runs the points in
//! parallel, in shards, and writes them, [`merge`] joins shards.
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
mod file;
pub mod merge;
pub mod outputs;
mod ranges;
mod rows;
pub mod statics;
pub mod sweep;

use std::path::Path;

use crate::spec::Configuration;

/// The built-in studies: file name and text.
pub const BUILT_IN: &[(&str, &str)] = &[
    ("fig-5.2.toml", include_str!("../../../studies/fig-5.2.toml")),
    ("fig-5.3.toml", include_str!("../../../studies/fig-5.3.toml")),
    ("fig-5.4.toml", include_str!("../../../studies/fig-5.4.toml")),
    ("fig-5.5.toml", include_str!("../../../studies/fig-5.5.toml")),
    ("fig-5.6.toml", include_str!("../../../studies/fig-5.6.toml")),
    ("fig-5.7.toml", include_str!("../../../studies/fig-5.7.toml")),
    ("fig-5.8.toml", include_str!("../../../studies/fig-5.8.toml")),
    ("fig-5.9.toml", include_str!("../../../studies/fig-5.9.toml")),
    ("fig-5.10.toml", include_str!("../../../studies/fig-5.10.toml")),
    ("fig-5.11.toml", include_str!("../../../studies/fig-5.11.toml")),
    ("fig-5.12.toml", include_str!("../../../studies/fig-5.12.toml")),
    ("fig-5.13.toml", include_str!("../../../studies/fig-5.13.toml")),
    ("fig-5.28.toml", include_str!("../../../studies/fig-5.28.toml")),
    ("lift-height.toml", include_str!("../../../studies/lift-height.toml")),
    ("workspace.toml", include_str!("../../../studies/workspace.toml")),
    ("tilting-moment.toml", include_str!("../../../studies/tilting-moment.toml")),
    ("drive-sizing.toml", include_str!("../../../studies/drive-sizing.toml")),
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

/// Most `[[vary]]` tables a study may have.
pub const MAX_VARY: usize = 8;

/// Most values a `[[vary]]` table or an angle range may have.
pub const MAX_VALUES: usize = 1_000_000;

/// Most points a study may have unless `--max-points` raises it: a static study's
/// million points take about 0.3 GB of memory for their CSV and statics and a few
/// seconds; a scenario study's a run each.
pub const DEFAULT_MAX_POINTS: usize = 1_000_000;

impl Study {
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
