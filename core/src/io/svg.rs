//! SVG figures of a run, laid out like the thesis's result figures (figs. 5.39, 5.40,
//! 5.52, 7.x): panels stacked over a shared time axis — tracked position and reference
//! when a position controller runs, joint angles, angular accelerations, actuator
//! forces, motor currents — each with its unit, ticks and a legend. Every curve is a
//! quantity of the output table ([`crate::io::outputs`]), scaled for display. Written
//! atomically.

use std::fmt::Write as _;
use std::path::Path;

use crate::io::atomic::{publish, Pending, WriteError};
use crate::io::outputs::{output, OutputQuantity};
use crate::scenario::run::{Run, Sample};
use crate::scenario::{MotorPlan, Scenario};
use crate::sim::topology::Motor;

/// One curve: legend label, the output quantity and the factor it is shown with.
struct Series {
    label: String,
    quantity: &'static OutputQuantity,
    scale: f64,
}

impl Series {
    fn value(&self, s: &Sample) -> f64 {
        self.quantity.value(s) * self.scale
    }
}

/// One panel: title with unit and its curves.
struct Panel {
    title: String,
    series: Vec<Series>,
}

const WIDTH: f64 = 900.0;
const PANEL_HEIGHT: f64 = 190.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 150.0;
const TOP: f64 = 40.0;
const GAP: f64 = 45.0;
const COLOURS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];

/// The curve of output `name` (a column of the output table), shown times `scale`.
fn series(label: &str, name: &str, scale: f64) -> Series {
    Series { label: label.into(), quantity: output(name), scale }
}

const DEGREES: f64 = 180.0 / std::f64::consts::PI;

/// The panels of a scenario's figure, by output names.
fn panels(scenario: &Scenario) -> Vec<Panel> {
    let mut panels = Vec::new();
    for (motor, plan) in Motor::ALL.iter().zip(&scenario.motors) {
        if let MotorPlan::Track { quantity, .. } = plan {
            let name = quantity.name().replace('_', " ");
            let n = motor.name();
            panels.push(Panel {
                title: format!("{name} and its reference [m] ({n} motor)"),
                series: vec![
                    series(&name, &format!("{}_m", quantity.name()), 1.0),
                    series("reference", &format!("{n}_reference_m"), 1.0),
                ],
            });
            panels.push(Panel {
                title: format!("{name} tracking error [mm]"),
                series: vec![series("error", &format!("{n}_tracking_error_m"), 1e3)],
            });
        }
    }
    if let Some(h) = &scenario.hoist {
        if h.command.position.is_some() {
            panels.push(Panel {
                title: "load z and its reference [m] (winch)".into(),
                series: vec![series("load z", "load_z_m", 1.0), series("reference", "winch_reference_m", 1.0)],
            });
            panels.push(Panel {
                title: "load z tracking error [mm]".into(),
                series: vec![series("error", "winch_tracking_error_m", 1e3)],
            });
        }
        panels.push(Panel {
            title: "load position [m]".into(),
            series: ["x", "y", "z"].iter().map(|a| series(&format!("load {a}"), &format!("load_{a}_m"), 1.0)).collect(),
        });
        panels.push(Panel {
            title: "wire tension at the tip [N], brake torque [N m]".into(),
            series: vec![series("tension", "wire_tension_N", 1.0), series("brake torque", "brake_torque_Nm", 1.0)],
        });
        panels.push(Panel {
            title: "winch motor current [A]".into(),
            series: vec![series("winch", "winch_motor_current_A", 1.0)],
        });
    }
    panels.push(Panel {
        title: "joint angles [deg]".into(),
        series: (1..=3).map(|i| series(&format!("theta{i}"), &format!("theta{i}_rad"), DEGREES)).collect(),
    });
    panels.push(Panel {
        title: "angular accelerations [deg/s^2]".into(),
        series: (1..=3).map(|i| series(&format!("theta{i} ddot"), &format!("theta{i}_ddot_rad_s2"), DEGREES)).collect(),
    });
    panels.push(Panel {
        title: "actuator forces [kN], slew torque [kN m]".into(),
        series: vec![
            series("lower actuator", "lower_actuator_force_N", 1e-3),
            series("upper actuator", "upper_actuator_force_N", 1e-3),
            series("slew torque", "slew_torque_Nm", 1e-3),
        ],
    });
    panels.push(Panel {
        title: "motor currents [A]".into(),
        series: Motor::ALL.iter().map(|m| series(m.name(), &format!("{}_motor_current_A", m.name()), 1.0)).collect(),
    });
    panels
}

/// Tick values covering `[lo, hi]`: about five, at 1, 2 or 5 × 10ⁿ.
pub(crate) fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let raw = (hi - lo) / 5.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * magnitude).find(|s| *s >= raw).unwrap_or(raw);
    let (first, last) = ((lo / step).ceil(), (hi / step).floor());
    // A span too small (or too large) for a step of its own: its ends only.
    if !(step.is_normal() && first.is_finite() && last.is_finite() && (0.0..=20.0).contains(&(last - first))) {
        return if hi > lo { vec![lo, hi] } else { vec![lo] };
    }
    (first as i64..=last as i64).map(|i| i as f64 * step).collect()
}

pub(crate) fn label(v: f64) -> String {
    let text = format!("{v:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.into()
    }
}

/// The SVG document of `run`; `overrides` (what the command line changed, empty for
/// nothing) is the title block's second line.
pub fn svg(scenario: &Scenario, run: &Run, overrides: &str) -> String {
    let panels = panels(scenario);
    let height = TOP + panels.len() as f64 * (PANEL_HEIGHT + GAP) + 10.0;
    let plot_width = WIDTH - LEFT - RIGHT;
    let (t0, t1) = (run.samples.first().map_or(0.0, |s| s.t), run.samples.last().map_or(1.0, |s| s.t));
    let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
    let mut out = begin_document([WIDTH, height], LEFT, (&scenario.name, &scenario.description), overrides);
    for (p, panel) in panels.iter().enumerate() {
        let y0 = TOP + p as f64 * (PANEL_HEIGHT + GAP) + 15.0;
        let values: Vec<Vec<f64>> =
            panel.series.iter().map(|s| run.samples.iter().map(|x| s.value(x)).collect()).collect();
        let finite = values.iter().flatten().copied().filter(|v| v.is_finite());
        let (mut lo, mut hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if !lo.is_finite() {
            (lo, hi) = (-1.0, 1.0);
        }
        if hi - lo < 1e-12 * (1.0 + hi.abs()) {
            (lo, hi) = (lo - 0.5 - 0.05 * lo.abs(), hi + 0.5 + 0.05 * hi.abs());
        }
        let pad = 0.05 * (hi - lo);
        let (lo, hi) = (lo - pad, hi + pad);
        let x = |t: f64| LEFT + (t - t0) / (t1 - t0) * plot_width;
        let y = |v: f64| y0 + PANEL_HEIGHT - (v - lo) / (hi - lo) * PANEL_HEIGHT;
        panel_frame(&mut out, &panel.title, [LEFT, y0, plot_width, PANEL_HEIGHT], [t0, t1], [lo, hi]);
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">time [s]</text>"#,
            LEFT + plot_width / 2.0,
            y0 + PANEL_HEIGHT + 28.0
        );
        for (i, (s, vals)) in panel.series.iter().zip(&values).enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let mut points = String::new();
            for (sample, v) in run.samples.iter().zip(vals) {
                if v.is_finite() {
                    let _ = write!(points, "{:.2},{:.2} ", x(sample.t), y(*v));
                }
            }
            let _ = writeln!(
                out,
                r#"<polyline fill="none" stroke="{colour}" stroke-width="1.3" points="{}"/>"#,
                points.trim_end()
            );
            let at = [LEFT + plot_width + 10.0, y0 + 15.0 + 16.0 * i as f64];
            legend_entry(&mut out, at, colour, 2, &s.label);
        }
    }
    out.push_str("</svg>\n");
    out
}

/// The start of an SVG document of `[width, height]` on white, with the title
/// "`name`: `description`" at `left` and, when the command line changed anything, the
/// line "overrides: `overrides`" below it (the one heading of every figure, the runs'
/// and the design studies').
pub(crate) fn begin_document(
    [width, height]: [f64; 2],
    left: f64,
    (name, description): (&str, &str),
    overrides: &str,
) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(out, r#"<text x="{left}" y="20" font-size="14">{}: {}</text>"#, escape(name), escape(description));
    if !overrides.is_empty() {
        let _ = writeln!(out, r#"<text x="{left}" y="36">overrides: {}</text>"#, escape(overrides));
    }
    out
}

/// A legend entry into `out`: a short line of `colour`, `stroke_width` wide, with its
/// baseline at `[x, y]`, and `label` after it.
pub(crate) fn legend_entry(out: &mut String, [x, y]: [f64; 2], colour: &str, stroke_width: u32, label: &str) {
    let _ = writeln!(
        out,
        r#"<line x1="{x:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="{stroke_width}"/><text x="{:.1}" y="{y:.1}">{}</text>"#,
        y - 4.0,
        x + 18.0,
        y - 4.0,
        x + 22.0,
        escape(label)
    );
}

/// A panel's frame into `out`: its title above, the box at `[left, top]` of `width` ×
/// `height`, and grid lines with tick labels over the ranges `x` and `y` (the one layout
/// of every panel, the run figures' and the design studies').
pub(crate) fn panel_frame(
    out: &mut String,
    title: &str,
    [left, top, width, height]: [f64; 4],
    x: [f64; 2],
    y: [f64; 2],
) {
    let to_x = |v: f64| left + (v - x[0]) / (x[1] - x[0]) * width;
    let to_y = |v: f64| top + height - (v - y[0]) / (y[1] - y[0]) * height;
    let _ = writeln!(out, r#"<text x="{left}" y="{:.1}" font-size="12">{}</text>"#, top - 5.0, escape(title));
    let _ = writeln!(
        out,
        r##"<rect x="{left}" y="{top:.1}" width="{width:.1}" height="{height}" fill="none" stroke="#444"/>"##
    );
    for v in ticks(y[0], y[1]) {
        let yy = to_y(v);
        let _ = writeln!(
            out,
            r##"<line x1="{left}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            left + width,
            left - 5.0,
            yy + 4.0,
            label(v)
        );
    }
    for v in ticks(x[0], x[1]) {
        let xx = to_x(v);
        let _ = writeln!(
            out,
            r##"<line x1="{xx:.1}" y1="{top:.1}" x2="{xx:.1}" y2="{:.1}" stroke="#eee"/><text x="{xx:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            top + height,
            top + height + 14.0,
            label(v)
        );
    }
}

pub(crate) use crate::io::xml_escape as escape;

/// The SVG figure of `run` in a finished temporary for `path`, ready to publish.
pub fn svg_file(scenario: &Scenario, run: &Run, overrides: &str, path: &Path) -> Result<Pending, WriteError> {
    Pending::with_text(path, &svg(scenario, run, overrides))
}

/// Writes the SVG figure of `run` to `path`, atomically.
pub fn write_svg(scenario: &Scenario, run: &Run, path: &Path) -> Result<(), WriteError> {
    publish(vec![svg_file(scenario, run, "", path)?])
}

/// How many points a curve of the figure keeps at most.
pub const FIGURE_POINTS: usize = 2000;

/// The samples a figure keeps of a streamed run: the first of each of
/// [`FIGURE_POINTS`] equal time bins over the duration, and the last, so memory stays
/// flat however long the run.
pub struct FigureSamples {
    samples: Vec<Sample>,
    bin: f64,
    next: f64,
    last: Option<Sample>,
}

impl FigureSamples {
    /// For a run of `duration` \[s\].
    pub fn new(duration: f64) -> Self {
        FigureSamples { samples: Vec::new(), bin: duration / FIGURE_POINTS as f64, next: f64::NEG_INFINITY, last: None }
    }

    /// Takes the next sample.
    pub fn add(&mut self, s: &Sample) {
        if s.t >= self.next {
            self.samples.push(*s);
            self.next = s.t + self.bin;
            self.last = None;
        } else {
            self.last = Some(*s);
        }
    }

    /// The kept samples as a run of `wall_seconds`.
    pub fn into_run(mut self, wall_seconds: f64) -> Run {
        self.samples.extend(self.last);
        Run { samples: self.samples, wall_seconds }
    }
}
