//! Design studies: static points per second with and without the CSV on 1 and 2
//! threads, `fig-5.4` end to end with its files written, and the `drive-sizing`
//! scenario study on 1 and 2 threads, alone and in pairs (the scaling, with the time the
//! host stole from the vCPUs meanwhile).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use knuckle::study::sweep::{static_points, sweep, write_outputs, SweepOptions};
use knuckle::study::Study;

fn studies(c: &mut Criterion) {
    let study = Study::built_in("tilting-moment").unwrap();
    let mut group = c.benchmark_group("study");
    group.sample_size(20);
    group.throughput(Throughput::Elements(study.point_count() as u64));
    for threads in [1, 2] {
        group.bench_function(format!("static_points_tilting_moment_{threads}_threads"), |b| {
            b.iter(|| black_box(static_points(&study, &[], Some(threads)).unwrap()))
        });
        group.bench_function(format!("static_sweep_csv_tilting_moment_{threads}_threads"), |b| {
            b.iter(|| {
                black_box(sweep(&study, &[], SweepOptions { threads: Some(threads), ..Default::default() }).unwrap())
            })
        });
    }
    group.finish();

    // fig-5.4 as `knuckle sweep fig-5.4` runs it: points, CSV, figure, files published.
    let fig = Study::built_in("fig-5.4").unwrap();
    let dir = std::env::temp_dir().join(format!("knuckle-bench-study-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut group = c.benchmark_group("study");
    group.sample_size(20);
    group.bench_function("fig-5.4_end_to_end", |b| {
        b.iter(|| {
            let r = sweep(&fig, &[], SweepOptions::default()).unwrap();
            black_box(write_outputs(&fig, &r, &dir, None, (&[], &Default::default()), Default::default()).unwrap())
        })
    });
    let drive = Study::built_in("drive-sizing").unwrap();
    group.sample_size(10);
    for threads in [1, 2] {
        group.bench_function(format!("drive-sizing_{threads}_threads"), |b| {
            b.iter(|| {
                black_box(sweep(&drive, &[], SweepOptions { threads: Some(threads), ..Default::default() }).unwrap())
            })
        });
    }
    // The scaling from 1 to 2 threads, measured in pairs: each iteration runs the study
    // on 1 thread and on 2 (in turn first), so that the machine's speed, which drifts
    // from minute to minute on this VM, is alike for both runs of a pair. Criterion
    // times the 2-thread runs; the pairs' ratios are printed.
    // Each pair's ratio is kept with the time the host stole from the guest's vCPUs
    // meanwhile (`/proc/stat`, in clock ticks), which slows the runs unevenly.
    let pairs = std::cell::RefCell::new(Vec::new());
    group.bench_function("drive-sizing_2_threads_paired", |b| {
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            for i in 0..iters {
                let mut times = [std::time::Duration::ZERO; 2];
                let stolen = stolen_ticks();
                for k in [i as usize % 2, 1 - i as usize % 2] {
                    let start = std::time::Instant::now();
                    black_box(sweep(&drive, &[], SweepOptions { threads: Some(k + 1), ..Default::default() }).unwrap());
                    times[k] = start.elapsed();
                }
                let stolen = stolen.zip(stolen_ticks()).map(|(a, b)| b - a);
                pairs.borrow_mut().push((times[0].as_secs_f64() / times[1].as_secs_f64(), stolen));
                total += times[1];
            }
            total
        })
    });
    let pairs = pairs.into_inner();
    let summary = |label: &str, mut r: Vec<f64>| {
        if r.is_empty() {
            return println!("study/drive-sizing paired scaling 1 -> 2 threads, {label}: no pairs");
        }
        r.sort_by(f64::total_cmp);
        let at = |f: f64| r[((r.len() - 1) as f64 * f).round() as usize];
        println!(
            "study/drive-sizing paired scaling 1 -> 2 threads, {label}: median {:.2}x, quartiles {:.2}x-{:.2}x, over {} pairs",
            at(0.5),
            at(0.25),
            at(0.75),
            r.len()
        );
    };
    summary("all pairs", pairs.iter().map(|p| p.0).collect());
    if pairs.iter().all(|p| p.1.is_some()) {
        let stolen: u64 = pairs.iter().filter_map(|p| p.1).sum();
        println!("study/drive-sizing pairs: {stolen} clock ticks stolen by the host in all");
        summary("pairs with no tick stolen", pairs.iter().filter(|p| p.1 == Some(0)).map(|p| p.0).collect());
    }
    group.finish();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The clock ticks the host has stolen from this guest's vCPUs since boot (the `steal`
/// column of `/proc/stat`), where the kernel counts them.
fn stolen_ticks() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    stat.lines().find(|l| l.starts_with("cpu "))?.split_whitespace().nth(8)?.parse().ok()
}

criterion_group!(benches, studies);
criterion_main!(benches);
