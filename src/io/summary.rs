//! The one-line summary of a run: simulated and wall time, real-time factor and the
//! scenario's key figures (travel time, RMS tracking error, peaks), the peaks read
//! through the output table ([`crate::io::outputs`]).

use crate::io::outputs::output;
use crate::scenario::run::{rms_tracking_error, stop_reached, travel_time, Run};
use crate::scenario::{MotorPlan, Scenario};

/// The one-line summary of a run: simulated and wall time, real-time factor and the
/// scenario's key figures (travel time, RMS tracking error, peaks).
pub fn summary(scenario: &Scenario, run: &Run) -> String {
    let simulated = run.simulated_seconds();
    let mut line = format!(
        "{}: simulated {simulated:.3} s in {:.4} s of integration ({:.0}x real time), {} samples",
        scenario.name,
        run.wall_seconds,
        simulated / run.wall_seconds.max(1e-12),
        run.samples.len()
    );
    let peak = |name: &str| {
        let q = output(name);
        run.samples.iter().map(|s| q.value(s).abs()).fold(0.0, f64::max)
    };
    if let Some(stop) = scenario.stop_at {
        let tripped = run.samples.iter().find(|s| stop_reached(&s.observation, stop));
        match (travel_time(run, stop), tripped) {
            (Some(travel), _) => line.push_str(&format!("; travel {travel:.3} s")),
            (None, Some(s)) => {
                let first = run.samples.first().map_or(0.0, |f| f.observation.link_lengths[stop.link]);
                let moved = (s.observation.link_lengths[stop.link] - first).abs();
                line.push_str(&format!(
                    "; {} tripped at {:.3} s after {:.2} mm of travel (no travel time: it starts at 0.5 mm)",
                    stop.name(),
                    s.t,
                    moved * 1e3
                ));
            }
            (None, None) => line.push_str(&format!("; {} was not reached", stop.name())),
        }
    }
    for (d, plan) in scenario.motors.iter().enumerate() {
        if let MotorPlan::Track { quantity, reference, .. } = plan {
            let from = reference.start() + reference.period();
            if let Some(rms) = rms_tracking_error(run, d, from) {
                line.push_str(&format!(
                    "; RMS {} error after the first period {:.1} mm",
                    quantity.name().replace('_', "-"),
                    rms * 1e3
                ));
            }
        }
    }
    line.push_str(&format!(
        "; peak accelerations lower/upper arm {:.1}/{:.1} deg/s^2; peak slew rate {:.1} deg/s; peak currents {:.2}/{:.2}/{:.2} A",
        peak("theta2_ddot_rad_s2").to_degrees(),
        peak("theta3_ddot_rad_s2").to_degrees(),
        peak("theta1_dot_rad_s").to_degrees(),
        peak("lower_motor_current_A"),
        peak("upper_motor_current_A"),
        peak("slew_motor_current_A"),
    ));
    line
}
