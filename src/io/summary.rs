//! The one-line summary of a run: simulated and wall time, real-time factor and the
//! scenario's key figures (travel time, RMS tracking error, peaks read through the output
//! table, [`crate::io::outputs`]), accumulated sample by sample so a streamed run needs
//! no samples kept.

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
    samples: usize,
    span: Option<(f64, f64)>,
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
            samples: 0,
            span: None,
        }
    }

    /// Takes the next sample.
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
        self.samples += 1;
        self.span = Some((self.span.map_or(s.t, |(a, _)| a), s.t));
    }

    /// The summary line of a run that took `wall_seconds`.
    pub fn line(&self, wall_seconds: f64) -> String {
        let simulated = self.span.map_or(0.0, |(a, b)| b - a);
        let mut line = format!(
            "{}: simulated {simulated:.3} s in {wall_seconds:.4} s ({:.0}x real time), {} samples",
            self.scenario.name,
            simulated / wall_seconds.max(1e-12),
            self.samples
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
    run.samples.iter().for_each(|x| s.add(x));
    s.line(run.wall_seconds)
}
