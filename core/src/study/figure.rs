//! A study's SVG figure, laid out like chapter 5's: for each protocol whose poses sweep
//! one joint, the holding force of that protocol's actuator against the angle (figs.
//! 5.2a-5.13a, 5.28) and its length and required elongation (above the curve's shortest
//! length) against the angle (figs. 5.2b-5.13b),
//! one curve per configuration and varied value, light to dark, labelled; for a grid of
//! poses, the tip's positions in the arm plane inside and outside the strokes; for a
//! scenario study, its travel time and peak lower motor current against the first varied
//! parameter, a curve per value of the others.

use std::fmt::Write as _;

use crate::io::svg::{begin_document, escape, legend_entry, panel_frame};
use crate::study::statics::StaticPoint;
use crate::study::sweep::series_label;
use crate::study::{Study, StudyKind};

const WIDTH: f64 = 900.0;
const HEIGHT: f64 = 260.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 190.0;
const TOP: f64 = 40.0;
const GAP: f64 = 60.0;

/// One curve: its label, its points (x, y), and whether it is dashed.
struct Curve {
    label: String,
    points: Vec<(f64, f64)>,
    dashed: bool,
    shade: f64,
}

/// One panel: title, axis labels, curves (or dots).
struct Panel {
    title: String,
    x_label: String,
    y_label: String,
    curves: Vec<Curve>,
    dots: bool,
}

/// The colour of shade `s` in [0, 1]: light blue to dark blue, as the thesis draws the
/// smallest value lightest; grey for a negative shade (points outside the strokes).
fn colour(s: f64) -> String {
    if s < 0.0 {
        return "#cccccc".into();
    }
    let (a, b) = ([158.0, 202.0, 225.0], [8.0, 48.0, 107.0]);
    let c: Vec<u8> = (0..3).map(|i| (a[i] + (b[i] - a[i]) * s.clamp(0.0, 1.0)).round() as u8).collect();
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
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

/// The panels of a static study from its points' statics (`None`: failed), in order.
fn static_panels(study: &Study, points: &[Option<StaticPoint>]) -> Vec<Panel> {
    let series = study.configurations.len() * study.grid_count();
    let shade = |s: usize| if series > 1 { s as f64 / (series - 1) as f64 } else { 1.0 };
    let mut panels = Vec::new();
    for (pi, protocol) in study.protocols.iter().enumerate() {
        let title = |what: &str| {
            if protocol.label.is_empty() {
                what.to_string()
            } else {
                format!("{what} ({} protocol)", protocol.label)
            }
        };
        let Some(joint) = swept_joint(&protocol.poses) else {
            if protocol.poses.len() > 1 {
                // A grid of poses: the tip in the arm plane, inside and outside the strokes.
                let mut curves = Vec::new();
                for s in 0..series {
                    let (mut inside, mut outside) = (Vec::new(), Vec::new());
                    for (i, p) in points.iter().enumerate() {
                        let point = study.point(i);
                        if let (Some(p), true) = (p, point.series == s && point.protocol == pi) {
                            let at = (p.reach, p.tip[2]);
                            if p.within_strokes {
                                inside.push(at)
                            } else {
                                outside.push(at)
                            }
                        }
                    }
                    let name = series_label(study, s);
                    curves.push(Curve {
                        label: format!("{name}: outside"),
                        points: outside,
                        dashed: false,
                        shade: -1.0,
                    });
                    curves.push(Curve {
                        label: format!("{name}: inside"),
                        points: inside,
                        dashed: false,
                        shade: 0.3 + 0.7 * shade(s),
                    });
                }
                panels.push(Panel {
                    title: title("tip positions, inside and outside the strokes"),
                    x_label: "reach [m]".into(),
                    y_label: "tip height [m]".into(),
                    curves,
                    dots: true,
                });
            }
            continue;
        };
        let actuator = if joint == 1 { 0 } else { 1 };
        let name = ["lower", "upper"][actuator];
        let (mut forces, mut lengths) = (Vec::new(), Vec::new());
        for s in 0..series {
            let mut f = Vec::new();
            let (mut l, mut e) = (Vec::new(), Vec::new());
            for (i, p) in points.iter().enumerate() {
                let point = study.point(i);
                if point.series != s || point.protocol != pi {
                    continue;
                }
                if let Some(p) = p {
                    let angle = point.degrees[joint];
                    f.push((angle, p.forces[actuator]));
                    l.push((angle, p.lengths[actuator] * 1e3));
                }
            }
            // The elongation the curve needs: its length above the curve's shortest (the
            // retracted length such an actuator would have).
            let shortest = l.iter().map(|(_, v)| *v).fold(f64::INFINITY, f64::min);
            e.extend(l.iter().map(|&(a, v)| (a, v - shortest)));
            let label = series_label(study, s);
            forces.push(Curve { label: label.clone(), points: f, dashed: false, shade: shade(s) });
            lengths.push(Curve { label: format!("{label} length"), points: l, dashed: false, shade: shade(s) });
            lengths.push(Curve { label: format!("{label} elongation"), points: e, dashed: true, shade: shade(s) });
        }
        let angle = format!("theta{} [deg]", joint + 1);
        panels.push(Panel {
            title: title(&format!("(a) {name} actuator force holding the crane")),
            x_label: angle.clone(),
            y_label: "force per actuator [N]".into(),
            curves: forces,
            dots: false,
        });
        panels.push(Panel {
            title: title(&format!(
                "(b) {name} actuator length (solid) and elongation from the curve's shortest length (dashed)"
            )),
            x_label: angle,
            y_label: "[mm]".into(),
            curves: lengths,
            dots: false,
        });
    }
    panels
}

/// The panels of a scenario study from its points' figures.
fn scenario_panels(study: &Study, figures: &[Option<crate::io::summary::Figures>]) -> Vec<Panel> {
    let Some(first) = study.vary.first() else { return Vec::new() };
    let others: usize =
        study.vary.iter().skip(1).map(|v| v.values.len()).product::<usize>() * study.configurations.len();
    let shade = |s: usize| if others > 1 { s as f64 / (others - 1) as f64 } else { 1.0 };
    let (mut travel, mut current) = (Vec::new(), Vec::new());
    for k in 0..others {
        let (mut t, mut c) = (Vec::new(), Vec::new());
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
                    parts.push(format!("{}={}", v.parameter, v.values[p.values[j]]));
                }
                label = if parts.is_empty() { study.name.clone() } else { parts.join(" ") };
            }
            let x = first.values[p.values[0]];
            if let Some(f) = f {
                if let Some(tt) = f.travel {
                    t.push((x, tt));
                }
                c.push((x, f.peak_currents[0]));
            }
        }
        travel.push(Curve { label: label.clone(), points: t, dashed: false, shade: shade(k) });
        current.push(Curve { label, points: c, dashed: false, shade: shade(k) });
    }
    vec![
        Panel {
            title: "travel time to the stop switch".into(),
            x_label: first.parameter.clone(),
            y_label: "[s]".into(),
            curves: travel,
            dots: false,
        },
        Panel {
            title: "peak lower motor current".into(),
            x_label: first.parameter.clone(),
            y_label: "[A]".into(),
            curves: current,
            dots: false,
        },
    ]
}

/// The SVG figure of `study` from its points' statics or figures (`None` if the study
/// has nothing to draw: a single pose); `overrides` (what the command line changed,
/// empty for nothing) is the title block's second line.
pub fn figure(
    study: &Study,
    statics: &[Option<StaticPoint>],
    figures: &[Option<crate::io::summary::Figures>],
    overrides: &str,
) -> Option<String> {
    let panels = match study.kind {
        StudyKind::Static => static_panels(study, statics),
        StudyKind::Scenario => scenario_panels(study, figures),
    };
    if panels.is_empty() {
        return None;
    }
    let height = TOP + panels.len() as f64 * (HEIGHT + GAP);
    let plot_width = WIDTH - LEFT - RIGHT;
    let mut out = begin_document([WIDTH, height], LEFT, (&study.name, &study.description), overrides);
    for (k, panel) in panels.iter().enumerate() {
        let y0 = TOP + k as f64 * (HEIGHT + GAP) + 15.0;
        let all = panel.curves.iter().flat_map(|c| c.points.iter()).filter(|(x, y)| x.is_finite() && y.is_finite());
        let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for &(x, y) in all {
            (x_lo, x_hi, y_lo, y_hi) = (x_lo.min(x), x_hi.max(x), y_lo.min(y), y_hi.max(y));
        }
        if !x_lo.is_finite() {
            (x_lo, x_hi, y_lo, y_hi) = (0.0, 1.0, 0.0, 1.0);
        }
        let widen = |lo: f64, hi: f64| if hi - lo < 1e-12 * (1.0 + hi.abs()) { (lo - 0.5, hi + 0.5) } else { (lo, hi) };
        let ((x_lo, x_hi), (y_lo, y_hi)) = (widen(x_lo, x_hi), widen(y_lo, y_hi));
        let pad = 0.05 * (y_hi - y_lo);
        let (y_lo, y_hi) = (y_lo - pad, y_hi + pad);
        let x = |v: f64| LEFT + (v - x_lo) / (x_hi - x_lo) * plot_width;
        let y = |v: f64| y0 + HEIGHT - (v - y_lo) / (y_hi - y_lo) * HEIGHT;
        panel_frame(&mut out, &panel.title, [LEFT, y0, plot_width, HEIGHT], [x_lo, x_hi], [y_lo, y_hi]);
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text><text x="{:.1}" y="{:.1}" text-anchor="middle" transform="rotate(-90 {:.1} {:.1})">{}</text>"#,
            LEFT + plot_width / 2.0,
            y0 + HEIGHT + 30.0,
            escape(&panel.x_label),
            LEFT - 55.0,
            y0 + HEIGHT / 2.0,
            LEFT - 55.0,
            y0 + HEIGHT / 2.0,
            escape(&panel.y_label)
        );
        let mut legend = 0usize;
        for curve in &panel.curves {
            let c = colour(curve.shade);
            if panel.dots {
                for &(px, py) in &curve.points {
                    let _ = writeln!(out, r#"<circle cx="{:.1}" cy="{:.1}" r="1.2" fill="{c}"/>"#, x(px), y(py));
                }
            } else {
                let mut pts = String::new();
                for &(px, py) in curve.points.iter().filter(|(a, b)| a.is_finite() && b.is_finite()) {
                    let _ = write!(pts, "{:.2},{:.2} ", x(px), y(py));
                }
                let dash = if curve.dashed { r#" stroke-dasharray="5,3""# } else { "" };
                let _ = writeln!(
                    out,
                    r#"<polyline fill="none" stroke="{c}" stroke-width="1.4"{dash} points="{}"/>"#,
                    pts.trim_end()
                );
            }
            // The legend: every curve, or the solid ones where both kinds are drawn.
            if curve.dashed || legend >= 16 {
                continue;
            }
            let at = [LEFT + plot_width + 10.0, y0 + 12.0 + 15.0 * legend as f64];
            legend_entry(&mut out, at, &c, 3, curve.label.trim_end_matches(" length"));
            legend += 1;
        }
    }
    out.push_str("</svg>\n");
    Some(out)
}
