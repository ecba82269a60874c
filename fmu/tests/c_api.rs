//! The C API as an importer calls it: instantiation refused for a wrong GUID, type or
//! callbacks; the crane's force on its base at rest against the weight of its masses
//! (rigid load, and load on the wire); the declared dependencies (an output declared
//! `dependencies=""` does not move when an input is set without a step); instances on
//! two threads in mid-run against the same runs on one thread; the winch paying out through
//! `winchSetPoint`; the tolerances checked as a scenario file's are.

use std::ffi::CString;

use knuckle::fmi::instance::Instance;
use knuckle::fmi::variables::{by_name, variables, Causality, Type};
use knuckle::spec::Configuration;
use knuckle::specs::knuckle_boom::SPEC;
use knuckle_fmu::harness::{lab_test_1, Importer};
use knuckle_fmu::*;

fn callbacks() -> CallbackFunctions {
    CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    }
}

#[test]
fn instantiation_is_refused_for_a_wrong_guid_type_or_callbacks() {
    let cb = callbacks();
    let good = CString::new(knuckle::fmi::guid(Configuration::from_name("short").unwrap())).unwrap();
    let bad = c"{00000000-0000-0000-0000-000000000000}";
    // SAFETY: valid strings and callbacks.
    unsafe {
        let c = fmi2Instantiate(c"a".as_ptr(), FMI2_CO_SIMULATION, good.as_ptr(), std::ptr::null(), &cb, 0, 0);
        assert!(!c.is_null());
        fmi2FreeInstance(c);
        assert!(fmi2Instantiate(c"a".as_ptr(), FMI2_CO_SIMULATION, bad.as_ptr(), std::ptr::null(), &cb, 0, 0).is_null());
        assert!(fmi2Instantiate(c"a".as_ptr(), 0, good.as_ptr(), std::ptr::null(), &cb, 0, 0).is_null());
        assert!(fmi2Instantiate(
            c"a".as_ptr(),
            FMI2_CO_SIMULATION,
            good.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0
        )
        .is_null());
        assert!(fmi2Instantiate(std::ptr::null(), FMI2_CO_SIMULATION, std::ptr::null(), std::ptr::null(), &cb, 0, 0)
            .is_null());
        // NULL components are errors, not crashes.
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 0.1, 1), FMI2_ERROR);
    }
}

/// The spec's masses by name (appendix E.1): bodies m1-m5, the load m0 and the point
/// masses at the actuators' top pins.
fn spec_mass(configuration: Configuration, with_load: bool) -> f64 {
    let v = |n: &str| configuration.info().value(&SPEC, n).unwrap();
    let load = if with_load { 16.0 } else { 0.0 };
    v("m1") + v("m2") + v("m3") + v("m4") + v("m5") + v("n_lower") * v("MARN") + v("MassA1top") + v("MARN") + load
}

#[test]
fn at_rest_the_crane_force_is_the_weight_of_crane_and_load() {
    let g = Configuration::from_name("short").unwrap().info().value(&SPEC, "g").unwrap();
    let mut f = Importer::new(Configuration::from_name("short").unwrap());
    f.initialize(&lab_test_1());
    for i in 0..100 {
        assert_eq!(f.step(i as f64 * 0.01, 0.01), FMI2_OK);
    }
    let force = f.get(&["craneForce[1]", "craneForce[2]", "craneForce[3]"]);
    let weight = spec_mass(Configuration::from_name("short").unwrap(), true) * g;
    // Held (the threads stick) the crane is at rest: the weight to the solver's tolerance.
    assert!((force[2] + weight).abs() <= 1e-8 * weight, "{force:?} vs the weight {weight} N");
    assert!(force[0].abs() + force[1].abs() <= 1e-8 * weight, "{force:?}");
    // The moment of the weight about the ring's centre: the tip at y > 0 tilts about -x.
    let moment = f.get(&["craneMoment[1]", "craneMoment[2]", "craneMoment[3]"]);
    assert!(moment[0] < -100.0 && moment[1].abs() < 1e-3 * moment[0].abs(), "{moment:?}");

    // The load on 1 m of wire: the crane carries the load and the wire through the tip.
    let mut f = Importer::new(Configuration::from_name("short").unwrap());
    let mut values = lab_test_1().to_vec();
    values.push(("wire_init", 1.0));
    // SAFETY: a live component; `loadKind` is a String parameter.
    unsafe {
        assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(f.c), FMI2_OK);
        let vr = by_name("loadKind").unwrap().value_reference;
        let wire = c"wire";
        assert_eq!(fmi2SetString(f.c, &vr, 1, &wire.as_ptr()), FMI2_OK);
    }
    assert_eq!(f.set(&values), FMI2_OK);
    // SAFETY: a live component.
    assert_eq!(unsafe { fmi2ExitInitializationMode(f.c) }, FMI2_OK);
    for i in 0..100 {
        assert_eq!(f.step(i as f64 * 0.01, 0.01), FMI2_OK);
    }
    let v = |n: &str| knuckle::sim::parameters::DRIVE_PARAMETERS.iter().find(|p| p.name == n).unwrap().default;
    let wire_mass = v("RhoWire") * std::f64::consts::PI * v("Dw").powi(2) / 4.0 * 1.0;
    let weight = (spec_mass(Configuration::from_name("short").unwrap(), true) + wire_mass) * g;
    let out = f.get(&["craneForce[3]", "wireTension", "loadPosition[3]", "tipPosition[3]"]);
    assert!((out[0] + weight).abs() <= 1e-8 * weight, "{out:?} vs the weight {weight} N");
    assert!((out[1] - (16.0 + wire_mass) * g).abs() <= 1e-3 * out[1], "tension {} N", out[1]);
    assert!((out[3] - out[2] - 1.0).abs() < 0.01, "the load hangs about 1 m below the tip: {out:?}");
}

#[test]
fn outputs_declared_without_dependencies_do_not_move_when_an_input_is_set() {
    let mut f = Importer::new(Configuration::from_name("short").unwrap());
    f.initialize(&lab_test_1());
    // After the controllers' start-up hold (HoldTime, 0.99 s), when set-points act.
    assert_eq!(f.step(0.0, 1.2), FMI2_OK);
    let outputs: Vec<_> =
        variables().iter().filter(|v| v.causality == Causality::Output && v.kind == Type::Real).collect();
    let names: Vec<&str> = outputs.iter().map(|v| v.name.as_str()).collect();
    let before = f.get(&names);
    assert_eq!(f.set(&[("craneSetPoint1[2]", 1.0), ("craneSetPoint1[1]", -0.5), ("tipForce[3]", -500.0)]), FMI2_OK);
    let after = f.get(&names);
    let mut moved = Vec::new();
    for ((v, b), a) in outputs.iter().zip(&before).zip(&after) {
        let same = b.to_bits() == a.to_bits();
        assert!(v.feedthrough || same, "`{}` is declared dependencies=\"\" but moved from {b} to {a}", v.name);
        if !same {
            moved.push(v.name.as_str());
        }
    }
    for name in ["motorVoltage[2]", "motorVoltage[1]", "stateAcceleration[2]", "craneForce[3]"] {
        assert!(moved.contains(&name), "`{name}` feeds through but did not move: {moved:?}");
    }
}

/// Lab test 1 initialized on an [`Instance`], `set_point` at 1.
fn start(set_point: &str) -> Instance {
    let vr = |n: &str| by_name(n).unwrap().value_reference;
    let mut instance = Instance::new("i", Configuration::from_name("short").unwrap());
    instance.enter_initialization().unwrap();
    for (n, v) in lab_test_1() {
        instance.set_real(vr(n), v).unwrap();
    }
    instance.exit_initialization().unwrap();
    instance.set_real(vr(set_point), 1.0).unwrap();
    instance
}

/// Steps `from..to` of 1 ms, θ2 + θ3 after each.
fn steps(instance: &mut Instance, from: usize, to: usize) -> Vec<f64> {
    let vr = |n: &str| by_name(n).unwrap().value_reference;
    (from..to)
        .map(|i| {
            instance.do_step(i as f64 * 1e-3, 1e-3).unwrap();
            instance.get_real(vr("state[2]")).unwrap() + instance.get_real(vr("state[3]")).unwrap()
        })
        .collect()
}

/// Lab test 1 to 1.5 s in 1 ms steps on one thread.
fn run(set_point: &str) -> Vec<f64> {
    steps(&mut start(set_point), 0, 1500)
}

#[test]
fn instances_moved_to_two_threads_mid_run_go_on_as_on_one() {
    let alone = [run("craneSetPoint1[2]"), run("craneSetPoint1[3]")];
    // Instances are Send: started and run half-way here (the solver's segment live),
    // then moved to two threads that run on at once, as a thread pool does.
    let (mut a, mut b) = (start("craneSetPoint1[2]"), start("craneSetPoint1[3]"));
    let (mut first_a, mut first_b) = (steps(&mut a, 0, 750), steps(&mut b, 0, 750));
    let ta = std::thread::spawn(move || steps(&mut a, 750, 1500));
    let tb = std::thread::spawn(move || steps(&mut b, 750, 1500));
    first_a.extend(ta.join().unwrap());
    first_b.extend(tb.join().unwrap());
    assert_eq!(alone, [first_a, first_b]);
    assert_ne!(alone[0], alone[1]);
}

#[test]
fn the_winch_set_point_pays_wire_out_through_the_fmu() {
    let mut f = Importer::new(Configuration::from_name("short").unwrap());
    // SAFETY: a live component; `loadKind` is a String parameter.
    unsafe {
        assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(f.c), FMI2_OK);
        let vr = by_name("loadKind").unwrap().value_reference;
        assert_eq!(fmi2SetString(f.c, &vr, 1, &c"wire".as_ptr()), FMI2_OK);
    }
    let mut values = lab_test_1().to_vec();
    values.push(("wire_init", 1.0));
    assert_eq!(f.set(&values), FMI2_OK);
    // SAFETY: a live component.
    assert_eq!(unsafe { fmi2ExitInitializationMode(f.c) }, FMI2_OK);
    let names = ["wire_length_m", "wire_on_reel_m", "winch_motor_current_A", "brake_signal_1"];
    let start = f.get(&names);
    assert_eq!(f.set(&[("winchSetPoint", 1.0)]), FMI2_OK);
    for i in 0..300 {
        assert_eq!(f.step(i as f64 * 0.01, 0.01), FMI2_OK, "step {i}");
    }
    let end = f.get(&names);
    let paid = end[0] - start[0];
    // The controllers hold until 0.99 s; then the winch runs out at up to its free line
    // speed, about 0.23 m/s with 150 m on the reel (tests/hoist.rs computes it), for 2 s.
    assert!(paid > 0.3 && paid < 0.25 * (3.0 - 0.99), "paid out {paid} m in 3 s: {start:?} -> {end:?}");
    assert!((end[1] - start[1] + paid).abs() < 1e-6, "what leaves the reel arrives in the wire");
    assert!(end[2] > 1.0 && end[2] <= 5.5 * 1.1, "the winch motor draws current within its limit: {} A", end[2]);
}

/// The tolerances an importer gives are checked as a scenario file's `[solver]` table
/// checks them (a relative tolerance in [1e-12, 1), an absolute one positive and
/// finite; 0 is knuckle's default): a bad one refuses the call that brings it, naming
/// it, and the least relative tolerance itself is taken.
#[test]
fn tolerances_are_checked_as_in_a_scenario_file() {
    let vr = |n: &str| by_name(n).unwrap().value_reference;
    let refused = |outcome: knuckle::fmi::instance::Outcome| outcome.expect_err("refused").message;
    // fmi2SetupExperiment's tolerance.
    for bad in [1e-13, 0.0, -1e-6, 1.0, f64::NAN] {
        let mut instance = Instance::new("i", Configuration::from_name("short").unwrap());
        let message = refused(instance.default_tolerance(bad));
        assert!(message.contains("fmi2SetupExperiment: tolerance") && message.contains("at least 1e-12"), "{message}");
    }
    // The parameters, checked when the model is built.
    for (name, bad, reason) in [
        ("relativeTolerance", 1e-13, "at least 1e-12"),
        ("relativeTolerance", 2.0, "below 1"),
        ("absoluteTolerance", -1e-6, "positive and finite"),
    ] {
        let mut instance = Instance::new("i", Configuration::from_name("short").unwrap());
        instance.enter_initialization().unwrap();
        instance.set_real(vr(name), bad).unwrap();
        let message = refused(instance.exit_initialization());
        assert!(message.contains(name) && message.contains(reason), "{name} = {bad}: {message}");
    }
    let mut instance = Instance::new("i", Configuration::from_name("short").unwrap());
    instance.default_tolerance(1e-12).expect("the least relative tolerance is one");
    instance.enter_initialization().unwrap();
    for (n, v) in lab_test_1() {
        instance.set_real(vr(n), v).unwrap();
    }
    instance.exit_initialization().expect("1e-12 is a relative tolerance");
}
