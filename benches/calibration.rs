//! `knuckle calibrate`'s fits (issue 33): the two-parameter fit of lab-test-1
//! (`TS_mu_s`, `TS_mu_c` from `examples/calibration/lab-test-1.csv`, one thread, the
//! goal under 2 s), the tied one-parameter fit of the same recording, and the slewing
//! ring's `SR_mu_c` from lab-test-3; each the recording read and every run of the fit
//! and of its standard errors, no files.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};

use knuckle::calibration::{calibrate, CalibrationSetup, Recording};
use knuckle::scenario::Scenario;

fn fit(scenario: &str, file: &str, fit: &[&str], fixed: &[(&str, f64)]) -> impl Fn() -> f64 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/calibration").join(file);
    let mut setup = CalibrationSetup::new(Scenario::built_in(scenario).unwrap(), fit);
    setup.fixed = fixed.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    move || {
        let recording = Recording::read(&path, false).unwrap();
        calibrate(&setup, &recording).unwrap().parameters[0].value
    }
}

fn calibrations(c: &mut Criterion) {
    let mut group = c.benchmark_group("calibrate");
    group.sample_size(10);
    let two = fit("lab-test-1", "lab-test-1.csv", &["TS_mu_s", "TS_mu_c"], &[]);
    group.bench_function("lab-test-1_TS_mu_s_TS_mu_c", |b| b.iter(|| black_box(two())));
    let tied = fit("lab-test-1", "lab-test-1.csv", &["TS_mu_s=TS_mu_c"], &[]);
    group.bench_function("lab-test-1_TS_mu_tied", |b| b.iter(|| black_box(tied())));
    let ring = fit("lab-test-3", "lab-test-3.csv", &["SR_mu_c"], &[("SR_mu_c", 0.045)]);
    group.bench_function("lab-test-3_SR_mu_c", |b| b.iter(|| black_box(ring())));
    group.finish();
}

criterion_group!(benches, calibrations);
criterion_main!(benches);
