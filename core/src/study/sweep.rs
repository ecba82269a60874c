//! Running a study: its points on a pool of threads (rayon), in the study's order
//! whatever the thread count, one CSV row per point (a point that fails is a row with
//! its reason), shards of the points for a cluster and their merge into the very file a
//! single run writes ([`merge`](crate::study::merge)), and the summary line. What a
//! sweep writes is [`crate::study::outputs`]'s.

use std::fmt::Write as _;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

pub use crate::study::merge::{merge, ShardManifest};
pub use crate::study::outputs::{output_path, output_paths, shard_file, write_outputs};
pub use crate::study::rows::header;
use crate::study::rows::{row, scenario_row, CurveValues, Row};
use crate::study::statics::{StaticModel, StaticPoint};
use crate::study::{Point, Study, StudyKind};

/// How to run a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SweepOptions {
    /// Worker threads; `None`: one per core.
    pub threads: Option<usize>,
    /// Shard `(k, n)`: the k-th (1-based) of n parts of the points; `None`: all.
    pub shard: Option<(usize, usize)>,
    /// Progress on standard error.
    pub progress: Progress,
}

/// How a sweep reports its progress: [`Progress::Terminal`] rewrites a line with the
/// rate and the time left, [`Progress::Lines`] writes one at every tenth of the points.
pub use crate::io::progress::ProgressReport as Progress;

/// A finished sweep: its CSV text and what the summary says.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepResult {
    /// The CSV: header and a row per point.
    pub csv: String,
    /// Points computed.
    pub points: usize,
    /// Points that failed (no statics at that pose).
    pub failed: usize,
    /// Points outside the strokes.
    pub outside: usize,
    /// Wall time \[s\].
    pub wall_seconds: f64,
    /// Peak lower and upper actuator force of each curve \[N\], by series (configuration
    /// and grid point) and protocol, with the curve's label.
    pub peaks: Vec<(String, [f64; 2])>,
    /// Highest tip and its reach \[m\] over the points inside the strokes (NaN if none).
    pub highest_tip: [f64; 2],
    /// Largest tilting moment inside the strokes of each curve \[N m\] (NaN if none), in
    /// the order of `peaks`.
    pub max_tilting: Vec<f64>,
    /// A scenario study's figures per point, in order (`None`: the point failed).
    pub figures: Vec<Option<crate::io::summary::Figures>>,
    /// A static study's statics per point, in order (`None`: the point failed).
    pub statics: Vec<Option<crate::study::statics::StaticPoint>>,
    /// A scenario study's solver: the tolerances of its runs and their counts summed over
    /// the points that ran (`None` for a static study).
    pub solver: Option<(crate::sim::solver::Tolerances, crate::sim::solver::SolverStatistics)>,
}

/// Errors of a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The study's values are not admissible with the overrides.
    #[error("{0}")]
    Model(String),
    /// A bad shard or thread count.
    #[error("{0}")]
    Argument(String),
    /// The thread pool could not start.
    #[error("cannot start {threads} worker threads: {reason}")]
    Pool {
        /// Threads asked for.
        threads: usize,
        /// Why.
        reason: String,
    },
}

/// The parts of curve `series`: its configuration's name (where the study has several)
/// and each varied parameter with its value, in the study's order.
pub fn series_parts(study: &Study, series: usize) -> (Option<&'static str>, Vec<(&str, f64)>) {
    let grid = study.grid_count();
    let (c, mut rest) = (series / grid, series % grid);
    let configuration = (study.configurations.len() > 1).then(|| study.configurations[c].info().name);
    let mut picks = vec![0; study.vary.len()];
    for (j, v) in study.vary.iter().enumerate().rev() {
        picks[j] = rest % v.values.len();
        rest /= v.values.len();
    }
    let values = study.vary.iter().zip(picks).map(|(v, k)| (v.parameter.as_str(), v.values[k])).collect();
    (configuration, values)
}

/// The label of curve `series` (the manifest's and the summary's): its configuration and
/// varied values, `long b=0.1`.
pub fn series_label(study: &Study, series: usize) -> String {
    let (configuration, values) = series_parts(study, series);
    let parts: Vec<String> =
        configuration.map(str::to_string).into_iter().chain(values.iter().map(|(n, v)| format!("{n}={v}"))).collect();
    if parts.is_empty() {
        study.name.clone()
    } else {
        parts.join(" ")
    }
}

/// Runs the points of `study` (all, or the shard of `options`) with the command line's
/// `overrides`.
pub fn sweep(study: &Study, overrides: &[(String, f64)], options: SweepOptions) -> Result<SweepResult, SweepError> {
    let models = match study.kind {
        StudyKind::Static => (0..study.configurations.len())
            .map(|c| StaticModel::new(study, c, overrides))
            .collect::<Result<Vec<_>, _>>()
            .map_err(SweepError::Model)?,
        StudyKind::Scenario => {
            study.check(overrides).map_err(SweepError::Model)?;
            Vec::new()
        }
    };
    let range = match options.shard {
        None => 0..study.point_count(),
        Some((k, n)) => {
            if !(n >= 1 && (1..=n).contains(&k)) {
                return Err(SweepError::Argument(format!("--shard {k}/{n}: K must be 1 to N")));
            }
            if n > study.point_count() {
                return Err(SweepError::Argument(format!(
                    "--shard {k}/{n}: more shards than the study's {} points",
                    study.point_count()
                )));
            }
            study.shard(k, n)
        }
    };
    let pool = thread_pool(options.threads)?;
    let start = Instant::now();
    let total = range.len();
    let done = AtomicUsize::new(0);
    // Each block's rows as one text and their figures.
    let blocks: Vec<(String, Vec<Row>)> = std::thread::scope(|scope| {
        let reporter = (options.progress != Progress::Quiet && total > 0).then(|| {
            let done = &done;
            scope.spawn(move || report_progress(done, total, start, options.progress))
        });
        let rows = in_blocks(&pool, range.clone(), &done, |block| {
            let mut text = String::with_capacity(256 * block.len());
            let rows = match study.kind {
                StudyKind::Static => {
                    let mut curve = CurveValues::new(&models);
                    study.points(block).map(|p| row(study, &mut curve, &p, &mut text)).collect()
                }
                StudyKind::Scenario => block.map(|i| scenario_row(study, overrides, i, &mut text)).collect(),
            };
            (text, rows)
        });
        done.store(usize::MAX, Ordering::Relaxed);
        if let Some(r) = reporter {
            r.thread().unpark();
            let _ = r.join();
        }
        rows
    });
    let wall_seconds = start.elapsed().as_secs_f64();
    let mut csv = header(study);
    csv.reserve(blocks.iter().map(|(t, _)| t.len()).sum());
    let mut rows = Vec::with_capacity(total);
    for (text, block) in blocks {
        csv.push_str(&text);
        rows.extend(block);
    }
    Ok(summarize(study, csv, &rows, wall_seconds))
}

/// The sweep's result from its CSV and its rows in point order: the failures, the
/// points outside the strokes, each series' peak forces and tilting moment, the highest
/// tip, and the scenario figures or the statics.
fn summarize(study: &Study, csv: String, rows: &[Row], wall_seconds: f64) -> SweepResult {
    let series = study.configurations.len() * study.grid_count() * study.protocols.len();
    let mut peaks = vec![[f64::NEG_INFINITY; 2]; series];
    let mut tilting = vec![f64::NAN; series];
    let mut highest = [f64::NAN; 2];
    let (mut failed, mut outside) = (0, 0);
    for r in rows {
        failed += usize::from(r.failed);
        outside += usize::from(r.outside);
        if let Some(f) = r.forces {
            for j in 0..2 {
                peaks[r.series][j] = peaks[r.series][j].max(f[j]);
            }
        }
        if let Some(m) = r.tilting {
            if tilting[r.series].is_nan() || m > tilting[r.series] {
                tilting[r.series] = m;
            }
        }
        if let Some(t) = r.tip {
            if highest[0].is_nan() || t[0] > highest[0] {
                highest = t;
            }
        }
    }
    let seen: std::collections::BTreeSet<usize> = rows.iter().map(|r| r.series).collect();
    let max_tilting = seen.iter().map(|&s| tilting[s]).collect();
    let protocols = study.protocols.len();
    let peaks = seen
        .into_iter()
        .map(|s| {
            let mut label = series_label(study, s / protocols);
            let protocol = &study.protocols[s % protocols].label;
            if !protocol.is_empty() {
                label = format!("{label} {protocol}");
            }
            (label, peaks[s])
        })
        .collect();
    let figures = if study.kind == StudyKind::Scenario { rows.iter().map(|r| r.figures).collect() } else { Vec::new() };
    let statics = if study.kind == StudyKind::Static { rows.iter().map(|r| r.statics).collect() } else { Vec::new() };
    let peaks = if study.kind == StudyKind::Scenario { Vec::new() } else { peaks };
    let solver = rows.iter().filter_map(|r| r.solver).reduce(|(t, mut a), (_, b)| {
        a.add(&b);
        (t, a)
    });
    SweepResult {
        csv,
        points: rows.len(),
        failed,
        outside,
        wall_seconds,
        peaks,
        highest_tip: highest,
        max_tilting,
        figures,
        statics,
        solver,
    }
}

/// A pool of `threads` workers (`None`: one per core).
fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, SweepError> {
    let threads = match threads {
        Some(0) => return Err(SweepError::Argument("--threads 0: at least one".into())),
        Some(t) => t,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SweepError::Pool { threads, reason: e.to_string() })
}

/// Most points per work item: the workers share no counter per point.
const BLOCK: usize = 256;

/// The size of the blocks of `n` points on `threads` workers: up to [`BLOCK`], small
/// enough to give every worker 16 of them.
fn block_size(n: usize, threads: usize) -> usize {
    (n / (16 * threads)).clamp(1, BLOCK)
}

/// `f` of the blocks of `range` on `pool`, in order: blocks of up to [`BLOCK`] indices
/// (each adds its size to `done` once), small enough to give every worker 16 of them
/// (a scenario study's few, long points go one by one).
fn in_blocks<T: Send>(
    pool: &rayon::ThreadPool,
    range: std::ops::Range<usize>,
    done: &AtomicUsize,
    f: impl Fn(std::ops::Range<usize>) -> T + Sync,
) -> Vec<T> {
    let size = block_size(range.len(), pool.current_num_threads());
    let blocks: Vec<std::ops::Range<usize>> =
        range.clone().step_by(size).map(|b| b..(b + size).min(range.end)).collect();
    // Every block a task of its own: rayon's adaptive splitting would otherwise run
    // several blocks (a quarter of them on 2 threads) as one piece that an idle worker
    // cannot take from.
    pool.install(|| {
        blocks
            .into_par_iter()
            .with_max_len(1)
            .map(|b| {
                let n = b.len();
                let part = f(b);
                done.fetch_add(n, Ordering::Relaxed);
                part
            })
            .collect()
    })
}

/// The statics of every point of the static `study` with `overrides` on `threads`
/// workers, in order, without formatting anything (`Err`: the point's reason).
pub fn static_points(
    study: &Study,
    overrides: &[(String, f64)],
    threads: Option<usize>,
) -> Result<Vec<Result<StaticPoint, String>>, SweepError> {
    if study.kind != StudyKind::Static {
        return Err(SweepError::Argument(format!("{} is not a static study", study.name)));
    }
    let models = (0..study.configurations.len())
        .map(|c| StaticModel::new(study, c, overrides))
        .collect::<Result<Vec<_>, _>>()
        .map_err(SweepError::Model)?;
    let pool = thread_pool(threads)?;
    let n = study.point_count();
    let mut points = Vec::with_capacity(n);
    pool.install(|| {
        (0..n)
            .into_par_iter()
            .with_min_len(block_size(n, pool.current_num_threads()))
            .map_init(
                || (None::<Point>, CurveValues::new(&models)),
                |(last, curve), i| {
                    let p = match last.take() {
                        Some(mut p) if p.index + 1 == i => {
                            study.step(&mut p);
                            p
                        }
                        _ => study.point(i),
                    };
                    let statics = curve.evaluate(study, &p);
                    *last = Some(p);
                    statics
                },
            )
            .collect_into_vec(&mut points)
    });
    Ok(points)
}

/// Reports `done` of `total` points on standard error, looking every 100 ms, until
/// `done` is `usize::MAX` (the sweeping thread then unparks this one); a sweep done
/// within the first 100 ms reports nothing.
fn report_progress(done: &AtomicUsize, total: usize, start: Instant, style: Progress) {
    use crate::io::progress::{Cadence, Progress as Shown};
    let mut shown = Shown::new(style, Cadence::Tenths { total: total as f64 });
    let text = |d: usize, percent: Option<u32>| {
        let elapsed = start.elapsed().as_secs_f64();
        let rate = d as f64 / elapsed.max(1e-9);
        let left = (total - d) as f64 / rate.max(1e-9);
        match percent {
            Some(p) => format!("progress: {p}% ({d}/{total} points, {rate:.0} points/s)"),
            None => format!("{d}/{total} points, {rate:.0} points/s, {left:.1} s left"),
        }
    };
    loop {
        std::thread::park_timeout(Shown::POLL);
        let d = done.load(Ordering::Relaxed);
        let finished = d == usize::MAX;
        if finished && start.elapsed() < Shown::POLL {
            return;
        }
        let d = if finished { total } else { d };
        shown.update(d as f64, |_, tenth| text(d, tenth));
        if finished {
            shown.finish(Some(text(total, None)));
            return;
        }
    }
}

impl SweepResult {
    /// The figure of `study` (see [`crate::study::figure`]); `None` if there is
    /// nothing to draw (a single pose).
    pub fn figure(&self, study: &Study, overrides: &str) -> Option<crate::io::figure::Figure> {
        crate::study::figure::figure(study, &self.statics, &self.figures, overrides)
    }

    /// The summary line of `study`.
    pub fn summary(&self, study: &Study) -> String {
        let mut s = format!(
            "{}: {} points ({} failed, {} outside the strokes) in {:.3} s ({:.0} points/s)",
            study.name,
            self.points,
            self.failed,
            self.outside,
            self.wall_seconds,
            self.points as f64 / self.wall_seconds.max(1e-9)
        );
        let travel: Vec<f64> = self.figures.iter().flatten().filter_map(|f| f.travel).collect();
        if !travel.is_empty() {
            let (lo, hi) = travel.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| (a.min(t), b.max(t)));
            let _ = write!(s, "; travel time {lo:.3}-{hi:.3} s");
        }
        let currents = self.figures.iter().flatten().map(|f| f.peak_currents[0]).fold(f64::NAN, f64::max);
        if !currents.is_nan() {
            let _ = write!(s, "; peak lower motor current up to {currents:.2} A");
        }
        if !self.highest_tip[0].is_nan() {
            let _ = write!(
                s,
                "; highest tip inside the strokes {:.1} mm at a reach of {:.1} mm",
                self.highest_tip[0] * 1e3,
                self.highest_tip[1] * 1e3
            );
        }
        let peaks: Vec<String> = self.peaks.iter().map(|(label, [l, u])| format!("{label}: {l:.0}/{u:.0} N")).collect();
        if !peaks.is_empty() {
            let _ = write!(s, "; peak lower/upper actuator force {}", peaks.join(", "));
        }
        let tilting: Vec<String> = self
            .peaks
            .iter()
            .zip(&self.max_tilting)
            .filter(|(_, m)| !m.is_nan())
            .map(|((label, _), m)| format!("{label}: {m:.0} N m"))
            .collect();
        if !tilting.is_empty() {
            let _ = write!(s, "; largest tilting moment inside the strokes {}", tilting.join(", "));
        }
        s
    }
}
