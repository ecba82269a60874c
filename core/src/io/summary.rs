//! The one-line summary of a run: simulated and wall time, real-time factor and the
//! scenario's key figures (travel time, RMS tracking error, peaks read through the output
//! table, [`crate::io::outputs`]; with the wire, the peak tension, the load's fall and its
//! RMS tracking error), accumulated sample by sample so a streamed run needs no samples
//! kept.

use crate::io::outputs::{output, OutputQuantity};
use crate::scenario::run::{Run, Sample, TrackingError, Travel};
use crate::scenario::{MotorPlan, Scenario};

/// The quantities whose peaks the summary gives.
const PEAKS: [&str; 6] = [
    "theta2_ddot_rad_s2",
    "theta3_ddot_rad_s2",
    "theta1_dot_rad_s",
    "lower_motor_current_A",
    "upper_motor_current_A",
    "slew_motor_current_A",
];

/// The summary's figures, fed sample by sample.
pub struct Summary<'a> {
    scenario: &'a Scenario,
    peaks: [(&'static OutputQuantity, f64); 6],
    tracking: Vec<(String, TrackingError)>,
    travel: Option<Travel>,
    hoist: Option<HoistFigures>,
    compensation: Option<CompensationFigures>,
    splash: Option<SplashFigures>,
    /// The rows of the run's CSV ([`Summary::row`]).
    rows: usize,
    span: Option<(f64, f64)>,
}

/// The hoist's figures: peak tension, the load's fall below its start and its lift
/// above it, its RMS tracking error after the first period (with a winch position
/// controller).
struct HoistFigures {
    peak_tension: f64,
    peak_current: f64,
    start_z: Option<f64>,
    fall: f64,
    lift: f64,
    tracking: Option<LoadTracking>,
}

/// The heave compensation's figures: the spread of the load's height in the earth frame
/// and of the platform's at the tip (the height of the platform's point where the tip
/// started, which the tip would follow if nothing compensated) over the run's second half
/// (a regular sea's motion is steady there), and how long each of the winch's limits
/// bound.
struct CompensationFigures {
    from: f64,
    /// The tip's first point in the platform frame \[m\].
    tip_on_platform: Option<nalgebra::Vector3<f64>>,
    /// (time, load z, the platform's z at the tip) of the previous instant.
    previous: Option<(f64, f64, f64)>,
    /// The first load z and platform z at the tip taken: the origin of the sums.
    origin: Option<(f64, f64)>,
    /// ∫ dt, ∫ z dt and ∫ z² dt of the load's height and the platform's at the tip
    /// about the origin.
    span: f64,
    load: [f64; 2],
    tip: [f64; 2],
    /// Time with the line-speed limit, the reel's limits and the current limit binding
    /// \[s\], over the whole run.
    line_speed: f64,
    reel: f64,
    current: f64,
    /// Time observed \[s\].
    observed: f64,
    previous_t: Option<f64>,
    /// With the arms compensating: the axes they hold, the tip's first point, and
    /// ∫ |Δp|² dt over the held axes from `from` on.
    held: Option<[bool; 3]>,
    tip_start: Option<nalgebra::Vector3<f64>>,
    tip_deviation: f64,
    previous_deviation: Option<(f64, f64)>,
    /// Time an actuator was at a stop while the arms compensate \[s\].
    at_stop: f64,
}

impl CompensationFigures {
    fn new(from: f64, held: Option<[bool; 3]>) -> Self {
        CompensationFigures {
            from,
            tip_on_platform: None,
            previous: None,
            origin: None,
            span: 0.0,
            load: [0.0; 2],
            tip: [0.0; 2],
            line_speed: 0.0,
            reel: 0.0,
            current: 0.0,
            observed: 0.0,
            previous_t: None,
            held,
            tip_start: None,
            tip_deviation: 0.0,
            previous_deviation: None,
            at_stop: 0.0,
        }
    }

    /// Takes the tip's earth-frame position `tip` at `t` and whether an actuator is at a
    /// stop there; returns the duration since the previous instant \[s\].
    fn add_tip(&mut self, t: f64, tip: &nalgebra::Vector3<f64>, stopped: bool) -> f64 {
        let dt = self.previous_t.map_or(0.0, |t0| t - t0);
        self.previous_t = Some(t);
        self.observed += dt;
        let (Some(held), start) = (self.held, *self.tip_start.get_or_insert(*tip)) else { return dt };
        self.at_stop += if stopped { dt } else { 0.0 };
        if t < self.from {
            return dt;
        }
        let d2: f64 = (0..3).filter(|&a| held[a]).map(|a| (tip[a] - start[a]).powi(2)).sum();
        if let Some((t0, d0)) = self.previous_deviation {
            self.tip_deviation += (t - t0) * (d0 + d2) / 2.0;
        }
        self.previous_deviation = Some((t, d2));
        dt
    }

    /// The RMS of the tip's distance from its first point over the held axes \[m\].
    fn tip_rms(&self) -> Option<f64> {
        let span = self.previous_deviation?.0 - self.from.max(0.0);
        (self.held.is_some() && span > 0.0).then(|| (self.tip_deviation / span).sqrt())
    }

    /// Takes the hoist at `t` (after [`CompensationFigures::add_tip`] there): the
    /// load's height and the platform's at the tip, the winch's limits, from the
    /// duration `dt` since the previous instant.
    fn add(&mut self, t: f64, dt: f64, load_z: f64, platform_z: f64, h: &crate::sim::hoist::HoistObservation) {
        let requested = h.requested_set_point;
        self.line_speed += if requested.abs() > 1.0 { dt } else { 0.0 };
        self.reel += if (h.set_point - requested.clamp(-1.0, 1.0)).abs() > 1e-12 { dt } else { 0.0 };
        self.current += if h.current_limited { dt } else { 0.0 };
        if t < self.from {
            return;
        }
        let (l0, t0) = *self.origin.get_or_insert((load_z, platform_z));
        let (load, tip) = (load_z - l0, platform_z - t0);
        if let Some((tp, lp, tpz)) = self.previous {
            let h = t - tp;
            self.span += h;
            self.load[0] += h * (lp + load) / 2.0;
            self.load[1] += h * (lp * lp + load * load) / 2.0;
            self.tip[0] += h * (tpz + tip) / 2.0;
            self.tip[1] += h * (tpz * tpz + tip * tip) / 2.0;
        }
        self.previous = Some((t, load, tip));
    }

    /// The standard deviations of the load's height and the platform's at the tip \[m\].
    fn spreads(&self) -> Option<(f64, f64)> {
        (self.span > 0.0).then(|| {
            let sd = |[m1, m2]: [f64; 2]| (m2 / self.span - (m1 / self.span).powi(2)).max(0.0).sqrt();
            (sd(self.load), sd(self.tip))
        })
    }

    /// The compensation ratio: the load's spread over the platform's at the tip (with
    /// the load on the wire).
    fn ratio(&self) -> Option<f64> {
        self.spreads().and_then(|(load, tip)| (tip > 0.0).then_some(load / tip))
    }
}

/// The splash zone's figures (a load body in the water, DNV-RP-H103 §4.4): the wire's
/// lowest and highest tension against the load's submerged weight and its weight in air.
struct SplashFigures {
    /// (m0 − ρV) g \[N\].
    submerged_weight: f64,
    /// m0 g \[N\].
    weight: f64,
    min_tension: f64,
    peak_tension: f64,
}

impl SplashFigures {
    /// DNV's slack criterion: the tension never below 10 % of the submerged weight.
    fn slack_criterion_met(&self) -> bool {
        self.min_tension >= 0.1 * self.submerged_weight
    }

    /// The peak dynamic tension factor: the peak tension over the weight in air.
    fn dynamic_factor(&self) -> f64 {
        self.peak_tension / self.weight
    }
}

/// A run's key figures, as numbers (what the summary line prints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figures {
    /// Simulated time \[s\].
    pub simulated: f64,
    /// Travel time to the scenario's stop switch \[s\] (`None`: no stop switch, or not
    /// reached).
    pub travel: Option<f64>,
    /// Peak motor current of the lower, upper and slew motor \[A\] (magnitude).
    pub peak_currents: [f64; 3],
    /// RMS tracking error after the first period of the first position controller
    /// (the winch's on the load's height if the crane has none) \[m\].
    pub rms_tracking_error: Option<f64>,
    /// Peak wire tension \[N\] (with the load on the wire).
    pub peak_tension: Option<f64>,
    /// At sea with the load on the wire: the standard deviation of the load's height in
    /// the earth frame over the platform's at the tip's starting point, over the run's
    /// second half \[1\].
    pub compensation_ratio: Option<f64>,
    /// With heave compensation, the time the winch's line-speed limit bound \[s\].
    pub line_speed_limited: Option<f64>,
    /// With the arms compensating: the RMS of the tip's distance from its earth-fixed
    /// start point over the held axes, over the run's second half \[m\].
    pub tip_hold_rms: Option<f64>,
}

/// The RMS of the winch's tracking error from `from` on (trapezoidal in time).
struct LoadTracking {
    from: f64,
    previous: Option<(f64, f64)>,
    sum: f64,
    span: f64,
}

impl LoadTracking {
    /// The RMS so far, once some time has been taken.
    fn rms(&self) -> Option<f64> {
        (self.span > 0.0).then(|| (self.sum / self.span).sqrt())
    }
}

impl<'a> Summary<'a> {
    /// An empty summary of `scenario`.
    pub fn new(scenario: &'a Scenario) -> Self {
        let tracking = scenario
            .motors
            .iter()
            .enumerate()
            .filter_map(|(d, plan)| match plan {
                MotorPlan::Track { quantity, reference, .. } => Some((
                    quantity.name().replace('_', "-"),
                    TrackingError::new(d, reference.start() + reference.period()),
                )),
                _ => None,
            })
            .collect();
        Summary {
            scenario,
            peaks: PEAKS.map(|n| (output(n), 0.0)),
            tracking,
            travel: scenario.stop_at.map(Travel::new),
            hoist: scenario.hoist.as_ref().map(|h| HoistFigures {
                peak_tension: 0.0,
                peak_current: 0.0,
                start_z: None,
                fall: 0.0,
                lift: 0.0,
                tracking: h.command.position.map(|p| LoadTracking {
                    from: p.reference.start() + p.reference.period(),
                    previous: None,
                    sum: 0.0,
                    span: 0.0,
                }),
            }),
            compensation: scenario
                .sea
                .as_ref()
                .filter(|sea| sea.compensation.is_some())
                .map(|sea| CompensationFigures::new(scenario.duration / 2.0, sea.arms.map(|a| a.axes))),
            splash: scenario.sea.as_ref().zip(scenario.hoist.as_ref().and_then(|h| h.body)).map(|(sea, plan)| {
                let body = plan.body;
                let density = if body.density.is_nan() { sea.vessel.water_density } else { body.density };
                let g = crate::spec::Configuration::from_name(&scenario.configuration)
                    .map_or(9.81, |c| c.info().values[crate::spec::param().g]);
                SplashFigures {
                    submerged_weight: (scenario.load - density * body.shape.volume()) * g,
                    weight: scenario.load * g,
                    min_tension: f64::INFINITY,
                    peak_tension: 0.0,
                }
            }),
            rows: 0,
            span: None,
        }
    }

    /// The simulated time so far \[s\].
    fn simulated(&self) -> f64 {
        self.span.map_or(0.0, |(a, b)| b - a)
    }

    /// Counts a row of the run's CSV (the samples the summary line gives).
    pub fn row(&mut self) {
        self.rows += 1;
    }

    /// Takes the next solver instant (the peaks and RMS errors come from these, not
    /// from the rows of an output interval).
    pub fn add(&mut self, s: &Sample) {
        for (q, peak) in &mut self.peaks {
            *peak = f64::max(*peak, q.value(s).abs());
        }
        for (_, t) in &mut self.tracking {
            t.add(s);
        }
        if let Some(t) = &mut self.travel {
            t.add(s);
        }
        if let Some(c) = &mut self.compensation {
            let stopped = s.observation.stops.iter().any(|s| s.at_lower_stop || s.at_upper_stop);
            let dt = c.add_tip(s.t, &s.observation.tip, stopped);
            if let (Some(h), Some(b)) = (&s.observation.hoist, &s.observation.base) {
                let r = *c.tip_on_platform.get_or_insert(b.tip_in_platform);
                let attitude = crate::sim::crane::euler_zyx(b.eta[3], b.eta[4], b.eta[5]);
                let carried = b.eta[2] + (attitude * r).z;
                c.add(s.t, dt, h.load_position.z, carried, h);
            }
        }
        if let (Some(f), Some(h)) = (&mut self.splash, &s.observation.hoist) {
            f.min_tension = f.min_tension.min(h.tension);
            f.peak_tension = f.peak_tension.max(h.tension);
        }
        if let (Some(f), Some(h)) = (&mut self.hoist, &s.observation.hoist) {
            f.peak_tension = f.peak_tension.max(h.tension);
            f.peak_current = f.peak_current.max(h.current.abs());
            let z0 = *f.start_z.get_or_insert(h.load_position.z);
            f.fall = f.fall.max(z0 - h.load_position.z);
            f.lift = f.lift.max(h.load_position.z - z0);
            if let Some(k) = &mut f.tracking {
                let e = h.tracking_error;
                if s.t >= k.from {
                    if let Some((t0, e0)) = k.previous {
                        k.sum += (s.t - t0) * (e0 * e0 + e * e) / 2.0;
                        k.span += s.t - t0;
                    }
                    k.previous = Some((s.t, e));
                }
            }
        }
        self.span = Some((self.span.map_or(s.t, |(a, _)| a), s.t));
    }

    /// The key figures so far.
    pub fn figures(&self) -> Figures {
        let p = self.peaks.map(|(_, v)| v);
        let crane_tracking = self.tracking.iter().find_map(|(_, t)| t.value());
        let load_tracking = self.hoist.as_ref().and_then(|f| f.tracking.as_ref().and_then(LoadTracking::rms));
        Figures {
            simulated: self.simulated(),
            travel: self.travel.as_ref().and_then(Travel::time),
            peak_currents: [p[3], p[4], p[5]],
            rms_tracking_error: crane_tracking.or(load_tracking),
            peak_tension: self.hoist.as_ref().map(|f| f.peak_tension),
            compensation_ratio: self.compensation.as_ref().and_then(CompensationFigures::ratio),
            line_speed_limited: self.compensation.as_ref().filter(|_| self.compensating()).map(|c| c.line_speed),
            tip_hold_rms: self.compensation.as_ref().and_then(CompensationFigures::tip_rms),
        }
    }

    /// Whether the run's winch compensates the platform's heave.
    fn compensating(&self) -> bool {
        self.scenario.hoist.as_ref().is_some_and(|h| h.command.compensation)
    }

    /// The summary's figures as a manifest lists them, SI with their units: the
    /// simulated time and the samples, the travel time, each RMS tracking error, the
    /// hoist's peak tension, fall and winch current, and the peaks (named after their
    /// output columns).
    pub fn manifest_figures(&self) -> Vec<crate::io::manifest::Figure> {
        let figure = |name: &str, value: f64, unit: &str| crate::io::manifest::Figure {
            name: name.into(),
            value,
            unit: unit.into(),
        };
        let mut out = vec![figure("simulated_time", self.simulated(), "s"), figure("samples", self.rows as f64, "1")];
        if let Some(t) = self.travel.as_ref().and_then(Travel::time) {
            out.push(figure("travel_time", t, "s"));
        }
        for (name, t) in &self.tracking {
            if let Some(rms) = t.value() {
                out.push(figure(&format!("rms_tracking_error_{}", name.replace('-', "_")), rms, "m"));
            }
        }
        if let Some(f) = &self.hoist {
            if let Some(rms) = f.tracking.as_ref().and_then(LoadTracking::rms) {
                out.push(figure("rms_tracking_error_load_z", rms, "m"));
            }
            out.push(figure("peak_wire_tension", f.peak_tension, "N"));
            out.push(figure("load_fall", f.fall, "m"));
            out.push(figure("load_lift", f.lift, "m"));
            out.push(figure("peak_winch_motor_current", f.peak_current, "A"));
        }
        if let Some(c) = &self.compensation {
            if let (Some((load, tip)), Some(ratio)) = (c.spreads(), c.ratio()) {
                out.push(figure("load_z_spread", load, "m"));
                out.push(figure("platform_z_spread_at_tip", tip, "m"));
                out.push(figure("compensation_ratio", ratio, "1"));
            }
            if let Some(rms) = c.tip_rms() {
                out.push(figure("tip_hold_rms", rms, "m"));
                out.push(figure("arms_at_stop_time", c.at_stop, "s"));
            }
            if self.compensating() {
                out.push(figure("line_speed_limited_time", c.line_speed, "s"));
                out.push(figure("reel_limited_time", c.reel, "s"));
                out.push(figure("current_limited_time", c.current, "s"));
            }
        }
        if let Some(f) = self.splash.as_ref().filter(|f| f.min_tension.is_finite()) {
            out.push(figure("submerged_weight", f.submerged_weight, "N"));
            out.push(figure("min_wire_tension", f.min_tension, "N"));
            out.push(figure("slack_criterion_met", f64::from(u8::from(f.slack_criterion_met())), "1"));
            out.push(figure("dynamic_tension_factor", f.dynamic_factor(), "1"));
        }
        for (q, peak) in &self.peaks {
            out.push(figure(&format!("peak_{}", q.name), *peak, q.unit));
        }
        out
    }

    /// The summary line of a run that took `wall_seconds`.
    pub fn line(&self, wall_seconds: f64) -> String {
        let simulated = self.simulated();
        let mut line = format!(
            "{}: simulated {simulated:.3} s in {wall_seconds:.4} s ({:.0}x real time), {} samples",
            self.scenario.name,
            simulated / wall_seconds.max(1e-12),
            self.rows
        );
        if let (Some(stop), Some(travel)) = (self.scenario.stop_at, &self.travel) {
            match (travel.time(), travel.tripped) {
                (Some(t), _) => line.push_str(&format!("; travel {t:.3} s")),
                (None, Some((t, moved))) => line.push_str(&format!(
                    "; {} tripped at {t:.3} s after {:.2} mm of travel (no travel time: it starts at 0.5 mm)",
                    stop.name(),
                    moved * 1e3
                )),
                (None, None) => line.push_str(&format!("; {} was not reached", stop.name())),
            }
        }
        for (name, t) in &self.tracking {
            if let Some(rms) = t.value() {
                line.push_str(&format!("; RMS {name} error after the first period {:.1} mm", rms * 1e3));
            }
        }
        if let Some(f) = &self.hoist {
            if let Some(rms) = f.tracking.as_ref().and_then(LoadTracking::rms) {
                line.push_str(&format!("; RMS load-z error after the first period {:.1} mm", rms * 1e3));
            }
            line.push_str(&format!(
                "; peak wire tension {:.1} N; load fell up to {:.1} mm below its start and rose up to {:.1} mm above it; peak winch current {:.2} A",
                f.peak_tension,
                f.fall * 1e3,
                f.lift * 1e3,
                f.peak_current
            ));
        }
        if let Some(c) = &self.compensation {
            if let Some(ratio) = c.ratio() {
                line.push_str(&format!(
                    "; compensation ratio {ratio:.3} (the load's earth-z standard deviation over the platform's at the tip after {:.1} s)",
                    c.from
                ));
            }
            if let Some(rms) = c.tip_rms() {
                line.push_str(&format!(
                    "; the arms held the tip within {:.1} mm RMS of its earth-fixed point after {:.1} s",
                    rms * 1e3,
                    c.from
                ));
                if c.at_stop > 0.0 {
                    line.push_str(&format!(
                        "; an actuator stood at a stop for {:.2} s ({:.1} % of the run): the arms could not follow",
                        c.at_stop,
                        100.0 * c.at_stop / c.observed.max(1e-12)
                    ));
                }
            }
            if self.compensating() {
                for (what, time) in [("line-speed", c.line_speed), ("reel", c.reel), ("current", c.current)] {
                    if time > 0.0 {
                        line.push_str(&format!(
                            "; the winch's {what} limit bound for {time:.2} s ({:.1} % of the run)",
                            100.0 * time / c.observed.max(1e-12)
                        ));
                    }
                }
            }
        }
        if let Some(f) = self.splash.as_ref().filter(|f| f.min_tension.is_finite()) {
            line.push_str(&format!(
                "; DNV's slack criterion {}: the lowest tension {:.1} N is {:.0} % of the submerged weight {:.1} N (at least 10 %); \
                 peak dynamic tension factor {:.2} (peak tension over the weight in air)",
                if f.slack_criterion_met() { "met" } else { "NOT met" },
                f.min_tension,
                100.0 * f.min_tension / f.submerged_weight,
                f.submerged_weight,
                f.dynamic_factor()
            ));
        }
        let p = self.peaks.map(|(_, v)| v);
        line.push_str(&format!(
            "; peak accelerations lower/upper arm {:.1}/{:.1} deg/s^2; peak slew rate {:.1} deg/s; peak currents {:.2}/{:.2}/{:.2} A",
            p[0].to_degrees(),
            p[1].to_degrees(),
            p[2].to_degrees(),
            p[3],
            p[4],
            p[5],
        ));
        line
    }
}

/// The one-line summary of a finished run.
pub fn summary(scenario: &Scenario, run: &Run) -> String {
    let mut s = Summary::new(scenario);
    run.samples.iter().for_each(|x| {
        s.add(x);
        s.row();
    });
    s.line(run.wall_seconds)
}
