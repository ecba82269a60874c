//! Per-pose cost of the generated kinematics against a numeric baseline.
//!
//! Every case evaluates the same set (B, ∂B/∂q, gravity, link lengths and gradients,
//! named points and their Jacobians) at poses drawn from a fixed pool inside the
//! configuration's joint ranges, so neither branch prediction nor constant folding
//! sees one repeated pose.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::{SMatrix, SVector};

use knuckle::kinematics::trig::sin_cos;
use knuckle::kinematics::KinematicModel;
use knuckle::specs::{knuckle_boom, knuckle_boom_at_sea, knuckle_boom_heave, stiff_boom};

const POOL: usize = 256;

fn poses<const N: usize>(ranges: &[[f64; 2]]) -> Vec<SVector<f64, N>> {
    let mut rng = common::Rng(42);
    (0..POOL).map(|_| SVector::from_fn(|i, _| rng.uniform(ranges[i][0], ranges[i][1]))).collect()
}

fn fused(c: &mut Criterion) {
    let mut group = c.benchmark_group("fused_evaluation");
    for (cfg, f) in
        [("long", knuckle_boom::long::evaluate as knuckle_boom::FoldedFn), ("short", knuckle_boom::short::evaluate)]
    {
        let info = knuckle_boom::SPEC.configuration(cfg).unwrap();
        let pool = poses::<3>(info.ranges);
        let mut out = knuckle_boom::Output::default();
        let mut i = 0;
        group.bench_function(format!("folded_{cfg}"), |b| {
            b.iter(|| {
                i = (i + 1) % POOL;
                f(black_box(&pool[i]), &mut out).unwrap();
                black_box(&out);
            })
        });
    }

    type MassFn = fn(
        &SVector<f64, 3>,
        &mut SMatrix<f64, 3, 3>,
        &mut [SMatrix<f64, 3, 3>; 3],
    ) -> Result<(), knuckle::kinematics::KinematicsError>;
    let parts: [(&str, MassFn); 2] = [
        ("long", knuckle_boom::long::mass_matrix_and_derivatives),
        ("short", knuckle_boom::short::mass_matrix_and_derivatives),
    ];
    for (cfg, f) in parts {
        let info = knuckle_boom::SPEC.configuration(cfg).unwrap();
        let pool = poses::<3>(info.ranges);
        let (mut b, mut db) = (SMatrix::<f64, 3, 3>::zeros(), [SMatrix::<f64, 3, 3>::zeros(); 3]);
        let mut i = 0;
        group.bench_function(format!("mass_matrix_and_derivatives_{cfg}"), |bench| {
            bench.iter(|| {
                i = (i + 1) % POOL;
                f(black_box(&pool[i]), &mut b, &mut db).unwrap();
                black_box((&b, &db));
            })
        });
    }

    let info = knuckle_boom::SPEC.configuration("long").unwrap();
    let pool = poses::<3>(info.ranges);
    let parametric = knuckle_boom::parametric::Parametric { values: info.values.try_into().unwrap() };
    let mut out = knuckle_boom::Output::default();
    let mut i = 0;
    group.bench_function("parametric_long", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            black_box(&parametric).evaluate(black_box(&pool[i]), &mut out).unwrap();
            black_box(&out);
        })
    });

    let crane = common::Params::configuration("long").crane();
    let arrays: Vec<[f64; 3]> = pool.iter().map(|q| (*q).into()).collect();
    let mut i = 0;
    group.bench_function("numeric_baseline_long", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            black_box(common::baseline(black_box(&crane), black_box(&arrays[i])))
        })
    });

    let lab = stiff_boom::SPEC.configuration("lab").unwrap();
    let pool = poses::<2>(lab.ranges);
    let mut out = stiff_boom::Output::default();
    let mut i = 0;
    group.bench_function("folded_stiff_boom_lab", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            stiff_boom::lab::evaluate(black_box(&pool[i]), &mut out).unwrap();
            black_box(&out);
        })
    });
    // The floor under every folded evaluation: the sines and cosines of the pose, as the
    // generated code takes them (one shared reduction per angle) and as `std` gives them.
    let pool = poses::<3>(info.ranges);
    let mut i = 0;
    group.bench_function("sin_cos_of_pose", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            let q = black_box(&pool[i]);
            black_box([sin_cos(q[0]), sin_cos(q[1]), sin_cos(q[2])])
        })
    });
    let mut i = 0;
    group.bench_function("sin_cos_of_pose_std", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            let q = black_box(&pool[i]);
            black_box([q[0].sin_cos(), q[1].sin_cos(), q[2].sin_cos()])
        })
    });
    group.finish();
}

/// The crane on a platform: heaving (four coordinates, the heave a translation) and at
/// sea (nine; issue 31's goal: within 4× the fixed-base crane's cost).
fn platforms(c: &mut Criterion) {
    let mut group = c.benchmark_group("fused_evaluation");
    let info = knuckle_boom_heave::SPEC.configuration("long").unwrap();
    let pool = poses::<4>(info.ranges);
    let mut out = knuckle_boom_heave::Output::default();
    let mut i = 0;
    group.bench_function("folded_heave_long", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            knuckle_boom_heave::long::evaluate(black_box(&pool[i]), &mut out).unwrap();
            black_box(&out);
        })
    });
    let (mut b, mut db) = (SMatrix::<f64, 4, 4>::zeros(), [SMatrix::<f64, 4, 4>::zeros(); 4]);
    let mut i = 0;
    group.bench_function("mass_matrix_and_derivatives_heave_long", |bench| {
        bench.iter(|| {
            i = (i + 1) % POOL;
            knuckle_boom_heave::long::mass_matrix_and_derivatives(black_box(&pool[i]), &mut b, &mut db).unwrap();
            black_box((&b, &db));
        })
    });
    let info = knuckle_boom_at_sea::SPEC.configuration("long").unwrap();
    let pool = poses::<9>(info.ranges);
    let mut out = knuckle_boom_at_sea::Output::default();
    let mut i = 0;
    group.bench_function("folded_at_sea_long", |b| {
        b.iter(|| {
            i = (i + 1) % POOL;
            knuckle_boom_at_sea::long::evaluate(black_box(&pool[i]), &mut out).unwrap();
            black_box(&out);
        })
    });
    let (mut b, mut db) = (SMatrix::<f64, 9, 9>::zeros(), [SMatrix::<f64, 9, 9>::zeros(); 9]);
    let mut i = 0;
    group.bench_function("mass_matrix_and_derivatives_at_sea_long", |bench| {
        bench.iter(|| {
            i = (i + 1) % POOL;
            knuckle_boom_at_sea::long::mass_matrix_and_derivatives(black_box(&pool[i]), &mut b, &mut db).unwrap();
            black_box((&b, &db));
        })
    });
    group.finish();
}

criterion_group!(benches, fused, platforms);
criterion_main!(benches);
