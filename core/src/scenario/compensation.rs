//! The heave compensation's tables of a scenario file (a moving base: `[vessel]` kind
//! `prescribed` or `floating`):
//!
//! ```toml
//! [compensation]                # optional; absent = mode "off"
//! mode = "winch"                # "off", "winch" (the load on the wire; no [winch] table),
//!                               #   "arms" (no [lower], [upper], [slew] tables) or "both"
//! # gain_per_m = 3, ti_s = 2, td_s = 0.001, n = 1   # winch: the load-height feedback's PID
//! # axes = ["x", "y", "z"]      # arms: the earth axes held (default all; "both": x and y)
//! # arm_gain_per_s = 5          # arms: the gain on the tip's earth-frame error
//!
//! [mru]                         # optional; absent = an ideal unit at the crane's mount
//! point_m = [0.4, 0.0, 0.30]    # the measured point in the platform frame
//! sample_rate_hz = 100          # 0 (default): continuous
//! delay_s = 0.02                # needs a sample rate
//! seed = 1
//! noise = { position_m = 1e-4, velocity_m_s = 1e-4, acceleration_m_s2 = 1e-3, attitude_deg = 0.01, attitude_rate_deg_s = 0.01 }
//! bias = { position_m = [0, 0, 0.002], attitude_deg = [0.05, 0, 0] }
//! ```
//!
//! `noise` gives one-sided white-noise densities per √Hz (position_m in m/√Hz, and so
//! on), `bias` a constant offset per axis; both default to zero
//! ([`crate::sea::mru`]).

use nalgebra::Vector3;
use serde::Deserialize;
use toml::Spanned;

use crate::control::compensation::{load_hold, CompensationMode, ARM_GAIN, HEAVE_GAINS};
use crate::control::position::PositionGains;
use crate::scenario::hoist::ScenarioHoist;
use crate::scenario::sea::ScenarioSea;
use crate::scenario::{MotorPlan, ScenarioError};
use crate::sea::mru::Mru;
use crate::sim::crane::BaseMotion;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileCompensation {
    mode: Spanned<String>,
    gain_per_m: Option<Spanned<f64>>,
    ti_s: Option<Spanned<f64>>,
    td_s: Option<Spanned<f64>>,
    n: Option<Spanned<f64>>,
    axes: Option<Spanned<Vec<String>>>,
    arm_gain_per_s: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileMru {
    point_m: Option<Spanned<[f64; 3]>>,
    sample_rate_hz: Option<Spanned<f64>>,
    delay_s: Option<Spanned<f64>>,
    seed: Option<Spanned<i64>>,
    noise: Option<Spanned<FileChannels<f64>>>,
    bias: Option<Spanned<FileChannels<[f64; 3]>>>,
}

/// A value per channel group of the MRU, in the units its key names.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileChannels<T> {
    position_m: Option<Spanned<T>>,
    velocity_m_s: Option<Spanned<T>>,
    acceleration_m_s2: Option<Spanned<T>>,
    attitude_deg: Option<Spanned<T>>,
    attitude_rate_deg_s: Option<Spanned<T>>,
}

impl<T: Copy> FileChannels<T> {
    /// The groups in [`crate::sea::mru::CHANNEL_GROUPS`] order, with their keys and the
    /// factor to SI.
    fn groups(&self) -> [(&'static str, Option<&Spanned<T>>, f64); 5] {
        let deg = std::f64::consts::PI / 180.0;
        [
            ("position_m", self.position_m.as_ref(), 1.0),
            ("velocity_m_s", self.velocity_m_s.as_ref(), 1.0),
            ("acceleration_m_s2", self.acceleration_m_s2.as_ref(), 1.0),
            ("attitude_deg", self.attitude_deg.as_ref(), deg),
            ("attitude_rate_deg_s", self.attitude_rate_deg_s.as_ref(), deg),
        ]
    }
}

type At<'a> = dyn Fn(std::ops::Range<usize>, String) -> ScenarioError + 'a;
type Number<'a> = dyn Fn(&Spanned<f64>, &str) -> Result<f64, ScenarioError> + 'a;

/// The tables as they came: what [`parse`] reads.
pub(super) struct Tables<'a> {
    pub compensation: Option<&'a Spanned<FileCompensation>>,
    pub mru: Option<&'a Spanned<FileMru>>,
    /// The `[winch]` table's span, if the file has one.
    pub winch: Option<std::ops::Range<usize>>,
    /// The `[lower]`, `[upper]` and `[slew]` tables' spans, for those it has.
    pub motors: [Option<std::ops::Range<usize>>; 3],
}

/// Reads the `[compensation]` and `[mru]` tables of a run of `duration` \[s\] into the
/// hoist's command, the motors' plans and the sea: refused without a moving base, the
/// winch's without the load on the wire or with a `[winch]` table of its own, the arms'
/// with a motor's table, and for an MRU whose values are out of range.
pub(super) fn parse(
    tables: Tables,
    duration: f64,
    (hoist, motors): (&mut Option<ScenarioHoist>, &mut [MotorPlan; 3]),
    sea: &mut Option<ScenarioSea>,
    at: &At,
    number: &Number,
) -> Result<(), ScenarioError> {
    let moving = sea
        .as_ref()
        .is_some_and(|s| matches!(s.motion, BaseMotion::Prescribed(_) | BaseMotion::Response | BaseMotion::Floating));
    let needs_base = |table: &str, span| {
        at(span, format!("[{table}] needs a moving base: a [vessel] table with kind = \"prescribed\" or \"floating\""))
    };
    if let Some(m) = tables.mru {
        if !moving {
            return Err(needs_base("mru", m.span()));
        }
        let mru = parse_mru(m.get_ref(), duration, sea.as_ref().expect("moving"), at, number)?;
        sea.as_mut().expect("moving").mru = Some(mru);
    }
    let Some(c) = tables.compensation else { return Ok(()) };
    let file = c.get_ref();
    let mode =
        CompensationMode::NAMES.iter().find(|(name, _)| name == file.mode.get_ref()).map(|(_, m)| *m).ok_or_else(
            || {
                let known: Vec<&str> = CompensationMode::NAMES.iter().map(|(n, _)| *n).collect();
                at(
                    file.mode.span(),
                    format!("[compensation] unknown mode `{}`; known: {}", file.mode.get_ref(), known.join(", ")),
                )
            },
        )?;
    for (key, span) in gain_keys(file) {
        let applies = if key.starts_with("arm") || key == "axes" { mode.arms() } else { mode.winch() };
        if let (Some(span), false) = (span, applies) {
            return Err(at(span, format!("[compensation] `{key}` does not apply to mode = \"{}\"", mode.name())));
        }
    }
    if mode == CompensationMode::Off {
        // The comparison run: the summary gives its compensation ratio too.
        if let Some(s) = sea.as_mut() {
            s.compensation = Some(mode);
        }
        return Ok(());
    }
    if !moving {
        return Err(needs_base("compensation", c.span()));
    }
    if mode.arms() {
        let arms = parse_arms(file, mode, at, number)?;
        for (d, span) in tables.motors.iter().enumerate() {
            if let Some(span) = span {
                let motor = crate::sim::topology::TOPOLOGY[d].name;
                return Err(at(
                    span.clone(),
                    format!(
                        "[{motor}] and [compensation] mode = \"{}\" both drive the {motor} motor: keep one",
                        mode.name()
                    ),
                ));
            }
        }
        *motors = std::array::from_fn(|_| MotorPlan::Compensation);
        sea.as_mut().expect("moving").arms = Some(arms);
    }
    sea.as_mut().expect("moving").compensation = Some(mode);
    if !mode.winch() {
        return Ok(());
    }
    let Some(h) = hoist.as_mut() else {
        return Err(at(
            file.mode.span(),
            format!(
                "[compensation] mode = \"{}\" pays the wire in and out: it needs [load] kind = \"wire\"",
                mode.name()
            ),
        ));
    };
    if let Some(span) = tables.winch {
        return Err(at(
            span,
            format!("[winch] and [compensation] mode = \"{}\" both drive the winch: keep one", mode.name()),
        ));
    }
    let gain = |v: &Option<Spanned<f64>>, key: &str, default: f64, min: f64| -> Result<f64, ScenarioError> {
        let Some(v) = v else { return Ok(default) };
        match number(v, &format!("[compensation] {key}"))? {
            x if x > min && x <= 1e4 => Ok(x),
            x => Err(at(
                v.span(),
                format!("[compensation] {key} = {}: must be in ({min}, 1e4]", crate::naming::number(x)),
            )),
        }
    };
    let g = HEAVE_GAINS;
    let gains = PositionGains {
        gain: gain(&file.gain_per_m, "gain_per_m", g.gain, 0.0)?,
        integral_time: gain(&file.ti_s, "ti_s", g.integral_time, 0.0)?,
        derivative_time: gain(&file.td_s, "td_s", g.derivative_time, 0.0)?,
        derivative_filter: gain(&file.n, "n", g.derivative_filter, 0.0)?,
    };
    h.command.position = Some(load_hold(gains, f64::NAN));
    h.command.compensation = true;
    Ok(())
}

/// The arms' held axes and gain \[1/s\] of a table of `mode`.
fn parse_arms(
    file: &FileCompensation,
    mode: CompensationMode,
    at: &At,
    number: &Number,
) -> Result<ArmPlan, ScenarioError> {
    let names = ["x", "y", "z"];
    let mut axes = mode.default_arm_axes();
    if let Some(a) = &file.axes {
        axes = [false; 3];
        for name in a.get_ref() {
            let i = names.iter().position(|n| n == name).ok_or_else(|| {
                at(a.span(), format!("[compensation] unknown axis `{name}` in axes; known: x, y, z (earth frame)"))
            })?;
            if i == 2 && mode == CompensationMode::Both {
                return Err(at(a.span(), "[compensation] mode = \"both\": the winch takes z, the arms x and y".into()));
            }
            axes[i] = true;
        }
        if axes == [false; 3] {
            return Err(at(a.span(), "[compensation] axes is empty: name at least one of x, y, z".into()));
        }
    }
    let gain = match &file.arm_gain_per_s {
        None => ARM_GAIN,
        Some(v) => match number(v, "[compensation] arm_gain_per_s")? {
            g if g > 0.0 && g <= 1e3 => g,
            g => {
                return Err(at(
                    v.span(),
                    format!("[compensation] arm_gain_per_s = {}: must be in (0, 1e3]", crate::naming::number(g)),
                ))
            }
        },
    };
    Ok(ArmPlan { axes, gain })
}

/// What the arms hold and how firmly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPlan {
    /// The earth axes held: x, y, z.
    pub axes: [bool; 3],
    /// The gain on the tip's earth-frame error \[1/s\].
    pub gain: f64,
}

/// The keys of the winch's feedback and of the arms, and their spans.
fn gain_keys(file: &FileCompensation) -> [(&'static str, Option<std::ops::Range<usize>>); 6] {
    [
        ("gain_per_m", file.gain_per_m.as_ref().map(Spanned::span)),
        ("ti_s", file.ti_s.as_ref().map(Spanned::span)),
        ("td_s", file.td_s.as_ref().map(Spanned::span)),
        ("n", file.n.as_ref().map(Spanned::span)),
        ("axes", file.axes.as_ref().map(Spanned::span)),
        ("arm_gain_per_s", file.arm_gain_per_s.as_ref().map(Spanned::span)),
    ]
}

/// The unit of an `[mru]` table for a run of `duration` \[s\] on `sea`'s vessel.
fn parse_mru(m: &FileMru, duration: f64, sea: &ScenarioSea, at: &At, number: &Number) -> Result<Mru, ScenarioError> {
    let shown = crate::naming::number;
    let mut mru = Mru::ideal(Vector3::from(sea.vessel.crane_mount));
    if let Some(p) = &m.point_m {
        if p.get_ref().iter().any(|x| !x.is_finite()) {
            return Err(at(p.span(), "[mru] point_m must be three finite numbers [m]".into()));
        }
        mru.point = Vector3::from(*p.get_ref());
    }
    if let Some(f) = &m.sample_rate_hz {
        mru.sample_rate = match number(f, "[mru] sample_rate_hz")? {
            x if (0.0..=1e4).contains(&x) => x,
            x => {
                return Err(at(
                    f.span(),
                    format!("[mru] sample_rate_hz = {}: must be in [0, 1e4] (0: continuous)", shown(x)),
                ))
            }
        };
    }
    let needs_rate = |key: &str, span| {
        at(span, format!("[mru] {key} needs a sampled unit: sample_rate_hz > 0 (a continuous unit is ideal)"))
    };
    if let Some(d) = &m.delay_s {
        let delay = number(d, "[mru] delay_s")?;
        if delay < 0.0 {
            return Err(at(d.span(), format!("[mru] delay_s = {}: must not be negative", shown(delay))));
        }
        if delay >= duration {
            return Err(at(
                d.span(),
                format!(
                    "[mru] delay_s = {}: not shorter than the run (duration_s = {})",
                    shown(delay),
                    shown(duration)
                ),
            ));
        }
        if delay > 0.0 && !mru.is_sampled() {
            return Err(needs_rate("delay_s", d.span()));
        }
        mru.delay = delay;
    }
    if let Some(s) = &m.seed {
        mru.seed = u64::try_from(*s.get_ref())
            .map_err(|_| at(s.span(), format!("[mru] seed = {}: must not be negative", s.get_ref())))?;
    }
    if let Some(noise) = &m.noise {
        for (g, (key, value, factor)) in noise.get_ref().groups().into_iter().enumerate() {
            let Some(v) = value else { continue };
            let density = number(v, &format!("[mru] noise.{key}"))?;
            if density < 0.0 {
                return Err(at(
                    v.span(),
                    format!("[mru] noise.{key} = {}: a noise density is not negative", shown(density)),
                ));
            }
            if density > 0.0 && !mru.is_sampled() {
                return Err(needs_rate(&format!("noise.{key}"), v.span()));
            }
            mru.noise_density[g] = density * factor;
        }
    }
    if let Some(bias) = &m.bias {
        for (g, (key, value, factor)) in bias.get_ref().groups().into_iter().enumerate() {
            let Some(v) = value else { continue };
            if v.get_ref().iter().any(|x| !x.is_finite()) {
                return Err(at(v.span(), format!("[mru] bias.{key} must be three finite numbers")));
            }
            mru.bias[g] = Vector3::from(*v.get_ref()) * factor;
        }
    }
    Ok(mru)
}
