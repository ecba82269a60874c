//! The one table of output quantities: for each, its name (the CSV column, which ends in
//! its unit), its SI unit, what it is, and how it is computed from a recorded
//! [`Sample`]. The CSV header and rows ([`crate::io::csv`]), the SVG panels
//! ([`crate::io::svg`]), the summary line ([`crate::io::summary`]) and `knuckle simulate
//! --help` all read this table, so a new output is one entry here.

use std::sync::LazyLock;

use crate::scenario::run::Sample;
use crate::sim::topology::{motor_of_link, Motor};
use crate::specs::knuckle_boom;

/// How a quantity is computed from a sample.
pub type Getter = Box<dyn Fn(&Sample) -> f64 + Send + Sync>;

/// One output quantity.
pub struct OutputQuantity {
    /// Column name: a stem and the unit's suffix (`theta2_dot_rad_s`).
    pub name: String,
    /// SI unit (`rad/s`; `1` for dimensionless values and flags).
    pub unit: &'static str,
    /// What it is.
    pub description: String,
    value: Getter,
}

impl std::fmt::Debug for OutputQuantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OutputQuantity").field("name", &self.name).field("unit", &self.unit).finish()
    }
}

impl OutputQuantity {
    /// Its value at sample `s`, in its unit (NaN where it does not apply).
    pub fn value(&self, s: &Sample) -> f64 {
        (self.value)(s)
    }
}

/// The column-name suffix of an SI unit: `rad/s` → `rad_s`, `N m` → `Nm`, `m/s^2` → `m_s2`.
pub fn unit_suffix(unit: &str) -> String {
    unit.replace(' ', "").replace('/', "_").replace('^', "")
}

fn quantity(
    stem: &str,
    unit: &'static str,
    description: String,
    value: impl Fn(&Sample) -> f64 + Send + Sync + 'static,
) -> OutputQuantity {
    OutputQuantity { name: format!("{stem}_{}", unit_suffix(unit)), unit, description, value: Box::new(value) }
}

const AXES: [&str; 3] = ["x", "y", "z"];

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

fn build() -> Vec<OutputQuantity> {
    let mut t = vec![quantity("time", "s", "simulated time".into(), |s| s.t)];
    let coords = knuckle_boom::SPEC.coordinates;
    for (i, c) in coords.iter().enumerate() {
        t.push(quantity(c, "rad", format!("joint angle {c}"), move |s| s.observation.q[i]));
    }
    for (i, c) in coords.iter().enumerate() {
        t.push(quantity(&format!("{c}_dot"), "rad/s", format!("joint rate of {c}"), move |s| s.observation.q_dot[i]));
    }
    for (i, c) in coords.iter().enumerate() {
        t.push(quantity(&format!("{c}_ddot"), "rad/s^2", format!("joint acceleration of {c}"), move |s| {
            s.observation.q_ddot[i]
        }));
    }
    let link_name = |j: usize| motor_of_link(j).map_or(knuckle_boom::SPEC.links[j], Motor::name);
    for j in 0..knuckle_boom::NL {
        let n = link_name(j);
        t.push(quantity(&format!("{n}_actuator_length"), "m", format!("{n} actuator pin-to-pin length"), move |s| {
            s.observation.link_lengths[j]
        }));
    }
    for j in 0..knuckle_boom::NL {
        let n = link_name(j);
        t.push(quantity(&format!("{n}_actuator_rate"), "m/s", format!("{n} actuator length rate"), move |s| {
            s.observation.link_rates[j]
        }));
    }
    for j in 0..knuckle_boom::NL {
        let n = link_name(j);
        t.push(quantity(
            &format!("{n}_actuator_force"),
            "N",
            format!("force at the {n} link's port, all its actuators together (positive pushing the pins apart)"),
            move |s| s.observation.link_forces[j],
        ));
    }
    for j in 0..knuckle_boom::NL {
        let n = link_name(j);
        t.push(quantity(
            &format!("{n}_thread_force"),
            "N",
            format!("axial force in the {n} screws' threads, F_N of eq. 4.24"),
            move |s| s.observation.thread_forces[j],
        ));
    }
    t.push(quantity("slew_torque", "N m", "slew drive torque on theta1, ring friction included".into(), |s| {
        s.observation.slew_torque
    }));
    for m in Motor::ALL {
        let (n, d) = (m.name(), m.index());
        t.push(quantity(
            &format!("{n}_motor_voltage"),
            "V",
            format!("{n} motor voltage from its speed controller"),
            move |s| s.observation.voltages[d],
        ));
    }
    for m in Motor::ALL {
        let (n, d) = (m.name(), m.index());
        t.push(quantity(
            &format!("{n}_motor_current"),
            "A",
            format!("{n} motor current (one motor's, for a dual actuator)"),
            move |s| s.observation.currents[d],
        ));
    }
    for m in Motor::ALL {
        let (n, d) = (m.name(), m.index());
        t.push(quantity(&format!("{n}_motor_speed"), "rad/s", format!("{n} motor rotor speed"), move |s| {
            s.observation.motor_speeds[d]
        }));
    }
    for m in Motor::ALL {
        let (n, d) = (m.name(), m.index());
        t.push(quantity(
            &format!("{n}_set_point"),
            "1",
            format!("{n} speed set-point after the stop correction, normalized"),
            move |s| s.observation.set_points[d],
        ));
    }
    for j in 0..knuckle_boom::NL {
        let n = link_name(j);
        t.push(quantity(&format!("{n}_stop_low"), "1", format!("{n} actuator at its lower stop (0/1)"), move |s| {
            flag(s.observation.stops[j].at_lower_stop)
        }));
        t.push(quantity(&format!("{n}_stop_high"), "1", format!("{n} actuator at its upper stop (0/1)"), move |s| {
            flag(s.observation.stops[j].at_upper_stop)
        }));
    }
    for (a, axis) in AXES.iter().enumerate() {
        t.push(quantity(&format!("tip_{axis}"), "m", format!("tip position, {axis}"), move |s| s.observation.tip[a]));
    }
    for (a, axis) in AXES.iter().enumerate() {
        t.push(quantity(&format!("tip_v{axis}"), "m/s", format!("tip velocity, {axis}"), move |s| {
            s.observation.tip_velocity[a]
        }));
    }
    for (a, axis) in AXES.iter().enumerate() {
        t.push(quantity(&format!("tip_a{axis}"), "m/s^2", format!("tip acceleration, {axis}"), move |s| {
            s.tip_acceleration[a]
        }));
    }
    for m in Motor::ALL {
        let (n, d) = (m.name(), m.index());
        t.push(quantity(
            &format!("{n}_reference"),
            "m",
            format!("{n} position controller's reference (NaN without one)"),
            move |s| s.observation.references[d],
        ));
    }
    for m in Motor::ALL {
        let (n, d) = (m.name(), m.index());
        t.push(quantity(
            &format!("{n}_tracking_error"),
            "m",
            format!("{n} position controller's tracking error, reference - measured (NaN without one)"),
            move |s| s.observation.tracking_errors[d],
        ));
    }
    t
}

static OUTPUTS: LazyLock<Vec<OutputQuantity>> = LazyLock::new(build);

/// Every output quantity, in CSV column order.
pub fn outputs() -> &'static [OutputQuantity] {
    &OUTPUTS
}

/// The quantity named `name`; panics if the table has none (a name in the code that
/// reads the table, checked by the tests).
pub fn output(name: &str) -> &'static OutputQuantity {
    outputs().iter().find(|q| q.name == name).unwrap_or_else(|| panic!("no output `{name}` in the output table"))
}

/// The table as help text: a line per column with its unit and meaning.
pub fn help_text() -> String {
    let mut out = String::from("CSV columns (one row per solver step, breakpoint and event):\n");
    for q in outputs() {
        out.push_str(&format!("  {:<28} [{}] {}\n", q.name, q.unit, q.description));
    }
    out
}
