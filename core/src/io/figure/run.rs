//! The figure of a run, laid out like the thesis's result figures (figs. 5.39, 5.40,
//! 5.52, 7.x): panels over a shared time axis (the tracked position and its reference
//! when a position controller runs, joint angles, rates and accelerations, actuator
//! forces, the slew torque, motor currents; with the wire the load's position, the
//! tension, the wire's length, the brake's signal and torque and the winch current),
//! the stop switches' trips and the motors' failures marked on every time axis, and the
//! tip's path in the arm's plane (y-z, at one scale) when an arm moves; at sea first the
//! platform's position with the wave elevation and its attitude. Every curve is a
//! quantity of the output table ([`crate::io::outputs`]) in a display unit, fed from the
//! solver's steps and min-max decimated ([`super::decimate`]), so the summary's peaks
//! are in the figure.

use crate::io::figure::decimate::MinMax;
use crate::io::figure::{split_dominated, Content, Figure, Mark, Panel, Series, Style, PALETTE};
use crate::io::outputs::{output, OutputQuantity};
use crate::scenario::run::Sample;
use crate::scenario::{MotorPlan, Scenario};
use crate::sim::topology::Motor;

/// The time bins of a run's figure: a curve keeps at most four points per bin (about
/// one bin per pixel of the SVG's plot width).
pub const FIGURE_BINS: usize = 700;

const DEGREES: f64 = 180.0 / std::f64::consts::PI;

/// One curve planned: legend, output quantity and the factor to its display unit.
struct Curve {
    label: String,
    quantity: &'static OutputQuantity,
    scale: f64,
}

/// One time panel planned: title, the y axis's quantity and unit, its curves.
struct PanelPlan {
    title: String,
    y_label: String,
    curves: Vec<Curve>,
}

fn curve(label: &str, name: &str, scale: f64) -> Curve {
    Curve { label: label.into(), quantity: output(name), scale }
}

fn plan(title: &str, y_label: &str, curves: Vec<Curve>) -> PanelPlan {
    PanelPlan { title: title.into(), y_label: y_label.into(), curves }
}

/// The time panels of `scenario`'s figure.
fn panels(scenario: &Scenario) -> Vec<PanelPlan> {
    let mut panels = Vec::new();
    for (motor, p) in Motor::ALL.iter().zip(&scenario.motors) {
        if let MotorPlan::Track { quantity, .. } = p {
            let name = quantity.name().replace('_', " ");
            let n = motor.name();
            panels.push(plan(
                &format!("{name} and its reference ({n} motor)"),
                &format!("{name} [m]"),
                vec![
                    curve(&name, &format!("{}_m", quantity.name()), 1.0),
                    curve("reference", &format!("{n}_reference_m"), 1.0),
                ],
            ));
            panels.push(plan(
                &format!("{name} tracking error ({n} motor)"),
                "tracking error [mm]",
                vec![curve("error", &format!("{n}_tracking_error_m"), 1e3)],
            ));
        }
    }
    if let Some(h) = &scenario.hoist {
        if h.command.position.is_some() {
            panels.push(plan(
                "load height and its reference (winch)",
                "load z [m]",
                vec![curve("load z", "load_z_m", 1.0), curve("reference", "winch_reference_m", 1.0)],
            ));
            panels.push(plan(
                "load height tracking error (winch)",
                "tracking error [mm]",
                vec![curve("error", "winch_tracking_error_m", 1e3)],
            ));
        }
        let axes = ["x", "y", "z"];
        let load = axes.iter().map(|a| curve(&format!("load {a}"), &format!("load_{a}_m"), 1.0)).collect();
        panels.push(plan("load position", "position [m]", load));
        panels.push(plan("wire tension at the tip", "tension [N]", vec![curve("tension", "wire_tension_N", 1.0)]));
        panels.push(plan(
            "wire length (tip to load) and on the reel",
            "length [m]",
            vec![curve("paid out", "wire_length_m", 1.0), curve("on the reel", "wire_on_reel_m", 1.0)],
        ));
        panels.push(plan("brake signal", "signal [1]", vec![curve("brake signal", "brake_signal_1", 1.0)]));
        panels.push(plan("brake torque", "torque [N m]", vec![curve("brake torque", "brake_torque_Nm", 1.0)]));
        panels.push(plan("winch motor current", "current [A]", vec![curve("winch", "winch_motor_current_A", 1.0)]));
    }
    if scenario.sea.is_some() {
        let position = ["surge", "sway", "heave"].map(|n| curve(n, &format!("vessel_{n}_m"), 1.0));
        let mut position = position.into_iter().collect::<Vec<_>>();
        position.push(curve("wave elevation", "wave_elevation_m", 1.0));
        panels.push(plan("platform position and the wave at its origin", "position [m]", position));
        let attitude =
            ["roll", "pitch", "yaw"].map(|n| curve(n, &format!("vessel_{n}_deg"), 1.0)).into_iter().collect();
        panels.push(plan("platform attitude (z-y-x Euler angles)", "angle [deg]", attitude));
    }
    let joints = ["theta1 (slew)", "theta2 (lower arm)", "theta3 (upper arm)"];
    let per_joint = |stem: &str| -> Vec<Curve> {
        (0..3).map(|i| curve(joints[i], &format!("theta{}{stem}", i + 1), DEGREES)).collect()
    };
    panels.push(plan("joint angles", "angle [deg]", per_joint("_rad")));
    panels.push(plan("joint rates", "angular rate [deg/s]", per_joint("_dot_rad_s")));
    panels.push(plan("angular accelerations", "angular acceleration [deg/s²]", per_joint("_ddot_rad_s2")));
    panels.push(plan(
        "actuator forces",
        "force [kN]",
        vec![
            curve("lower actuator", "lower_actuator_force_N", 1e-3),
            curve("upper actuator", "upper_actuator_force_N", 1e-3),
        ],
    ));
    panels.push(plan("slew torque", "torque [kN m]", vec![curve("slew torque", "slew_torque_Nm", 1e-3)]));
    let currents = Motor::ALL.iter().map(|m| curve(m.name(), &format!("{}_motor_current_A", m.name()), 1.0)).collect();
    panels.push(plan("motor currents", "current [A]", currents));
    panels
}

/// What a run's figure keeps of its samples as they stream: each curve min-max
/// decimated, the tip's path, the stop switches' trips.
pub struct FigureSamples {
    panels: Vec<PanelPlan>,
    curves: Vec<MinMax<1>>,
    tip: MinMax<2>,
    /// The smallest and largest θ2 and θ3 \[rad\]: whether an arm moved.
    arms: [[f64; 2]; 2],
    marks: Vec<Mark>,
    stops: Option<[[bool; 2]; 2]>,
}

impl FigureSamples {
    /// For a run of `scenario`, its motor failures marked.
    pub fn new(scenario: &Scenario) -> Self {
        let panels = panels(scenario);
        let width = scenario.duration / FIGURE_BINS as f64;
        let curves = panels.iter().flat_map(|p| &p.curves).map(|_| MinMax::new(width)).collect();
        let marks = Motor::ALL
            .iter()
            .zip(scenario.motor_failures)
            .filter_map(|(m, t)| t.map(|t| Mark { x: t, label: format!("{} motor fails", m.name()) }))
            .collect();
        FigureSamples {
            panels,
            curves,
            tip: MinMax::new(width),
            arms: [[f64::INFINITY, f64::NEG_INFINITY]; 2],
            marks,
            stops: None,
        }
    }

    /// Takes the next solver instant.
    pub fn add(&mut self, s: &Sample) {
        let plans = self.panels.iter().flat_map(|p| &p.curves);
        for (c, d) in plans.zip(&mut self.curves) {
            d.add(s.t, [c.quantity.value(s) * c.scale]);
        }
        let o = &s.observation;
        self.tip.add(s.t, [o.tip.y, o.tip.z]);
        for (range, q) in self.arms.iter_mut().zip([o.q[1], o.q[2]]) {
            *range = [range[0].min(q), range[1].max(q)];
        }
        let stops = o.stops.map(|s| [s.at_lower_stop, s.at_upper_stop]);
        if let Some(before) = self.stops.filter(|b| *b != stops) {
            for (j, link) in ["lower", "upper"].iter().enumerate() {
                for (k, end) in ["lower", "upper"].iter().enumerate() {
                    if before[j][k] != stops[j][k] {
                        let what = if stops[j][k] { "trips" } else { "releases" };
                        self.marks.push(Mark { x: s.t, label: format!("{link} actuator's {end} stop {what}") });
                    }
                }
            }
        }
        self.stops = Some(stops);
    }

    /// The figure of the run of `scenario`; `overrides` (what the command line changed,
    /// empty for nothing) is a line of its title block.
    pub fn into_figure(self, scenario: &Scenario, overrides: &str) -> Figure {
        let mut curves = self.curves.into_iter();
        let mut panels = Vec::new();
        for p in self.panels {
            let series = p
                .curves
                .into_iter()
                .zip(curves.by_ref())
                .enumerate()
                .map(|(i, (c, d))| {
                    let points = d.finish().into_iter().map(|(t, [v])| (t, v)).collect();
                    Series::new(c.label, points, Style::Line, PALETTE[i % PALETTE.len()])
                })
                .collect();
            let mut panel = Panel::curves(p.title, "time [s]", &p.y_label, series);
            panel.content = match panel.content {
                Content::Curves { series, .. } => Content::Curves { series, marks: self.marks.clone() },
                other => other,
            };
            panels.extend(split_dominated(panel));
        }
        let moved = self.arms.iter().any(|[lo, hi]| hi - lo > 0.1_f64.to_radians());
        if moved {
            let path = self.tip.finish().into_iter().map(|(_, [y, z])| (y, z)).collect();
            let mut panel = Panel::curves(
                "tip path in the arm's plane (world y-z)",
                "tip y [m]",
                "tip z [m]",
                vec![Series::new("tip", path, Style::Line, PALETTE[0])],
            );
            panel.equal_aspect = true;
            panels.push(panel);
        }
        let mut subtitle = vec![format!("knuckle simulate {}", scenario.name)];
        if !overrides.is_empty() {
            subtitle.push(format!("overrides: {overrides}"));
        }
        Figure { title: scenario.description.clone(), subtitle, panels }
    }
}
