//! The motor tables of a scenario file (`[lower]`, `[upper]`, `[slew]`): their keys by
//! kind, and each motor's plan (a set-point signal, the joystick or a position
//! controller) with its failure time.

use super::*;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileMotor {
    kind: Spanned<String>,
    value: Option<Spanned<f64>>,
    start_s: Option<Spanned<f64>>,
    end_s: Option<Spanned<f64>>,
    quantity: Option<Spanned<String>>,
    reference: Option<Spanned<String>>,
    amplitude_m: Option<Spanned<f64>>,
    period_s: Option<Spanned<f64>>,
    length_m: Option<Spanned<f64>>,
    max_angle_deg: Option<Spanned<f64>>,
    gain_per_m: Option<Spanned<f64>>,
    ti_s: Option<Spanned<f64>>,
    td_s: Option<Spanned<f64>>,
    n: Option<Spanned<f64>>,
    motor_failure_s: Option<Spanned<f64>>,
}

/// The three motors' tables: what drives each, when it fails, and its table's line.
pub(super) type Motors = ([MotorPlan; 3], [Option<f64>; 3], [usize; 3]);

/// `[lower]`, `[upper]` and `[slew]`: each motor's plan (speed zero without a table),
/// its failure time and the line of its table.
pub(super) fn parse_motors(
    raw: &FileScenario,
    gravity: f64,
    text: &str,
    at: &At,
    number: &Number,
) -> Result<Motors, ScenarioError> {
    let mut plans = [MotorPlan::Speed(Signal::Zero), MotorPlan::Speed(Signal::Zero), MotorPlan::Speed(Signal::Zero)];
    let (mut failures, mut lines) = ([None; 3], [1; 3]);
    for motor in Motor::ALL {
        let d = motor.index();
        let entry = match motor {
            Motor::Lower => &raw.lower,
            Motor::Upper => &raw.upper,
            Motor::Slew => &raw.slew,
        };
        let Some(m) = entry else { continue };
        lines[d] = line_of(text, m.span().start);
        plans[d] = motor_plan(motor, m.get_ref(), gravity, at, number)?;
        if let Some(f) = &m.get_ref().motor_failure_s {
            match number(f, &format!("[{}] motor_failure_s", motor.name()))? {
                t if t >= 0.0 => failures[d] = Some(t),
                _ => return Err(at(f.span(), format!("[{}] motor_failure_s must not be negative", motor.name()))),
            }
        }
    }
    Ok((plans, failures, lines))
}

/// A motor table's plan: its kind's keys checked, then its set-point signal, joystick
/// channel or position controller.
fn motor_plan(which: Motor, m: &FileMotor, gravity: f64, at: &At, number: &Number) -> Result<MotorPlan, ScenarioError> {
    let kind = m.kind.get_ref().as_str();
    let motor = which.name();
    check_motor_keys(m, kind, motor, at)?;
    let k = MotorKeys { m, motor, kind, at, number };
    let start = k.optional(&m.start_s, "start_s", 0.0)?;
    if start < 0.0 {
        return Err(at(m.start_s.as_ref().expect("given").span(), format!("[{motor}] start_s must not be negative")));
    }
    Ok(match kind {
        "step" => MotorPlan::Speed(Signal::Step { value: k.set_point(&m.value)?, start }),
        "pulse" => {
            let value = k.set_point(&m.value)?;
            let end = k.required(&m.end_s, "end_s")?;
            if end <= start {
                return Err(at(
                    m.end_s.as_ref().expect("given").span(),
                    format!("[{motor}] end_s must be after start_s"),
                ));
            }
            MotorPlan::Speed(Signal::Pulse { value, start, end })
        }
        "joystick" => MotorPlan::Joystick(which.topology().joystick),
        _ => track_plan(&k, gravity, start)?,
    })
}

/// The keys a motor table of `kind` may have: an unknown kind, or a key of another
/// kind, is an error at its line.
fn check_motor_keys(m: &FileMotor, kind: &str, motor: &str, at: &At) -> Result<(), ScenarioError> {
    let allowed: &[&str] = match kind {
        "step" => &["value", "start_s"],
        "pulse" => &["value", "start_s", "end_s"],
        "track" => &[
            "quantity",
            "reference",
            "amplitude_m",
            "period_s",
            "length_m",
            "max_angle_deg",
            "start_s",
            "gain_per_m",
            "ti_s",
            "td_s",
            "n",
        ],
        "joystick" => &[],
        other => {
            return Err(at(
                m.kind.span(),
                format!("[{motor}] unknown kind `{other}`; known: step, pulse, track, joystick"),
            ))
        }
    };
    let present: [(&str, Option<std::ops::Range<usize>>); 13] = [
        ("value", m.value.as_ref().map(Spanned::span)),
        ("start_s", m.start_s.as_ref().map(Spanned::span)),
        ("end_s", m.end_s.as_ref().map(Spanned::span)),
        ("quantity", m.quantity.as_ref().map(Spanned::span)),
        ("reference", m.reference.as_ref().map(Spanned::span)),
        ("amplitude_m", m.amplitude_m.as_ref().map(Spanned::span)),
        ("period_s", m.period_s.as_ref().map(Spanned::span)),
        ("length_m", m.length_m.as_ref().map(Spanned::span)),
        ("max_angle_deg", m.max_angle_deg.as_ref().map(Spanned::span)),
        ("gain_per_m", m.gain_per_m.as_ref().map(Spanned::span)),
        ("ti_s", m.ti_s.as_ref().map(Spanned::span)),
        ("td_s", m.td_s.as_ref().map(Spanned::span)),
        ("n", m.n.as_ref().map(Spanned::span)),
    ];
    for (key, span) in present {
        if let Some(span) = span {
            if !allowed.contains(&key) {
                return Err(at(span, format!("[{motor}] `{key}` does not apply to kind = \"{kind}\"")));
            }
        }
    }
    Ok(())
}

/// A motor table's numbers, each checked at its line.
struct MotorKeys<'a> {
    m: &'a FileMotor,
    motor: &'a str,
    kind: &'a str,
    at: &'a At<'a>,
    number: &'a Number<'a>,
}

impl MotorKeys<'_> {
    /// A key the kind needs.
    fn required(&self, v: &Option<Spanned<f64>>, key: &str) -> Result<f64, ScenarioError> {
        let (motor, kind) = (self.motor, self.kind);
        match v {
            Some(v) => (self.number)(v, &format!("[{motor}] {key}")),
            None => Err((self.at)(self.m.kind.span(), format!("[{motor}] kind = \"{kind}\" needs `{key}`"))),
        }
    }

    /// A key with a default.
    fn optional(&self, v: &Option<Spanned<f64>>, key: &str, default: f64) -> Result<f64, ScenarioError> {
        let motor = self.motor;
        v.as_ref().map_or(Ok(default), |v| (self.number)(v, &format!("[{motor}] {key}")))
    }

    /// `value` of key `key` within `(lo, hi]` where lo is 0 (a positive quantity), else
    /// `[lo, hi]`: every number of a motor table has a range that means something for
    /// the lab crane (and keeps a run tractable).
    fn within(
        &self,
        v: &Option<Spanned<f64>>,
        key: &str,
        value: f64,
        [lo, hi]: [f64; 2],
    ) -> Result<f64, ScenarioError> {
        let ok = if lo == 0.0 { value > 0.0 && value <= hi } else { (lo..=hi).contains(&value) };
        if ok {
            Ok(value)
        } else {
            let span = v.as_ref().map_or(self.m.kind.span(), Spanned::span);
            let range = crate::kinematics::range_text([if lo == 0.0 { f64::MIN_POSITIVE } else { lo }, hi]);
            let what =
                if lo == 0.0 && value <= 0.0 { "must be positive".to_string() } else { format!("must be in {range}") };
            Err((self.at)(span, format!("[{}] {key} = {}: {what}", self.motor, crate::naming::number(value))))
        }
    }

    /// `value` in `(0, max]`.
    fn positive(&self, v: &Option<Spanned<f64>>, key: &str, value: f64, max: f64) -> Result<f64, ScenarioError> {
        self.within(v, key, value, [0.0, max])
    }

    /// The set-point `value`, a normalized speed in [-1, 1].
    fn set_point(&self, v: &Option<Spanned<f64>>) -> Result<f64, ScenarioError> {
        let value = self.required(v, "value")?;
        if (-1.0..=1.0).contains(&value) {
            Ok(value)
        } else {
            Err((self.at)(
                v.as_ref().expect("given").span(),
                format!(
                    "[{}] value = {}: a set-point is a normalized speed in [-1, 1]",
                    self.motor,
                    crate::naming::number(value)
                ),
            ))
        }
    }
}

/// A `kind = "track"` table's position controller: the quantity, the reference from
/// `start` (a wave, or a pendulum's swing under `gravity`) and the gains.
fn track_plan(k: &MotorKeys, gravity: f64, start: f64) -> Result<MotorPlan, ScenarioError> {
    let (m, motor, at) = (k.m, k.motor, k.at);
    let quantity = match m.quantity.as_ref().map(|q| q.get_ref().as_str()) {
        Some("tip-z") => TrackedQuantity::TipZ,
        Some("tip-x") => TrackedQuantity::TipX,
        Some(other) => {
            return Err(at(
                m.quantity.as_ref().expect("given").span(),
                format!("[{motor}] unknown quantity `{other}`; known: tip-z, tip-x"),
            ))
        }
        None => return Err(at(m.kind.span(), format!("[{motor}] kind = \"track\" needs `quantity`"))),
    };
    let reference = match m.reference.as_ref().map(|q| q.get_ref().as_str()) {
        Some("wave") => {
            for (key, v) in [("length_m", &m.length_m), ("max_angle_deg", &m.max_angle_deg)] {
                if let Some(v) = v {
                    return Err(at(v.span(), format!("[{motor}] `{key}` does not apply to reference = \"wave\"")));
                }
            }
            let amplitude =
                k.within(&m.amplitude_m, "amplitude_m", k.required(&m.amplitude_m, "amplitude_m")?, [-10.0, 10.0])?;
            let period = k.within(&m.period_s, "period_s", k.required(&m.period_s, "period_s")?, [0.1, 1e4])?;
            Reference::Wave { amplitude, period, start }
        }
        Some("pendulum") => {
            for (key, v) in [("amplitude_m", &m.amplitude_m), ("period_s", &m.period_s)] {
                if let Some(v) = v {
                    return Err(at(v.span(), format!("[{motor}] `{key}` does not apply to reference = \"pendulum\"")));
                }
            }
            let length = k.within(&m.length_m, "length_m", k.required(&m.length_m, "length_m")?, [0.01, 100.0])?;
            let max_angle = k
                .within(
                    &m.max_angle_deg,
                    "max_angle_deg",
                    k.required(&m.max_angle_deg, "max_angle_deg")?,
                    [-90.0, 90.0],
                )?
                .to_radians();
            Reference::Pendulum { length, max_angle, gravity, start }
        }
        Some(other) => {
            return Err(at(
                m.reference.as_ref().expect("given").span(),
                format!("[{motor}] unknown reference `{other}`; known: wave, pendulum"),
            ))
        }
        None => return Err(at(m.kind.span(), format!("[{motor}] kind = \"track\" needs `reference`"))),
    };
    let g = PositionGains::DEFAULT;
    let gains = PositionGains {
        gain: k.positive(&m.gain_per_m, "gain_per_m", k.optional(&m.gain_per_m, "gain_per_m", g.gain)?, 1e4)?,
        integral_time: k.within(&m.ti_s, "ti_s", k.optional(&m.ti_s, "ti_s", g.integral_time)?, [1e-3, 1e4])?,
        derivative_time: k.within(&m.td_s, "td_s", k.optional(&m.td_s, "td_s", g.derivative_time)?, [1e-3, 1e4])?,
        derivative_filter: k.positive(&m.n, "n", k.optional(&m.n, "n", g.derivative_filter)?, 100.0)?,
    };
    Ok(MotorPlan::Track { quantity, reference, gains })
}
