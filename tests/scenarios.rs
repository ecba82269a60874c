//! The scenarios beyond the lab tests' travel times: the adaptive solver against the
//! fixed-step reference on lab test 1, the wave-following bound, the lift and pendulum
//! runs, parameters overridden by name, and a recorded joystick session through the
//! lab program of appendix F.

use knuckle::control::joystick::{parse_recording, Channel};
use knuckle::scenario::run::{rms_tracking_error, run, travel_time};
use knuckle::scenario::{Scenario, StopAt};
use knuckle::sim::integrator::Rk4;
use knuckle::sim::solver::Method;
use knuckle::sim::{Crane, CraneState};
use knuckle::specs::knuckle_boom;

#[test]
fn adaptive_and_fixed_step_solutions_of_lab_test_1_agree() {
    let s = Scenario::built_in("lab-test-1").unwrap();
    let model = s.model(None, &[]).unwrap();
    let adaptive = run(&s, &model).unwrap();
    // The same on the other implicit method (`[solver] method = "esdirk34"`).
    let mut on_esdirk = s.clone();
    on_esdirk.solver.method = Some(Method::Esdirk34);
    assert_eq!(on_esdirk.tolerances().method, Method::Esdirk34);
    let esdirk = run(&on_esdirk, &model).unwrap();
    // RK4 at 1 µs: inside its stability limit for the current limiter's loop.
    let mut crane = Crane::new(&model, s.commands(&model).unwrap());
    let x0 = knuckle::scenario::run::initial_state(&s, &model);
    let mut reference: Vec<(f64, f64)> = Vec::new();
    let mut stopped_at = None;
    Rk4 { step: 1e-6 }
        .integrate_hybrid_dyn(&mut crane, 0.0, x0.as_slice(), s.duration, |crane, t, x| {
            if reference.last().is_none_or(|(last, _)| t - last >= 1e-3) {
                reference.push((t, x.q()[1]));
            }
            let at_stop = crane.discrete_state().modes.is_some_and(|m| m[0].at_upper_stop);
            if at_stop {
                stopped_at = Some(t);
            }
            !at_stop
        })
        .unwrap();
    let stop_rk4 = stopped_at.expect("RK4 reached the upper stop");
    for (method, result) in [("BDF", &adaptive), ("ESDIRK34", &esdirk)] {
        let stop_adaptive = result.samples.last().unwrap().t;
        // θ2 of the adaptive run, linearly interpolated at the reference's times.
        let mut max_diff: f64 = 0.0;
        let samples = &result.samples;
        for &(t, theta2) in &reference {
            let i = samples.partition_point(|s| s.t < t).clamp(1, samples.len() - 1);
            let (a, b) = (&samples[i - 1], &samples[i]);
            if t > b.t {
                continue;
            }
            let w = if b.t > a.t { (t - a.t) / (b.t - a.t) } else { 0.0 };
            let interpolated = a.observation.q[1] * (1.0 - w) + b.observation.q[1] * w;
            max_diff = max_diff.max((interpolated - theta2).abs());
        }
        eprintln!(
            "lab test 1 on {method}: max |dtheta2| {:.2e} deg; upper stop at {stop_adaptive:.6} s (adaptive) and {stop_rk4:.6} s (RK4)",
            max_diff.to_degrees()
        );
        assert!(max_diff.to_degrees() < 0.05, "{method}: max |dtheta2| = {} deg", max_diff.to_degrees());
        assert!((stop_adaptive - stop_rk4).abs() < 1e-3, "{method}: {stop_adaptive} s vs {stop_rk4} s");
    }
}

#[test]
fn the_tip_follows_the_wave_within_the_bound_the_drive_allows() {
    // Eq. 5.7: z0 + 0.1 cos(2πt/2.8) m, peak rate 0.1·2π/2.8 = 0.224 m/s.
    let s = Scenario::built_in("wave-follow-upper").unwrap();
    let model = s.model(None, &[]).unwrap();
    let (amplitude, period, start) = (0.1, 2.8, 1.0);
    let peak_rate = amplitude * 2.0 * std::f64::consts::PI / period;
    // The drive's limit at the start pose: the tip's vertical speed with the upper motor
    // at its no-load speed on the 36 V supply, through gearbox (UAGR), lead (TSL) and
    // the kinematics (dz/dθ3 over dℓ2/dθ3).
    let mut k = knuckle_boom::Output::default();
    knuckle_boom::parametric::evaluate(
        &nalgebra::Vector3::from(s.initial_pose),
        model.parameters.as_slice().try_into().unwrap(),
        &mut k,
    )
    .unwrap();
    let tip = knuckle_boom::SPEC.point_index("tip").unwrap();
    let link_rate = 158.0 * 36.0 / 60.0 / model.get("UAGR").unwrap() * model.get("TSL").unwrap();
    let free_tip_rate = link_rate * (k.point_jacobians[tip][(2, 2)] / k.link_length_gradients[(1, 2)]).abs();
    eprintln!("wave: peak reference rate {peak_rate:.3} m/s, free tip rate of the drive {free_tip_rate:.3} m/s");
    // The drive is faster than the wave, so whenever the error exceeds 1/K the
    // proportional part alone asks for full speed, which outruns the reference and
    // closes the error again: the error stays of the order of 1/K = 10 mm (K = 100 /m).
    assert!(free_tip_rate > peak_rate, "the drive cannot follow the wave at all");
    let bound = 1.0 / knuckle::control::position::PositionGains::DEFAULT.gain;
    let result = run(&s, &model).unwrap();
    let rms = rms_tracking_error(&result, 1, start + period).unwrap();
    let peak = result
        .samples
        .iter()
        .filter(|x| x.t >= start + period)
        .map(|x| x.observation.tracking_errors[1].abs())
        .fold(0.0, f64::max);
    eprintln!("wave: RMS tracking error {:.2} mm, peak {:.2} mm, bound {:.0} mm", rms * 1e3, peak * 1e3, bound * 1e3);
    assert!(rms < bound, "RMS {rms} m");
    // The reference really is eq. 5.7 around the start height.
    let last = result.samples.last().unwrap();
    let z0 = result.samples[0].observation.tip.z - amplitude;
    let want = z0 + amplitude * (2.0 * std::f64::consts::PI * (last.t - start) / period).cos();
    assert!((last.observation.references[1] - want).abs() < 1e-12);
    // θ2 is held at 80° by the idle lower drive.
    let theta2 = result.samples.iter().map(|x| (x.observation.q[1].to_degrees() - 80.0).abs()).fold(0.0, f64::max);
    assert!(theta2 < 0.05, "theta2 moved by {theta2} deg");
}

#[test]
fn the_long_arm_lifts_and_the_base_follows_the_pendulum() {
    // Fig. 5.40: the dual lower actuator lifts from the lower to the upper stop; each
    // actuator's free speed gives 36.4 mm/s over the 236.5 mm stroke, 6.5 s.
    let s = Scenario::built_in("lower-arm-lift").unwrap();
    let result = run(&s, &s.model(None, &[]).unwrap()).unwrap();
    let travel = travel_time(&result, StopAt { link: 0, upper: true }).unwrap();
    eprintln!("lower-arm-lift: travel {travel:.3} s");
    assert!((6.5..7.5).contains(&travel), "travel {travel} s");
    // Eq. 5.11: the pendulum's horizontal motion, 0.174 m amplitude. The slew drive
    // saturates (its speed limit is below the pendulum's peak 0.55 m/s at this radius),
    // so the tip follows with a lag: report it and check it moves the right way.
    let s = Scenario::built_in("pendulum-follow").unwrap();
    let result = run(&s, &s.model(None, &[]).unwrap()).unwrap();
    let rms = rms_tracking_error(&result, 2, 1.0 + 2.006).unwrap();
    let swing = result.samples.iter().map(|x| x.observation.tip.x.abs()).fold(0.0, f64::max);
    eprintln!("pendulum-follow: RMS tip-x error {:.1} mm, peak |tip x| {:.0} mm", rms * 1e3, swing * 1e3);
    assert!(swing > 0.1 && rms < 0.174 / 2f64.sqrt(), "swing {swing} m, RMS {rms} m");
    // The reference is eq. 5.11 (with L = 1 m) around the tip's initial x, from 1 s.
    let x0 = result.samples[0].observation.tip.x;
    for sample in result.samples.iter().step_by(97) {
        let tau = (sample.t - 1.0).max(0.0);
        let want = x0 + (10f64.to_radians() * (9.81f64.sqrt() * tau).sin()).sin();
        assert!((sample.observation.references[2] - want).abs() < 1e-12, "at {} s", sample.t);
    }
}

#[test]
fn drive_parameters_are_overridden_by_name() {
    // A 4 A current limit (table 4.1's C_Limit) on lab test 1: the motor current stays
    // near 4 A and the lower arm accelerates more slowly; the travel is unchanged within
    // its speed-limited part but starts later.
    let s = Scenario::built_in("lab-test-1").unwrap();
    let base = run(&s, &s.model(None, &[]).unwrap()).unwrap();
    let limited = run(&s, &s.model(None, &[("C_Limit".into(), 4.0)]).unwrap()).unwrap();
    let peak = |r: &knuckle::scenario::run::Run| {
        r.samples.iter().filter(|x| x.t > 1.1).map(|x| x.observation.currents[0].abs()).fold(0.0, f64::max)
    };
    eprintln!("peak current after the start: {:.2} A (7.1 A limit), {:.2} A (4 A limit)", peak(&base), peak(&limited));
    assert!(peak(&limited) < 4.0 * 1.1 && peak(&base) > 6.0);
    // The spec's and the drive table's names are one namespace; unknown names are errors.
    assert!(s.model(None, &[("C_Limt".into(), 4.0)]).unwrap_err().message.contains("`C_Limit`"));
    assert!(s.model(None, &[("RE50TR".into(), 0.0)]).unwrap_err().message.contains("RE50TR"));
}

#[test]
fn the_lab_program_maps_joystick_counts_as_appendix_f_does() {
    // F.2: dead zone 15400-19000; outside it Corr = 2·counts − 34405; A1, A2 negated.
    assert_eq!(Channel::A1.set_point(17000.0), 0.0);
    assert!((Channel::A1.set_point(30000.0) - (-25595.0 / 32767.0)).abs() < 1e-15);
    assert!((Channel::B1.set_point(30000.0) - (25595.0 / 32767.0)).abs() < 1e-15);
    assert!((Channel::A1.set_point(5000.0) - (24405.0 / 32767.0)).abs() < 1e-15);
    // A2 reads 20 counts high: 18990 leaves the dead zone.
    assert!((Channel::A2.set_point(18990.0) - (-3615.0 / 32767.0)).abs() < 1e-15);
    assert_eq!(Channel::A1.set_point(18990.0), 0.0);
    // Stop logic: at the lower stop, only counts below 16400 (extension) pass.
    assert!(Channel::A1.stopped(17000.0, true, false) && !Channel::A1.stopped(5000.0, true, false));
    assert!(Channel::A2.stopped(17000.0, false, true) && !Channel::A2.stopped(30000.0, false, true));
    assert!(!Channel::B1.stopped(30000.0, true, true));
    // Malformed recordings name the line.
    let err = parse_recording("time_s,A1_counts,A2_counts,B1_counts\n0,17000,17000,17000\n0,1,2,3\n", "s.csv");
    assert_eq!(err.unwrap_err().to_string(), "s.csv:3: time 0 s does not increase");
    let err = parse_recording("time_s,A1_counts,A2_counts,B1_counts\n0,17000,70000,17000\n", "s.csv");
    assert!(err.unwrap_err().to_string().starts_with("s.csv:2: A2_counts = 70000"));
    // Blank lines are skipped and counted; fields are trimmed.
    let text = "time_s, A1_counts ,A2_counts,B1_counts\n\n0, 17000,17000,17000\n\n0,1,2,3\n";
    assert_eq!(parse_recording(text, "s.csv").unwrap_err().to_string(), "s.csv:5: time 0 s does not increase");
    let err = parse_recording("time_s,A1_counts,A2_counts,B1_counts\n0,1,2\n", "s.csv").unwrap_err();
    assert_eq!(err.to_string(), "s.csv:2: expected 4 values, found 3");
    let err = parse_recording("time_s,A1_counts,A2_counts,B1_counts\n0,1,x,3\n", "s.csv").unwrap_err();
    assert_eq!(err.to_string(), "s.csv:2: `0,1,x,3` is not 4 numbers");
}

#[test]
fn a_recorded_joystick_session_drives_the_model() {
    // 1.5 s centred, then A1 pushed to 5000 counts (+74.5 % extension) until 5 s, then
    // released: the lower actuator runs at about 74.5 % of its free speed, then stops.
    let tmp = tempfile::Builder::new().prefix("knuckle-joystick").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let mut csv = String::from("time_s,A1_counts,A2_counts,B1_counts\n");
    for i in 0..=70 {
        let t = i as f64 * 0.1;
        let a1 = if (1.5..5.0).contains(&t) { 5000 } else { 17200 };
        csv.push_str(&format!("{t:.1},{a1},17180,17200\n"));
    }
    std::fs::write(dir.join("session.csv"), csv).unwrap();
    let scenario = r#"
name = "session"
description = "a recorded joystick session"
configuration = "short"
load_kg = 16.0
duration_s = 7.0
joystick_file = "session.csv"
[initial_pose]
theta1_deg = 0.0
theta2_deg = 45.0
theta3_deg = -45.0
[lower]
kind = "joystick"
[upper]
kind = "joystick"
[slew]
kind = "joystick"
"#;
    std::fs::write(dir.join("session.toml"), scenario).unwrap();
    // A missing recording is an error at the joystick_file line, before anything runs.
    std::fs::write(dir.join("missing.toml"), scenario.replace("session.csv", "nosuch.csv")).unwrap();
    let missing = Scenario::read(&dir.join("missing.toml")).unwrap();
    let err = missing.commands(&missing.model(None, &[]).unwrap()).unwrap_err().to_string();
    assert!(err.contains("missing.toml:7: cannot read") && err.contains("nosuch.csv"), "{err}");
    let s = Scenario::read(&dir.join("session.toml")).unwrap();
    let model = s.model(None, &[]).unwrap();
    let result = run(&s, &model).unwrap();
    let at = |t: f64| result.samples.iter().find(|x| x.t >= t).unwrap().observation;
    let free = 158.0 * 36.0 / 60.0 / model.get("LAGR").unwrap() * model.get("TSL").unwrap();
    let rate = at(4.0).link_rates[0];
    eprintln!("joystick: lower actuator at {:.1} % of its free speed", 100.0 * rate / free);
    // The speed controller's integral makes the motor run at the set-point exactly.
    assert!((rate / free - 24405.0 / 32767.0).abs() < 0.01, "rate {rate} m/s of {free} m/s");
    assert!(at(1.4).link_rates[0].abs() < 1e-4 && at(6.5).link_rates[0].abs() < 1e-3);
    assert!(at(6.5).q[0].abs() < 1e-6 && (at(6.5).q[2] - s.initial_pose[2]).abs() < 1e-3);
}

#[test]
fn the_fourth_joystick_channel_drives_the_winch() {
    // The hoist scenario's pulse from the recording's B2 channel instead: 5000 counts
    // (Corr = 2·5000 − 34405, not negated: −74.5 %, hauling in) from 1 s to 5.3 s.
    let tmp = tempfile::Builder::new().prefix("knuckle-winch-joystick").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let mut csv = String::from("time_s,A1_counts,A2_counts,B1_counts,B2_counts\n");
    for i in 0..=80 {
        let t = i as f64 * 0.1;
        let b2 = if (1.0..5.3).contains(&(t + 1e-9)) { 5000 } else { 17200 };
        csv.push_str(&format!("{t:.1},17200,17180,17200,{b2}\n"));
    }
    std::fs::write(dir.join("session.csv"), &csv).unwrap();
    // Both runs recorded at the same instants (every 10 ms), so that they compare there.
    let hoist = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/hoist.toml"))
        .unwrap()
        .replace("name = \"hoist\"", "name = \"hoist\"\noutput_interval_s = 0.01");
    let scenario = hoist
        .replace("name = \"hoist\"", "name = \"winch-joystick\"\njoystick_file = \"session.csv\"")
        .replace("kind = \"pulse\"\nvalue = -1.0\nstart_s = 1.0\nend_s = 5.3", "kind = \"joystick\"");
    assert!(scenario.contains("kind = \"joystick\""));
    std::fs::write(dir.join("winch.toml"), &scenario).unwrap();
    let s = Scenario::read(&dir.join("winch.toml")).unwrap();
    let result = run(&s, &s.model(None, &[]).unwrap()).unwrap();
    let at = |t: f64| result.samples.iter().find(|x| x.t >= t).unwrap().observation.hoist.unwrap();
    let set_point = (2.0 * 5000.0 - 34405.0) / 32767.0;
    assert!((at(4.0).set_point - set_point).abs() < 1e-12 && at(0.5).set_point == 0.0);
    // The speed loop runs the EC60 towards the set-point times MaxRpm (179 rpm/V · 24 V);
    // the brake controller's derivative term drags while it accelerates (docs/physics.md), so
    // it is still 1.5 % short at 4 s.
    let want = set_point * 179.0 * 24.0 * std::f64::consts::PI / 30.0;
    assert!((at(4.0).motor_speed - want).abs() <= 0.03 * want.abs(), "{} vs {want} rad/s", at(4.0).motor_speed);
    // The same run as the hoist scenario with that pulse value: the same wire hauled in.
    let pulse = hoist.replace("value = -1.0", &format!("value = {set_point}"));
    std::fs::write(dir.join("pulse.toml"), pulse).unwrap();
    let p = Scenario::read(&dir.join("pulse.toml")).unwrap();
    let reference = run(&p, &p.model(None, &[]).unwrap()).unwrap();
    // Compared as means over 3.8-4.2 s (the 10 ms samples), across the reel's ripple at
    // the load's bounce (about ±0.04 rad/s at 28 Hz), whose phase the two runs' solver
    // steps (the recording's rows are breakpoints every 0.1 s) need not share.
    let mean = |r: &knuckle::scenario::run::Run| {
        let v: Vec<f64> = r
            .samples
            .iter()
            .filter(|x| (3.8..4.2).contains(&x.t))
            .map(|x| x.observation.hoist.unwrap().motor_speed)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (m, r) = (mean(&result), mean(&reference));
    assert!((m - r).abs() <= 1e-4 * want.abs(), "{m} vs {r} rad/s");
    let (a, b) = (at(8.0), reference.samples.last().unwrap().observation.hoist.unwrap());
    // About 0.745 · 0.23 m/s for 4.3 s hauled in from 2 m.
    assert!((1.2..1.4).contains(&a.wire_length), "{} m out", a.wire_length);
    assert!((a.wire_length - b.wire_length).abs() < 1e-5, "{} vs {} m", a.wire_length, b.wire_length);
    // A recording without the B2 column is an error at the joystick_file line.
    let short: String = csv.lines().map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n").collect();
    std::fs::write(dir.join("session.csv"), short).unwrap();
    let s = Scenario::read(&dir.join("winch.toml")).unwrap();
    let Err(err) = s.simulation(&s.model(None, &[]).unwrap()) else { panic!("a recording without B2 ran") };
    let err = err.to_string();
    assert!(err.contains("winch.toml:4:") && err.contains("B2_counts"), "{err}");
}
