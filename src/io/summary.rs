//! The one-line summary of a run: simulated and wall time, real-time factor and the
//! scenario's key figures (travel time, RMS tracking error, peaks), the peaks read
//! through the output table ([`crate::io::outputs`]).

use crate::io::outputs::output;
use crate::scenario::run::{rms_tracking_error, travel_time, Run};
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
        match travel_time(run, stop) {
            Some(travel) => line.push_str(&format!("; travel {travel:.3} s")),
            None => line.push_str("; the stop was not reached"),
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
