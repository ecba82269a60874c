//! A study's figure ([`crate::io::figure`]), laid out like chapter 5's: for each protocol
//! whose poses sweep one joint, the holding force of that protocol's actuator against
//! the angle (figs. 5.2a-5.13a, 5.28), its length and its required elongation (above the
//! curve's shortest length) against the angle (figs. 5.2b-5.13b), one curve per
//! configuration and varied value (`b = 0.1 m`), light to dark, points outside the
//! strokes crossed and listed, a curve that dominates the others split off; for a grid
//! of poses, per curve, the tip's region in the arm's plane filled by which limit each
//! pose meets (1:1) and the tilting moment on the slewing ring as a colour map over the
//! grid; for a scenario study, its travel time and peak lower motor current against the
//! first varied parameter, a curve per value of the others, every point marked.

use crate::io::figure::{split_dominated, Content, Figure, Panel, Rgb, Series, Style};
use crate::study::statics::StaticPoint;
use crate::study::{Study, StudyKind};

/// The colour of shade `s` in [0, 1]: light blue to dark blue, as the thesis draws the
/// smallest value lightest.
fn shade_colour(s: f64) -> Rgb {
    let (a, b) = ([158.0, 202.0, 225.0], [8.0, 48.0, 107.0]);
    let c = |i: usize| (a[i] + (b[i] - a[i]) * s.clamp(0.0, 1.0)).round() as u8;
    (c(0), c(1), c(2))
}

/// The colour of the points outside the strokes.
const OUTSIDE: Rgb = (230, 85, 13);

/// `NAME = VALUE UNIT` of a varied parameter (the unit left out where it is 1).
fn assignment(name: &str, value: f64) -> String {
    crate::io::manifest::assignment(name, value, crate::sim::parameters::parameter_unit(name).unwrap_or(""))
}

/// A parameter's axis label: `NAME [UNIT]`.
fn parameter_axis(name: &str) -> String {
    format!("{name} [{}]", crate::sim::parameters::parameter_unit(name).unwrap_or("1"))
}

/// The legend of curve `series`: its configuration and varied values, with units
/// (`long, b = 0.1 m`).
pub(crate) fn series_legend(study: &Study, series: usize) -> String {
    let (configuration, values) = crate::study::sweep::series_parts(study, series);
    let parts: Vec<String> =
        configuration.map(str::to_string).into_iter().chain(values.iter().map(|(n, v)| assignment(n, *v))).collect();
    if parts.is_empty() {
        study.name.clone()
    } else {
        parts.join(", ")
    }
}

/// The index (1 or 2) of the one joint a protocol's poses sweep, if only one does.
fn swept_joint(poses: &[[f64; 3]]) -> Option<usize> {
    let varies = |j: usize| poses.iter().any(|p| p[j] != poses[0][j]);
    match (varies(0), varies(1), varies(2)) {
        (false, true, false) => Some(1),
        (false, false, true) => Some(2),
        _ => None,
    }
}

/// Runs of consecutive angles as text: `5-12, 80 deg`.
fn ranges(angles: &[f64]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut start = 0;
    for i in 1..=angles.len() {
        let gap = i == angles.len() || angles[i] - angles[i - 1] > 1.5 * step(angles);
        if gap {
            let (a, b) = (angles[start], angles[i - 1]);
            let n = crate::naming::number;
            parts.push(if a == b { n(a) } else { format!("{}-{}", n(a), n(b)) });
            start = i;
        }
    }
    format!("{} deg", parts.join(", "))
}

/// The smallest spacing of sorted `angles` (1 if there is none).
fn step(angles: &[f64]) -> f64 {
    angles.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).fold(f64::INFINITY, f64::min).clamp(1e-9, 1e9)
}

/// The panels of a static study from its points' statics (`None`: failed), in order.
fn static_panels(study: &Study, points: &[Option<StaticPoint>]) -> Vec<Panel> {
    let series = study.configurations.len() * study.grid_count();
    let mut panels = Vec::new();
    for (pi, protocol) in study.protocols.iter().enumerate() {
        let title = |what: &str| {
            if protocol.label.is_empty() {
                what.to_string()
            } else {
                format!("{what} ({} protocol)", protocol.label)
            }
        };
        let in_protocol = |s: usize| {
            points.iter().enumerate().filter(move |(i, _)| {
                let p = study.point(*i);
                p.series == s && p.protocol == pi
            })
        };
        let Some(joint) = swept_joint(&protocol.poses) else {
            if protocol.poses.len() > 1 {
                for s in 0..series {
                    let grid: Vec<_> = in_protocol(s).map(|(i, p)| (study.point(i).degrees, p.as_ref())).collect();
                    let legend = series_legend(study, s);
                    panels.extend(grid_panels(&grid, &title, &legend));
                }
            }
            continue;
        };
        panels.extend(swept_panels(study, points, pi, joint, &title));
    }
    panels
}

/// The panels of protocol `pi`, which sweeps `joint`: its actuator's force, length and
/// elongation against the angle, a curve per configuration and varied value, points
/// outside the strokes crossed and those not evaluable drawn at 0, both listed.
fn swept_panels(
    study: &Study,
    points: &[Option<StaticPoint>],
    pi: usize,
    joint: usize,
    title: &dyn Fn(&str) -> String,
) -> Vec<Panel> {
    let series = study.configurations.len() * study.grid_count();
    let shade = |s: usize| if series > 1 { s as f64 / (series - 1) as f64 } else { 1.0 };
    let protocol = &study.protocols[pi];
    let in_protocol = |s: usize| {
        points.iter().enumerate().filter(move |(i, _)| {
            let p = study.point(*i);
            p.series == s && p.protocol == pi
        })
    };
    let mut panels = Vec::new();
    let actuator = if joint == 1 { 0 } else { 1 };
    let name = ["lower", "upper"][actuator];
    let (mut forces, mut lengths, mut elongations) = (Vec::new(), Vec::new(), Vec::new());
    let (mut outside, mut unevaluable, mut notes) = (Vec::new(), Vec::new(), Vec::new());
    let few = protocol.poses.len() <= 25;
    let style = if few { Style::LineAndMarkers } else { Style::Line };
    for s in 0..series {
        let (mut f, mut l) = (Vec::new(), Vec::new());
        let (mut out_angles, mut failed, mut limits) = (Vec::new(), Vec::new(), Vec::new());
        for (i, p) in in_protocol(s) {
            let angle = study.point(i).degrees[joint];
            match p {
                Some(p) => {
                    f.push((angle, p.forces[actuator]));
                    l.push((angle, p.lengths[actuator] * 1e3));
                    if !p.within_strokes {
                        outside.push((angle, p.forces[actuator]));
                        out_angles.push(angle);
                        let why = CLASSES[class(Some(p))].0;
                        if !limits.contains(&why) {
                            limits.push(why);
                        }
                    }
                }
                None => {
                    failed.push(angle);
                    unevaluable.push((angle, 0.0));
                }
            }
        }
        // The elongation the curve needs: its length above the curve's shortest (the
        // retracted length such an actuator would have).
        let shortest = l.iter().map(|(_, v)| *v).fold(f64::INFINITY, f64::min);
        let e = l.iter().map(|&(a, v)| (a, v - shortest)).collect();
        let legend = series_legend(study, s);
        if !out_angles.is_empty() {
            let (at, why) = (ranges(&out_angles), limits.join(", "));
            notes.push(format!("{legend}: outside the strokes at theta{} = {at} ({why})", joint + 1));
        }
        if !failed.is_empty() {
            notes.push(format!("{legend}: not evaluable at theta{} = {}", joint + 1, ranges(&failed)));
        }
        let c = shade_colour(shade(s));
        forces.push(Series::new(legend.clone(), f, style, c));
        lengths.push(Series::new(legend.clone(), l, style, c));
        elongations.push(Series::new(legend, e, style, c));
    }
    let angle = format!("theta{} [deg]", joint + 1);
    let mut force = Panel::curves(
        title(&format!("(a) {name} actuator force holding the crane")),
        &angle,
        "force per actuator [N]",
        forces,
    );
    if let Content::Curves { series, .. } = &mut force.content {
        if !outside.is_empty() {
            // Drawn first, under the curves.
            series.insert(0, Series::new("outside the strokes", outside, Style::Crosses, OUTSIDE));
        }
        if !unevaluable.is_empty() {
            series.push(Series::new("not evaluable (drawn at 0 N)", unevaluable, Style::Markers, (120, 120, 120)));
        }
    }
    force.notes = cap(notes);
    panels.extend(split_dominated(force));
    let length = Panel::curves(title(&format!("(b) {name} actuator length")), &angle, "length [mm]", lengths);
    panels.extend(split_dominated(length));
    let elongation = Panel::curves(
        title(&format!("(b) {name} actuator elongation from the curve's shortest length")),
        &angle,
        "elongation [mm]",
        elongations,
    );
    panels.extend(split_dominated(elongation));
    panels
}

/// At most six notes, the rest counted.
fn cap(mut notes: Vec<String>) -> Vec<String> {
    if notes.len() > 6 {
        let more = notes.len() - 5;
        notes.truncate(5);
        notes.push(format!("... and {more} more curves with points outside the strokes or not evaluable"));
    }
    notes
}

/// The limit classes of a pose, in legend order.
const CLASSES: [(&str, Rgb); 6] = [
    ("within the strokes", (49, 130, 189)),
    ("lower actuator < A1Min", (253, 174, 107)),
    ("lower actuator > A1Max", (230, 85, 13)),
    ("upper actuator < A2Min", (161, 217, 155)),
    ("upper actuator > A2Max", (49, 163, 84)),
    ("not evaluable", (189, 189, 189)),
];

/// The class of a pose's statics in [`CLASSES`].
fn class(p: Option<&StaticPoint>) -> usize {
    match p {
        None => 5,
        Some(p) => match crate::study::statics::outside_stroke(p.lengths, p.strokes) {
            None => 0,
            Some((j, upper)) => 1 + 2 * j + usize::from(upper),
        },
    }
}

/// The panels of one curve's grid of poses (θ2 × θ3 at fixed θ1): its workspace, each
/// cell of the grid filled by its first corner's class in the tip's (reach, height),
/// and its tilting moment over the grid.
fn grid_panels(grid: &[([f64; 3], Option<&StaticPoint>)], title: &dyn Fn(&str) -> String, legend: &str) -> Vec<Panel> {
    let mut t2: Vec<f64> = grid.iter().map(|(d, _)| d[1]).collect();
    let mut t3: Vec<f64> = grid.iter().map(|(d, _)| d[2]).collect();
    for v in [&mut t2, &mut t3] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    let index = |v: &[f64], x: f64| v.binary_search_by(|a| a.total_cmp(&x)).ok();
    let mut at = vec![vec![None; t2.len()]; t3.len()];
    for (d, p) in grid {
        if let (Some(i), Some(j)) = (index(&t2, d[1]), index(&t3, d[2])) {
            at[j][i] = Some(*p);
        }
    }
    // Each row of cells as strips of one class: the strip's lower edge left to right,
    // its upper edge back (the SVG stays small).
    let tip = |j: usize, i: usize| at[j][i].flatten().map(|p| (p.reach, p.tip[2]));
    let mut cells = Vec::new();
    #[allow(clippy::needless_range_loop)] // rows j and j + 1 together
    for j in 0..t3.len().saturating_sub(1) {
        let cell = |i: usize| {
            let whole = [(j, i), (j, i + 1), (j + 1, i), (j + 1, i + 1)].iter().all(|&(a, b)| tip(a, b).is_some());
            whole.then(|| class(at[j][i].flatten()))
        };
        let mut i = 0;
        while i + 1 < t2.len() {
            let Some(k) = cell(i) else {
                i += 1;
                continue;
            };
            let mut end = i + 1;
            while end + 1 < t2.len() && cell(end) == Some(k) {
                end += 1;
            }
            let lower = (i..=end).filter_map(|c| tip(j, c));
            let upper = (i..=end).rev().filter_map(|c| tip(j + 1, c));
            cells.push((k, lower.chain(upper).collect::<Vec<_>>()));
            i = end;
        }
    }
    let used: Vec<usize> = (0..CLASSES.len()).filter(|k| cells.iter().any(|c| c.0 == *k)).collect();
    let classes = used.iter().map(|&k| (CLASSES[k].0.to_string(), CLASSES[k].1)).collect();
    let cells = cells.into_iter().map(|(k, c)| (used.iter().position(|u| *u == k).unwrap_or(0), c)).collect();
    let mut workspace = Panel::curves(
        title(&format!("tip region in the arm's plane by the limit each pose meets, {legend}")),
        "reach [m]",
        "tip z [m]",
        Vec::new(),
    );
    workspace.content = Content::Regions { classes, cells };
    workspace.equal_aspect = true;
    let failed = grid.iter().filter(|(_, p)| p.is_none()).count();
    if failed > 0 {
        workspace.notes.push(format!("{failed} poses not evaluable (grey)"));
    }
    let values = at
        .iter()
        .map(|row| row.iter().map(|p| p.flatten().map_or(f64::NAN, |p| p.tilting_moment * 1e-3)).collect())
        .collect();
    let mut moment = Panel::curves(
        title(&format!("tilting moment on the slewing ring over the pose grid, {legend}")),
        "theta2 [deg]",
        "theta3 [deg]",
        Vec::new(),
    );
    moment.content = Content::ColourMap { x: t2, y: t3, values, value_label: "tilting moment [kN m]".into() };
    vec![workspace, moment]
}

/// The panels of a scenario study from its points' figures.
fn scenario_panels(study: &Study, figures: &[Option<crate::io::summary::Figures>]) -> Vec<Panel> {
    let Some(first) = study.vary.first() else { return Vec::new() };
    let others: usize =
        study.vary.iter().skip(1).map(|v| v.values.len()).product::<usize>() * study.configurations.len();
    let shade = |s: usize| if others > 1 { s as f64 / (others - 1) as f64 } else { 1.0 };
    let (mut travel, mut current, mut notes) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..others {
        let (mut t, mut c, mut failed, mut no_travel) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut label = String::new();
        for (i, f) in figures.iter().enumerate() {
            let p = study.point(i);
            // The curve: every varied index but the first's, and the configuration.
            let rest: usize = p
                .values
                .iter()
                .skip(1)
                .zip(study.vary.iter().skip(1))
                .fold(p.configuration, |acc, (v, vary)| acc * vary.values.len() + v);
            if rest != k {
                continue;
            }
            if label.is_empty() {
                let mut parts: Vec<String> = Vec::new();
                if study.configurations.len() > 1 {
                    parts.push(study.configurations[p.configuration].info().name.to_string());
                }
                for (j, v) in study.vary.iter().enumerate().skip(1) {
                    parts.push(assignment(&v.parameter, v.values[p.values[j]]));
                }
                label = if parts.is_empty() { study.name.clone() } else { parts.join(", ") };
            }
            let x = first.values[p.values[0]];
            match f {
                Some(f) => {
                    match f.travel {
                        Some(tt) => t.push((x, tt)),
                        None => no_travel.push(assignment(&first.parameter, x)),
                    }
                    c.push((x, f.peak_currents[0]));
                }
                None => failed.push(assignment(&first.parameter, x)),
            }
        }
        if !failed.is_empty() {
            notes.push(format!("{label}: failed at {}", failed.join(", ")));
        }
        if !no_travel.is_empty() && study.scenario.as_ref().is_some_and(|s| s.stop_at.is_some()) {
            notes.push(format!("{label}: no travel time (the stop switch not reached) at {}", no_travel.join(", ")));
        }
        let colour = shade_colour(shade(k));
        travel.push(Series::new(label.clone(), t, Style::LineAndMarkers, colour));
        current.push(Series::new(label, c, Style::LineAndMarkers, colour));
    }
    let x = parameter_axis(&first.parameter);
    let mut travel = Panel::curves("travel time to the stop switch", &x, "travel time [s]", travel);
    travel.notes = cap(notes);
    let current = Panel::curves("peak lower motor current", &x, "current [A]", current);
    split_dominated(travel).into_iter().chain(split_dominated(current)).collect()
}

/// The figure of `study` from its points' statics or figures (`None` if the study has
/// nothing to draw: a single pose); `overrides` (what the command line changed, empty
/// for nothing) is a line of its title block.
pub fn figure(
    study: &Study,
    statics: &[Option<StaticPoint>],
    figures: &[Option<crate::io::summary::Figures>],
    overrides: &str,
) -> Option<Figure> {
    let panels = match study.kind {
        StudyKind::Static => static_panels(study, statics),
        StudyKind::Scenario => scenario_panels(study, figures),
    };
    if panels.is_empty() {
        return None;
    }
    let mut subtitle = vec![format!("knuckle sweep {}", study.name)];
    if !overrides.is_empty() {
        subtitle.push(format!("overrides: {overrides}"));
    }
    Some(Figure { title: study.description.clone(), subtitle, panels })
}
