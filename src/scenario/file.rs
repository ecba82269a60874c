//! The scenario file's format: its TOML tables as serde reads them, and their parsing
//! and validation into a [`Scenario`] (every error at its line).

use super::*;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileScenario {
    name: Spanned<String>,
    description: String,
    configuration: Spanned<String>,
    load_kg: Spanned<f64>,
    duration_s: Spanned<f64>,
    stop_at: Option<Spanned<String>>,
    joystick_file: Option<Spanned<String>>,
    output_interval_s: Option<Spanned<f64>>,
    initial_pose: FilePose,
    lower: Option<Spanned<FileMotor>>,
    upper: Option<Spanned<FileMotor>>,
    slew: Option<Spanned<FileMotor>>,
    load: Option<Spanned<hoist::FileLoad>>,
    winch: Option<Spanned<hoist::FileWinch>>,
    brake: Option<Spanned<hoist::FileBrake>>,
    #[serde(default)]
    parameters: BTreeMap<Spanned<String>, Spanned<f64>>,
    solver: Option<Spanned<FileSolver>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSolver {
    method: Option<Spanned<String>>,
    relative_tolerance: Option<Spanned<f64>>,
    absolute_tolerance: Option<Spanned<f64>>,
    absolute_tolerance_rates: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePose {
    theta1_deg: Spanned<f64>,
    theta2_deg: Spanned<f64>,
    theta3_deg: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileMotor {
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

use crate::naming::line_of;
impl Scenario {
    /// Parses and validates scenario `text`; `file` names it in errors and `dir` is where
    /// a joystick file is looked up.
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<Scenario, ScenarioError> {
        let at = |span: std::ops::Range<usize>, message: String| ScenarioError {
            file: file.into(),
            line: line_of(text, span.start),
            message,
        };
        let raw: FileScenario = toml::from_str(text).map_err(|e| ScenarioError {
            file: file.into(),
            line: e.span().map_or(1, |s| line_of(text, s.start)),
            message: e.message().trim().to_string(),
        })?;
        check_name(raw.name.get_ref()).map_err(|m| at(raw.name.span(), m))?;
        let number = |v: &Spanned<f64>, what: &str| -> Result<f64, ScenarioError> {
            if v.get_ref().is_finite() {
                Ok(*v.get_ref())
            } else {
                Err(at(v.span(), format!("{what} must be a finite number")))
            }
        };
        let configuration = raw.configuration.get_ref().clone();
        if Configuration::from_name(&configuration).is_none() {
            return Err(at(
                raw.configuration.span(),
                format!(
                    "unknown configuration `{configuration}`; known: {}",
                    knuckle_boom::SPEC.configurations.iter().map(|c| c.name).collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        let load = number(&raw.load_kg, "load_kg")?;
        if load < 0.0 {
            return Err(at(
                raw.load_kg.span(),
                format!("load_kg = {}: a mass cannot be negative", crate::naming::number(load)),
            ));
        }
        let (duration, output_interval) = parse_times(&raw, &at, &number)?;
        let stop_at = parse_stop_at(&raw.stop_at, &at)?;
        let pose = [&raw.initial_pose.theta1_deg, &raw.initial_pose.theta2_deg, &raw.initial_pose.theta3_deg];
        let initial_pose = parse_initial_pose(pose, &number, &at)?;
        let mut lines = Lines {
            configuration: line_of(text, raw.configuration.span().start),
            load: line_of(text, raw.load_kg.span().start),
            pose: pose.map(|v| line_of(text, v.span().start)),
            motors: [1; 3],
            joystick_file: 1,
            solver: 1,
        };
        let gravity = Configuration::from_name(&configuration).expect("checked above").info().values[param::g];
        let (motors, motor_failures, motor_lines) = parse_motors(&raw, gravity, text, &at, &number)?;
        lines.motors = motor_lines;
        let mut uses_joystick = motors.iter().any(|m| matches!(m, MotorPlan::Joystick(_)));
        let hoist = hoist::parse(raw.load.as_ref(), raw.winch.as_ref(), raw.brake.as_ref(), &at, &number, &|offset| {
            line_of(text, offset)
        })?;
        uses_joystick |= hoist.as_ref().is_some_and(|h| h.joystick);
        let joystick_file = match (&raw.joystick_file, uses_joystick) {
            (Some(f), true) => {
                lines.joystick_file = line_of(text, f.span().start);
                Some(dir.join(f.get_ref()))
            }
            (None, true) => {
                let message = "a motor or the winch has kind = \"joystick\" but no joystick_file is given";
                return Err(ScenarioError { file: file.into(), line: 1, message: message.into() });
            }
            (Some(f), false) => {
                return Err(at(f.span(), "joystick_file is given but no motor or winch has kind = \"joystick\"".into()))
            }
            (None, false) => None,
        };
        let parameters = parse_parameters(&raw.parameters, text, &at, &number)?;
        let mut solver = SolverSettings::default();
        if let Some(table) = &raw.solver {
            lines.solver = line_of(text, table.span().start);
            solver = parse_solver(table.get_ref(), &at)?;
        }
        let scenario = Scenario {
            name: raw.name.get_ref().clone(),
            description: raw.description,
            file: file.into(),
            configuration,
            load,
            initial_pose,
            motors,
            parameters,
            duration,
            stop_at,
            joystick_file,
            output_interval,
            hoist,
            motor_failures,
            solver,
            lines,
        };
        // Validate against the model now, so that a bad file fails before anything runs.
        scenario.model(None, &[])?;
        Ok(scenario)
    }
}

type At<'a> = dyn Fn(std::ops::Range<usize>, String) -> ScenarioError + 'a;
type Number<'a> = dyn Fn(&Spanned<f64>, &str) -> Result<f64, ScenarioError> + 'a;

/// `duration_s` (at least [`MIN_DURATION`]) and `output_interval_s` (positive, if given).
fn parse_times(raw: &FileScenario, at: &At, number: &Number) -> Result<(f64, Option<f64>), ScenarioError> {
    let shown = crate::naming::number;
    let output_interval = match &raw.output_interval_s {
        None => None,
        Some(v) => match number(v, "output_interval_s")? {
            dt if dt > 0.0 => Some(dt),
            dt => return Err(at(v.span(), format!("output_interval_s = {}: must be positive", shown(dt)))),
        },
    };
    let duration = number(&raw.duration_s, "duration_s")?;
    if duration < MIN_DURATION {
        let message = format!("duration_s = {}: must be at least {MIN_DURATION:e} s", shown(duration));
        return Err(at(raw.duration_s.span(), message));
    }
    Ok((duration, output_interval))
}

/// `stop_at`: the stop switch whose trip ends the run.
fn parse_stop_at(stop: &Option<Spanned<String>>, at: &At) -> Result<Option<StopAt>, ScenarioError> {
    let Some(s) = stop else { return Ok(None) };
    Ok(Some(match s.get_ref().as_str() {
        "lower-lower-stop" => StopAt { link: 0, upper: false },
        "lower-upper-stop" => StopAt { link: 0, upper: true },
        "upper-lower-stop" => StopAt { link: 1, upper: false },
        "upper-upper-stop" => StopAt { link: 1, upper: true },
        other => {
            return Err(at(
                s.span(),
                format!(
                    "unknown stop_at `{other}`; known: lower-lower-stop, lower-upper-stop, upper-lower-stop, upper-upper-stop"
                ),
            ))
        }
    }))
}

/// `[initial_pose]`: θ1-θ3 in degrees, each within ±360°, as radians.
fn parse_initial_pose(pose: [&Spanned<f64>; 3], number: &Number, at: &At) -> Result<[f64; 3], ScenarioError> {
    let mut initial_pose = [0.0; 3];
    for (i, v) in pose.iter().enumerate() {
        let deg = number(v, &format!("theta{}_deg", i + 1))?;
        if deg.abs() > 360.0 {
            return Err(at(
                v.span(),
                format!("theta{}_deg = {}: an initial angle is within ±360 deg", i + 1, crate::naming::number(deg)),
            ));
        }
        initial_pose[i] = deg.to_radians();
    }
    Ok(initial_pose)
}

/// The three motors' tables: what drives each, when it fails, and its table's line.
type Motors = ([MotorPlan; 3], [Option<f64>; 3], [usize; 3]);

/// `[lower]`, `[upper]` and `[slew]`: each motor's plan (speed zero without a table),
/// its failure time and the line of its table.
fn parse_motors(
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

/// `[parameters]`: spec or drive parameters (the load is `load_kg`, not `m0`), each
/// with its value and line, in file order.
fn parse_parameters(
    table: &BTreeMap<Spanned<String>, Spanned<f64>>,
    text: &str,
    at: &At,
    number: &Number,
) -> Result<Vec<(String, f64, usize)>, ScenarioError> {
    let mut parameters = Vec::new();
    for (k, v) in table {
        let name = k.get_ref();
        if knuckle_boom::SPEC.parameter_index(name).is_none()
            && crate::sim::parameters::drive_parameter_index(name).is_none()
        {
            let suggestions = crate::naming::closest(name, crate::sim::crane::parameter_names());
            return Err(at(
                k.span(),
                format!("unknown parameter `{name}`{}", crate::naming::did_you_mean(&suggestions)),
            ));
        }
        if name == "m0" {
            return Err(at(k.span(), "set the load with load_kg, not parameters.m0".into()));
        }
        parameters.push((name.clone(), number(v, name)?, line_of(text, v.span().start)));
    }
    parameters.sort_by_key(|p| p.2);
    Ok(parameters)
}

/// `[solver]`: the method and the tolerances it sets.
fn parse_solver(f: &FileSolver, at: &At) -> Result<SolverSettings, ScenarioError> {
    let mut solver = SolverSettings::default();
    if let Some(m) = &f.method {
        solver.method =
            Some(SolverSettings::method_named(m.get_ref(), "[solver] method").map_err(|e| at(m.span(), e))?);
    }
    let tolerance = |v: &Option<Spanned<f64>>,
                     key: &str,
                     check: fn(f64, &str) -> Result<f64, String>|
     -> Result<Option<f64>, ScenarioError> {
        v.as_ref().map(|v| check(*v.get_ref(), &format!("[solver] {key}")).map_err(|e| at(v.span(), e))).transpose()
    };
    solver.relative_tolerance = tolerance(&f.relative_tolerance, "relative_tolerance", SolverSettings::relative)?;
    solver.absolute_tolerance = tolerance(&f.absolute_tolerance, "absolute_tolerance", SolverSettings::absolute)?;
    solver.absolute_tolerance_rates =
        tolerance(&f.absolute_tolerance_rates, "absolute_tolerance_rates", SolverSettings::absolute)?;
    Ok(solver)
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
