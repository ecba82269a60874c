//! The FMU's cost through its C API (`fmi2DoStep`, `fmi2GetReal`), on lab test 1 (the
//! short crane lifting 16 kg at full power on the lower actuator): one second of
//! motion (1.0-2.0 s, the arm accelerating and travelling) in 1 ms and in 10 ms
//! communication steps, each step followed by reading the joint angles as an importer
//! would, and the whole test from instantiation to the stop's trip at 1 ms and 10 ms
//! steps, reading the angles, or every output (the observation and the base load).

use criterion::{criterion_group, criterion_main, Criterion};

use knuckle::spec::Configuration;
use knuckle_fmu::harness::{lab_test_1, value_references, Importer};
use knuckle_fmu::*;

/// The lab test initialized, the lower set-point at 1.
fn lab_test() -> Importer {
    let mut f = Importer::new(Configuration::from_name("short").unwrap());
    f.initialize(&lab_test_1());
    assert_eq!(f.set(&[("craneSetPoint1[2]", 1.0)]), FMI2_OK);
    f
}

fn steps(f: &mut Importer, from: f64, to: f64, h: f64) -> f64 {
    let n = ((to - from) / h).round() as usize;
    let angles = value_references(&["state[1]", "state[2]", "state[3]"]);
    let mut q = [0.0; 3];
    for i in 0..n {
        assert_eq!(f.step(from + i as f64 * h, h), FMI2_OK);
        f.get_into(&angles, &mut q);
    }
    q[1]
}

/// What an importer reads after each step.
#[derive(Clone, Copy)]
enum Read {
    /// The joint angles.
    Angles,
    /// The angles and the load on the base (what a vessel model takes).
    BaseLoad,
    /// Every Real output (a last-value observer).
    Every,
}

/// Lab test 1 from instantiation until the lower actuator's upper stop trips, in steps
/// of `h`, reading what `read` says and the stop flag after each; returns the time.
fn end_to_end(h: f64, read: Read) -> f64 {
    let mut f = lab_test();
    let high = knuckle::fmi::variables::by_name("stopHigh[1]").unwrap().value_reference;
    let angles: Vec<_> = match read {
        Read::Every => {
            use knuckle::fmi::variables::{variables, Causality, Type};
            let all = variables().iter().filter(|v| v.causality == Causality::Output && v.kind == Type::Real);
            all.map(|v| v.value_reference).collect()
        }
        Read::Angles => value_references(&["state[1]", "state[2]", "state[3]"]),
        Read::BaseLoad => value_references(&[
            "state[1]",
            "state[2]",
            "state[3]",
            "craneForce[1]",
            "craneForce[2]",
            "craneForce[3]",
            "craneMoment[1]",
            "craneMoment[2]",
            "craneMoment[3]",
        ]),
    };
    let mut q = vec![0.0; angles.len()];
    let mut t = 0.0;
    for i in 0..(10.0 / h) as usize {
        assert_eq!(f.step(i as f64 * h, h), FMI2_OK);
        f.get_into(&angles, &mut q);
        let mut tripped = 0;
        // SAFETY: one value.
        assert_eq!(unsafe { fmi2GetBoolean(f.c, &high, 1, &mut tripped) }, FMI2_OK);
        t = (i + 1) as f64 * h;
        if tripped != 0 {
            return t;
        }
    }
    panic!("the stop did not trip by t = {t} s")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("fmu");
    g.sample_size(20);
    let mut f = lab_test();
    steps(&mut f, 0.0, 1.0, 0.01);
    let mut state: Fmi2FmuState = std::ptr::null_mut();
    // SAFETY: a live component and a state pointer it fills.
    assert_eq!(unsafe { fmi2GetFMUstate(f.c, &mut state) }, FMI2_OK);
    for (label, h) in [("lab-test-1 1 s in 1 ms steps", 1e-3), ("lab-test-1 1 s in 10 ms steps", 1e-2)] {
        g.bench_function(label, |b| {
            b.iter(|| {
                // SAFETY: a state of this component.
                assert_eq!(unsafe { fmi2SetFMUstate(f.c, state) }, FMI2_OK);
                steps(&mut f, 1.0, 2.0, h)
            })
        });
    }
    // SAFETY: freed once.
    unsafe { fmi2FreeFMUstate(f.c, &mut state) };
    for (label, h, read) in [
        ("lab-test-1 end to end in 1 ms steps", 1e-3, Read::Angles),
        ("lab-test-1 end to end in 10 ms steps", 1e-2, Read::Angles),
        ("lab-test-1 end to end in 1 ms steps reading the base load", 1e-3, Read::BaseLoad),
        ("lab-test-1 end to end in 1 ms steps reading every output", 1e-3, Read::Every),
        ("lab-test-1 end to end in 10 ms steps reading every output", 1e-2, Read::Every),
    ] {
        g.bench_function(label, |b| b.iter(|| end_to_end(h, read)));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
