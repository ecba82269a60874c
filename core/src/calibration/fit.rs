//! The least-squares fit of [`crate::calibration`]: Levenberg-Marquardt (the
//! `levenberg-marquardt` crate, a port of MINPACK's `lmder`) over the chosen
//! parameters relative to their start, x = p/p₀ (a friction coefficient of 0.003 in a
//! range of [0, 1] moves by its own size, not the range's), each projected into its
//! range `[a, b]`, the first step bounded to the start's size; from a start and, with
//! `starts > 1`, from further starts spread by a Halton sequence over a factor of two
//! either side of it (a friction fit is not convex everywhere: a screw that never
//! breaks away has no gradient).
//!
//! The sensitivities are forward differences of whole runs (step 10⁻³ of the value, or
//! of the range where the value is 0), not diffsol's forward sensitivities: the crane
//! is a hybrid system (the threads stick and slip, the stop switches trip, the brake
//! engages), whose sensitivities jump at every event by terms the right-hand side's
//! parameter derivatives do not give, and the model provides no ∂f/∂p; a run of a lab
//! test takes milliseconds, so the n + 1 runs per Jacobian cost little. The step is
//! three orders above the runs' own tolerance-level noise (relative 10⁻⁶) and keeps
//! the derivatives to about 10⁻³ relative.
//!
//! The standard errors are those of the linearised model at the optimum: the
//! covariance s² (JᵀJ)⁻¹ with s² the residuals' sum of squares over m − n (central
//! differences for this J), in the parameters' own units; the correlations are its
//! normalised entries. They assume independent residuals: a recording's quantisation
//! and the model's own errors are correlated in time, so they are a lower bound.

use std::cell::{Cell, RefCell};

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{DMatrix, DVector, Dyn, Owned};

use super::recording::Recording;
use super::CalibrationError;
use crate::scenario::run::{record, stopped};
use crate::scenario::Scenario;
use crate::sim::solver::{RowGrid, Sampled};

/// What to fit, to what and how.
#[derive(Debug, Clone)]
pub struct CalibrationSetup {
    /// The scenario that gives the inputs the crane saw.
    pub scenario: Scenario,
    /// The arm configuration, replacing the scenario's.
    pub configuration: Option<String>,
    /// Parameters set and held (a parameter file's, `--set`'s), in order.
    pub fixed: Vec<(String, f64)>,
    /// The parameters to fit, by `knuckle parameters`' names.
    pub fit: Vec<String>,
    /// Weights of recorded columns (output names); 1 for the others.
    pub weights: Vec<(String, f64)>,
    /// Starting points (at least 1: the parameters' values as set).
    pub starts: usize,
    /// The most runs the fit may take, over every start.
    pub max_runs: usize,
}

impl CalibrationSetup {
    /// The parameters `fit` of `scenario` with its own configuration and parameters, every
    /// column of weight 1, one start and a budget of 400 runs (`knuckle calibrate`'s
    /// defaults).
    pub fn new(scenario: Scenario, fit: &[&str]) -> CalibrationSetup {
        CalibrationSetup {
            scenario,
            configuration: None,
            fixed: Vec::new(),
            fit: fit.iter().map(|s| s.to_string()).collect(),
            weights: Vec::new(),
            starts: 1,
            max_runs: 400,
        }
    }
}

/// A fitted parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedParameter {
    /// Its name as `--fit` gave it (`TS_mu_s`, or `TS_mu_s=TS_mu_c` for tied ones).
    pub name: String,
    /// The parameters it sets: one, or the tied ones.
    pub names: Vec<String>,
    /// Its SI unit.
    pub unit: &'static str,
    /// Its admissible range.
    pub range: [f64; 2],
    /// Where the fit started.
    pub start: f64,
    /// The fitted value.
    pub value: f64,
    /// Its standard error (infinite where the recording does not determine it).
    pub standard_error: f64,
}

/// A recorded column's residual RMS before and after the fit, in its SI unit.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnRms {
    /// The output's name.
    pub name: String,
    /// At the start.
    pub before: f64,
    /// At the fitted values.
    pub after: f64,
}

/// One start of the fit and where it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct StartOutcome {
    /// The start.
    pub start: Vec<f64>,
    /// Where it ended.
    pub end: Vec<f64>,
    /// The weighted residuals' sum of squares there.
    pub sum_of_squares: f64,
    /// Why it ended.
    pub termination: String,
    /// Whether that is convergence.
    pub converged: bool,
}

/// A finished fit.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The fitted parameters, in `--fit` order.
    pub parameters: Vec<FittedParameter>,
    /// Their correlations (n × n).
    pub correlation: DMatrix<f64>,
    /// Per recorded column.
    pub residual_rms: Vec<ColumnRms>,
    /// Whether the best start converged.
    pub converged: bool,
    /// Why the best start ended.
    pub termination: String,
    /// What the recording does not determine, and parameters on their bounds.
    pub warnings: Vec<String>,
    /// Runs taken.
    pub runs: usize,
    /// Each start.
    pub starts: Vec<StartOutcome>,
    /// The simulated columns at the recording's times at the start, then at the
    /// fitted values \[SI\].
    pub before: Vec<Vec<f64>>,
    /// See `before`.
    pub after: Vec<Vec<f64>>,
}

/// The relative forward-difference step of the sensitivities.
const STEP: f64 = 1e-3;

/// The eigenvalue of the normalised JᵀJ, relative to its largest, below which the
/// recording does not determine a direction: a pair's correlation beyond ±0.99.
const UNDETERMINED: f64 = 0.005;

/// What the Jacobian at the optimum says.
struct Uncertainty {
    errors: Vec<f64>,
    correlation: DMatrix<f64>,
    warnings: Vec<String>,
    /// The directions the recording does not determine, as unit vectors of the
    /// parameters scaled by their columns' norms (u = ‖J_j‖ p_j).
    undetermined: Vec<DVector<f64>>,
    /// ‖J_j‖, the scale of u.
    norms: Vec<f64>,
    /// The residuals' variance s².
    s2: f64,
}

/// Fits `setup` to `recording`.
pub fn calibrate(setup: &CalibrationSetup, recording: &Recording) -> Result<Calibration, CalibrationError> {
    let eval = Evaluator::new(setup, recording)?;
    let start: Vec<f64> = eval.start.clone();
    let before = eval.simulate(&start).map_err(CalibrationError::Run)?;
    let before_residuals = eval.residuals(&before);
    let mut outcomes: Vec<StartOutcome> = Vec::new();
    for k in 0..setup.starts.max(1) {
        if k > 0 && eval.runs.get() >= setup.max_runs {
            break;
        }
        let p0 = eval.spread_start(k);
        // The first start is the one the run before the fit has evaluated.
        let known = (k == 0).then_some(&before_residuals);
        let (end, sum_of_squares, converged, termination) = eval.minimise(&p0, known, setup.max_runs);
        outcomes.push(StartOutcome { start: p0, end, sum_of_squares, termination, converged });
    }
    // The best start: the first of the lowest sums of squares.
    let best =
        outcomes.iter().min_by(|a, b| a.sum_of_squares.total_cmp(&b.sum_of_squares)).expect("one start at least");
    let (mut p, mut converged, mut termination, from) =
        (best.end.clone(), best.converged, best.termination.clone(), best.start.clone());
    let mut after = eval.simulate(&p).map_err(CalibrationError::Run)?;
    let mut u = eval.uncertainty(&p, &after);
    if let Some((q, at, note)) = eval.least_change(&from, &p, &after, &u) {
        (p, after) = (q, at);
        u = eval.uncertainty(&p, &after);
        u.warnings.push(note);
    }
    let Uncertainty { errors, correlation, mut warnings, .. } = u;
    // A parameter without a gradient at the end (a screw that never breaks away) has
    // stopped the fit, not converged it.
    let flat: Vec<&str> =
        setup.fit.iter().zip(&errors).filter(|(_, e)| e.is_infinite()).map(|(n, _)| n.as_str()).collect();
    if !flat.is_empty() {
        converged = false;
        termination = format!(
            "not converged: the recorded columns do not depend on {} where the fit ended (no gradient: start \
             elsewhere, or spread the starts with --starts)",
            flat.join(", ")
        );
    }
    for (i, name) in setup.fit.iter().enumerate() {
        let [a, b] = eval.bounds[i];
        if p[i] <= a + 1e-9 * (b - a) || p[i] >= b - 1e-9 * (b - a) {
            warnings.push(format!("{name} = {} is at a bound of its range [{a}, {b}]", crate::naming::number(p[i])));
        }
    }
    let residual_rms = recording
        .columns
        .iter()
        .enumerate()
        .map(|(j, c)| ColumnRms {
            name: c.name.clone(),
            before: rms(&before[j], &c.values),
            after: rms(&after[j], &c.values),
        })
        .collect();
    let parameters = setup
        .fit
        .iter()
        .enumerate()
        .map(|(i, name)| FittedParameter {
            name: name.clone(),
            unit: crate::sim::parameters::parameter_unit(&eval.groups[i][0]).unwrap_or("1"),
            names: eval.groups[i].clone(),
            range: eval.bounds[i],
            start: start[i],
            value: p[i],
            standard_error: errors[i],
        })
        .collect();
    Ok(Calibration {
        parameters,
        correlation,
        residual_rms,
        converged,
        termination,
        warnings,
        runs: eval.runs.get(),
        starts: outcomes,
        before,
        after,
    })
}

/// The RMS of `simulated` − `recorded` over the recorded values.
fn rms(simulated: &[f64], recorded: &[f64]) -> f64 {
    let (sum, n) = simulated
        .iter()
        .zip(recorded)
        .filter(|(_, r)| r.is_finite())
        .fold((0.0, 0usize), |(s, n), (a, b)| (s + (a - b) * (a - b), n + 1));
    (sum / n.max(1) as f64).sqrt()
}

/// The runs of a fit: the scenario lasting as long as the recording, the residuals of
/// their rows, and how many were taken.
struct Evaluator<'a> {
    scenario: Scenario,
    setup: &'a CalibrationSetup,
    recording: &'a Recording,
    /// The parameters of each fitted value: one, or several tied (`A=B`).
    groups: Vec<Vec<String>>,
    /// Per column: its weight over its recorded standard deviation.
    scales: Vec<f64>,
    bounds: Vec<[f64; 2]>,
    start: Vec<f64>,
    runs: Cell<usize>,
}

impl<'a> Evaluator<'a> {
    fn new(setup: &'a CalibrationSetup, recording: &'a Recording) -> Result<Evaluator<'a>, CalibrationError> {
        let mut scenario = setup.scenario.clone();
        // At least as long as the recording; no shorter than the scenario, so that the
        // solver steps as `simulate` does (its last steps aim at the run's end).
        scenario.duration = scenario.duration.max(*recording.times.last().expect("a recording has rows"));
        let model = scenario.model(setup.configuration.as_deref(), &setup.fixed)?;
        if setup.fit.is_empty() {
            return Err(CalibrationError::Parameter { name: String::new(), message: "name a parameter to fit".into() });
        }
        let mut bounds = Vec::new();
        let mut start = Vec::new();
        let mut groups: Vec<Vec<String>> = Vec::new();
        for entry in &setup.fit {
            let bad = |message: String| CalibrationError::Parameter { name: entry.clone(), message };
            // `A=B`: one value for both, as tables 6.2 and 6.3 set μs = μc.
            let names: Vec<String> = entry.split('=').map(|n| n.trim().to_string()).collect();
            let mut range = [f64::NEG_INFINITY, f64::INFINITY];
            let mut unit = None;
            for name in &names {
                if groups.iter().flatten().any(|n| n == name) || names.iter().filter(|n| *n == name).count() > 1 {
                    return Err(bad(format!("{name} is named twice")));
                }
                let Some(r) = crate::sim::parameters::parameter_range(name) else {
                    let close = crate::naming::closest(name, crate::sim::crane::parameter_names());
                    return Err(bad(format!(
                        "`{name}` is not a parameter{} (`knuckle parameters` lists them)",
                        crate::naming::did_you_mean(&close)
                    )));
                };
                if name == "m0" {
                    return Err(bad("the load's mass is the scenario's load_kg, not a model parameter to fit".into()));
                }
                let u = crate::sim::parameters::parameter_unit(name);
                if unit.is_some_and(|first| Some(first) != u) {
                    return Err(bad(format!("tied parameters have one unit; {name}'s is {}", u.unwrap_or("1"))));
                }
                unit = Some(u.unwrap_or("1"));
                range = [range[0].max(r[0]), range[1].min(r[1])];
            }
            // A tied group starts at its first parameter's value.
            let value = model.get(&names[0]).expect("a named parameter has a value");
            let [a, b] = range;
            if !(a..=b).contains(&value) || a >= b {
                return Err(bad(format!(
                    "the starting value {} is outside its range {}",
                    crate::naming::number(value),
                    crate::kinematics::range_text(range)
                )));
            }
            // A start on a bound cannot be scaled by: moved inside by 0.1 % of the range.
            let inside = 1e-3 * (b - a);
            bounds.push(range);
            start.push(value.clamp(a + inside, b - inside));
            groups.push(names);
        }
        let mut scales = Vec::new();
        for (name, w) in &setup.weights {
            if recording.column(name).is_none() {
                return Err(CalibrationError::Weight(format!(
                    "{name} is not a column of {} (its columns: {})",
                    recording.path.display(),
                    recording.columns.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
                )));
            }
            if !(w.is_finite() && *w >= 0.0) {
                return Err(CalibrationError::Weight(format!("{name} = {w}: a weight is a finite number ≥ 0")));
            }
        }
        for c in &recording.columns {
            let weight = setup.weights.iter().find(|(n, _)| *n == c.name).map_or(1.0, |(_, w)| *w);
            let values: Vec<f64> = c.values.iter().copied().filter(|v| v.is_finite()).collect();
            let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
            let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len().max(1) as f64).sqrt();
            // A constant column weighs in its own SI unit.
            scales.push(weight / if sd > 0.0 { sd } else { 1.0 });
        }
        Ok(Evaluator { scenario, setup, recording, groups, scales, bounds, start, runs: Cell::new(0) })
    }

    /// The simulated columns at the recording's times with the fitted parameters at `p`.
    fn simulate(&self, p: &[f64]) -> Result<Vec<Vec<f64>>, String> {
        self.runs.set(self.runs.get() + 1);
        let mut overrides = self.setup.fixed.clone();
        for (names, value) in self.groups.iter().zip(p) {
            overrides.extend(names.iter().map(|n| (n.clone(), *value)));
        }
        let model = self.scenario.model(self.setup.configuration.as_deref(), &overrides).map_err(|e| e.to_string())?;
        let mut sim = self.scenario.simulation(&model).map_err(|e| e.to_string())?;
        let times = &self.recording.times;
        let columns = &self.recording.columns;
        let mut values: Vec<Vec<f64>> = columns.iter().map(|_| Vec::with_capacity(times.len())).collect();
        let mut failure = None;
        let mut grid = RowGrid::at(times.clone());
        let stop_at = self.scenario.stop_at;
        // The state where the scenario's stop ended the run.
        let mut at_stop: Option<Vec<f64>> = None;
        sim.advance_sampled(self.scenario.duration, &mut grid, |crane, t, x, sampled| {
            let ends_here = sampled == Sampled::Step && stopped(crane, stop_at);
            if sampled != Sampled::Row && !ends_here {
                return true;
            }
            match record(crane, t, x) {
                Ok(s) if ends_here => {
                    at_stop = Some(columns.iter().map(|c| c.quantity.value(&s)).collect());
                    false
                }
                Ok(s) => {
                    for (c, v) in columns.iter().zip(&mut values) {
                        v.push(c.quantity.value(&s));
                    }
                    // The recording's last row ends the run.
                    values[0].len() < times.len()
                }
                Err(e) => {
                    failure = Some(e.to_string());
                    false
                }
            }
        })
        .map_err(|e| e.to_string())?;
        if let Some(f) = failure {
            return Err(f);
        }
        // The scenario's stop ended the run before the recording's end: the state at
        // the stop stands for the rest, as the recorded test ended at its stop too.
        if let Some(last) = at_stop {
            for (v, last) in values.iter_mut().zip(last) {
                v.resize(times.len(), last);
            }
        }
        if values[0].len() != times.len() {
            return Err(format!("the run gave {} of the recording's {} rows", values[0].len(), times.len()));
        }
        Ok(values)
    }

    /// The weighted residuals of `simulated`, over the recorded values.
    fn residuals(&self, simulated: &[Vec<f64>]) -> DVector<f64> {
        let mut r = Vec::new();
        for ((c, sim), scale) in self.recording.columns.iter().zip(simulated).zip(&self.scales) {
            for (s, rec) in sim.iter().zip(&c.values) {
                if rec.is_finite() {
                    r.push((s - rec) * scale);
                }
            }
        }
        DVector::from_vec(r)
    }

    /// Start `k`: the parameters as set for 0, else the (k + 1)-th Halton point of the box
    /// [start/2, 2 start] (clamped to the ranges; a zero start spreads over its range's
    /// first tenth).
    fn spread_start(&self, k: usize) -> Vec<f64> {
        if k == 0 {
            return self.start.clone();
        }
        const PRIMES: [usize; 8] = [2, 3, 5, 7, 11, 13, 17, 19];
        self.start
            .iter()
            .zip(&self.bounds)
            .enumerate()
            .map(|(i, (&p0, &[a, b]))| {
                // From the second element on: the first of base 2, ½, is the start itself.
                let h = halton(k + 1, PRIMES[i % PRIMES.len()]);
                let inside = 1e-3 * (b - a);
                let p = if p0.abs() > inside { p0 * 4f64.powf(h - 0.5) } else { a + 0.1 * (b - a) * h };
                p.clamp(a + inside, b - inside)
            })
            .collect()
    }

    /// Levenberg-Marquardt from `p0`, whose residuals are `known` if they have been
    /// evaluated: where it ended, the sum of squares there, whether it converged and why
    /// it ended.
    fn minimise(&self, p0: &[f64], known: Option<&DVector<f64>>, max_runs: usize) -> (Vec<f64>, f64, bool, String) {
        let problem = Problem::new(self, p0, max_runs);
        if let Some(r) = known {
            problem.remember(r);
        }
        let (problem, report) = LevenbergMarquardt::new()
            .with_ftol(1e-8)
            .with_xtol(1e-8)
            .with_gtol(1e-10)
            .with_stepbound(1.0)
            .minimize(problem);
        // The best point seen, which is where LM ended unless a run failed or the budget ran out.
        let (ssq, p) = problem.best.into_inner().unwrap_or((f64::INFINITY, p0.to_vec()));
        let failure = problem.failure.into_inner();
        let converged = report.termination.was_successful();
        let mut why = match (&report.termination, failure) {
            (TerminationReason::User(_), Some(f)) => f,
            (t, _) => termination_text(t),
        };
        let stepped_back = problem.stepped_back.into_inner();
        if converged && !stepped_back.is_empty() {
            why.push_str(&format!(
                "; it stepped back from {} trial point{} whose run failed, the first: {}",
                stepped_back.len(),
                if stepped_back.len() == 1 { "" } else { "s" },
                stepped_back[0]
            ));
        }
        (p, ssq, converged, why)
    }

    /// The standard errors and correlations at `p` (whose columns are `at`), and the
    /// parameters and directions the recording does not determine.
    fn uncertainty(&self, p: &[f64], at: &[Vec<f64>]) -> Uncertainty {
        let n = p.len();
        let r = self.residuals(at);
        let m = r.len();
        let mut jacobian = DMatrix::zeros(m, n);
        let mut warnings = Vec::new();
        for j in 0..n {
            let h = self.step(p, j);
            let (qp, qm) = ((p[j] + h).min(self.bounds[j][1]), (p[j] - h).max(self.bounds[j][0]));
            let residuals_with = |value: f64| -> Option<DVector<f64>> {
                let mut q = p.to_vec();
                q[j] = value;
                self.simulate(&q).ok().map(|s| self.residuals(&s))
            };
            match (residuals_with(qp), residuals_with(qm)) {
                (Some(a), Some(b)) => jacobian.set_column(j, &((a - b) / (qp - qm))),
                (Some(a), None) => jacobian.set_column(j, &((a - &r) / (qp - p[j]))),
                (None, Some(b)) => jacobian.set_column(j, &((&r - b) / (p[j] - qm))),
                (None, None) => warnings.push(format!("{}: the runs beside the optimum failed", self.setup.fit[j])),
            }
        }
        let dof = m.saturating_sub(n).max(1) as f64;
        let s2 = r.norm_squared() / dof;
        // Normalised columns: JᵀJ of unit columns, so the test of near-singularity does
        // not depend on the parameters' units.
        let norms: Vec<f64> = (0..n).map(|j| jacobian.column(j).norm()).collect();
        let names = &self.setup.fit;
        for (j, norm) in norms.iter().enumerate() {
            if *norm == 0.0 {
                warnings.push(format!(
                    "{} is not identifiable from this recording: the recorded columns do not depend on it",
                    names[j]
                ));
            }
        }
        let scaled = DMatrix::from_fn(m, n, |i, j| if norms[j] > 0.0 { jacobian[(i, j)] / norms[j] } else { 0.0 });
        let normal = scaled.transpose() * &scaled;
        // (JᵀJ)⁻¹ from the eigenvalues, a singular one (below 10⁻¹⁴ of the largest)
        // taken at that floor: its direction's variance is then as large as the
        // arithmetic can say, and the correlations of the parameters in it ±1.
        let eigen = normal.clone().symmetric_eigen();
        let largest = eigen.eigenvalues.max().max(f64::MIN_POSITIVE);
        let floored = eigen.eigenvalues.map(|v| 1.0 / v.max(1e-14 * largest));
        let inverse = &eigen.eigenvectors * DMatrix::from_diagonal(&floored) * eigen.eigenvectors.transpose();
        let errors: Vec<f64> = (0..n)
            .map(|j| if norms[j] > 0.0 { (s2 * inverse[(j, j)]).sqrt() / norms[j] } else { f64::INFINITY })
            .collect();
        let correlation = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                1.0
            } else {
                inverse[(i, j)] / (inverse[(i, i)] * inverse[(j, j)]).sqrt()
            }
        });
        for i in 0..n {
            for j in i + 1..n {
                let rho = correlation[(i, j)];
                if rho.abs() > 0.99 {
                    warnings.push(format!(
                        "{} and {} are not identifiable from this recording: their estimates' correlation is {:.4}, \
                         so the recording fixes a combination of them, not each",
                        names[i], names[j], rho
                    ));
                }
            }
        }
        if n > 2 {
            let (lo, hi) = eigen.eigenvalues.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
            let k = eigen.eigenvalues.iter().position(|&v| v == lo).expect("n > 0");
            if lo < 1e-4 * hi && warnings.iter().all(|w| !w.contains("correlation")) {
                let involved: Vec<&str> =
                    (0..n).filter(|&i| eigen.eigenvectors[(i, k)].abs() > 0.3).map(|i| names[i].as_str()).collect();
                warnings.push(format!(
                    "{} are not identifiable together from this recording (a near-singular direction: its \
                     eigenvalue is {:.1e} of the largest)",
                    involved.join(", "),
                    lo / hi
                ));
            }
        }
        // The directions the recording does not determine: |ρ| > 0.99 for a pair is an
        // eigenvalue ratio (1 − |ρ|)/(1 + |ρ|) below 0.005.
        let undetermined = (0..n)
            .filter(|&k| eigen.eigenvalues[k] < UNDETERMINED * largest)
            .map(|k| eigen.eigenvectors.column(k).into_owned())
            .collect();
        Uncertainty { errors, correlation, warnings, undetermined, norms, s2 }
    }

    /// Where the recording leaves directions undetermined, the fit from `from` to `p`
    /// taken back to its least change in them (the minimum-norm solution of the
    /// linearised problem, in the scaled parameters u): only the combinations the
    /// recording fixes move. Kept, with a note, if its run costs no more than one unit
    /// of the residuals' variance s² in the sum of squares: LM's wandering along a
    /// valley floor roughened by the runs' tolerances and the recording's noise says
    /// nothing about the parameters.
    fn least_change(
        &self,
        from: &[f64],
        p: &[f64],
        at: &[Vec<f64>],
        u: &Uncertainty,
    ) -> Option<(Vec<f64>, Vec<Vec<f64>>, String)> {
        if u.undetermined.is_empty() || u.norms.contains(&0.0) {
            return None;
        }
        let mut du = DVector::from_iterator(p.len(), (0..p.len()).map(|j| u.norms[j] * (p[j] - from[j])));
        for v in &u.undetermined {
            du -= v * v.dot(&du);
        }
        let q: Vec<f64> =
            (0..p.len()).map(|j| (from[j] + du[j] / u.norms[j]).clamp(self.bounds[j][0], self.bounds[j][1])).collect();
        let simulated = self.simulate(&q).ok()?;
        let (old, new) = (self.residuals(at).norm_squared(), self.residuals(&simulated).norm_squared());
        if new > old + u.s2 {
            return None;
        }
        let shown: Vec<String> = self.setup.fit.iter().zip(&q).map(|(n, v)| format!("{n} = {v:.5e}")).collect();
        let note = format!(
            "the fit moved from its start only along what the recording determines, to {} (the least change; \
             its sum of squares {new:.5e}, where LM ended {old:.5e}, at most one residual variance {:.2e} more is \
             allowed)",
            shown.join(", "),
            u.s2
        );
        Some((q, simulated, note))
    }

    /// The difference step of parameter `j` at `p`.
    fn step(&self, p: &[f64], j: usize) -> f64 {
        let [a, b] = self.bounds[j];
        STEP * if p[j] != 0.0 { p[j].abs() } else { b - a }
    }
}

/// Why LM ended, for a person.
fn termination_text(t: &TerminationReason) -> String {
    match t {
        TerminationReason::Converged { ftol, xtol } => format!(
            "converged ({})",
            match (ftol, xtol) {
                (true, true) => "the sum of squares and the parameters settled",
                (true, false) => "the sum of squares settled",
                _ => "the parameters settled",
            }
        ),
        TerminationReason::Orthogonal => "converged (the gradient vanished)".into(),
        TerminationReason::ResidualsZero => "converged (the residuals are zero)".into(),
        TerminationReason::LostPatience => "not converged: LM's evaluation budget is spent".into(),
        TerminationReason::NoImprovementPossible(what) => {
            format!("not converged: no improvement possible within the runs' precision ({what})")
        }
        other => format!("not converged: {other:?}"),
    }
}

/// The k-th element (from 1) of the van der Corput sequence in `base`.
fn halton(mut k: usize, base: usize) -> f64 {
    let (mut f, mut value) = (1.0, 0.0);
    while k > 0 {
        f /= base as f64;
        value += f * (k % base) as f64;
        k /= base;
    }
    value
}

/// The LM problem in the parameters relative to their start, x = p/p₀.
struct Problem<'e, 'a> {
    eval: &'e Evaluator<'a>,
    /// p₀, the scale of each parameter (not zero: a start on a bound is moved inside).
    scale: Vec<f64>,
    x: DVector<f64>,
    max_runs: usize,
    /// The last evaluation: x and its residuals.
    cache: RefCell<Option<(DVector<f64>, DVector<f64>)>>,
    /// The lowest sum of squares seen and its parameters.
    best: RefCell<Option<(f64, Vec<f64>)>>,
    /// Why an evaluation failed.
    failure: RefCell<Option<String>>,
    /// The trial points whose runs failed, and why.
    stepped_back: RefCell<Vec<String>>,
}

impl<'e, 'a> Problem<'e, 'a> {
    fn new(eval: &'e Evaluator<'a>, p0: &[f64], max_runs: usize) -> Self {
        Problem {
            eval,
            scale: p0.to_vec(),
            x: DVector::from_element(p0.len(), 1.0),
            max_runs,
            cache: RefCell::new(None),
            best: RefCell::new(None),
            failure: RefCell::new(None),
            stepped_back: RefCell::new(Vec::new()),
        }
    }

    /// Takes `r` as the residuals at the current point (the start, x = 1), without a run.
    fn remember(&self, r: &DVector<f64>) {
        *self.best.borrow_mut() = Some((r.norm_squared(), self.external(&self.x)));
        *self.cache.borrow_mut() = Some((self.x.clone(), r.clone()));
    }

    /// The parameters at `x`, projected into their ranges.
    fn external(&self, x: &DVector<f64>) -> Vec<f64> {
        x.iter().zip(&self.scale).zip(&self.eval.bounds).map(|((&x, &s), &[a, b])| (x * s).clamp(a, b)).collect()
    }

    /// The residuals at parameters `p`, counted against the budget; `None` (and why
    /// kept in `failure`) if the run failed or the budget is spent.
    fn run(&self, p: &[f64]) -> Option<DVector<f64>> {
        if self.eval.runs.get() >= self.max_runs {
            *self.failure.borrow_mut() = Some(format!("not converged: the budget of {} runs is spent", self.max_runs));
            return None;
        }
        match self.eval.simulate(p) {
            Ok(s) => {
                let r = self.eval.residuals(&s);
                let ssq = r.norm_squared();
                let mut best = self.best.borrow_mut();
                if best.as_ref().is_none_or(|(b, _)| ssq < *b) {
                    *best = Some((ssq, p.to_vec()));
                }
                Some(r)
            }
            Err(e) => {
                let shown: Vec<String> = self
                    .eval
                    .setup
                    .fit
                    .iter()
                    .zip(p)
                    .map(|(n, v)| format!("{n} = {}", crate::naming::number(*v)))
                    .collect();
                let why = format!("the run at {} failed: {e}", shown.join(", "));
                *self.failure.borrow_mut() = Some(format!("not converged: {why}"));
                self.stepped_back.borrow_mut().push(why);
                None
            }
        }
    }

    /// The residuals at `x`, from the cache if it was the last point.
    fn residuals_at(&self, x: &DVector<f64>) -> Option<DVector<f64>> {
        if let Some((cx, r)) = &*self.cache.borrow() {
            if cx == x {
                return Some(r.clone());
            }
        }
        let r = self.run(&self.external(x))?;
        *self.cache.borrow_mut() = Some((x.clone(), r.clone()));
        Some(r)
    }
}

/// How much worse than the last good point a trial point whose run failed is made to
/// look, so that LM rejects the step and shrinks its trust region instead of ending.
const FAILED_RUN_PENALTY: f64 = 1e3;

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, '_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let budget_left = self.eval.runs.get() < self.max_runs;
        match self.residuals_at(&self.x) {
            Some(r) => Some(r),
            // A trial point whose run failed (a friction beyond which the threads' forces
            // have no solution, say): a step back, from the last good point's residuals.
            None if budget_left => self.cache.borrow().as_ref().map(|(_, r)| r * FAILED_RUN_PENALTY),
            None => None,
        }
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let r = self.residuals_at(&self.x)?;
        let p = self.external(&self.x);
        let mut jacobian = DMatrix::zeros(r.len(), p.len());
        for j in 0..p.len() {
            let [a, b] = self.eval.bounds[j];
            let h = self.eval.step(&p, j);
            let h = if p[j] + h > b { -h.min(p[j] - a) } else { h };
            let mut q = p.clone();
            q[j] += h;
            let rj = self.run(&q)?;
            // dp/dx = p₀ (zero beyond a bound, where the projection holds p).
            let inside = (self.x[j] * self.scale[j] - p[j]).abs() == 0.0;
            let dp_dx = if inside { self.scale[j] } else { 0.0 };
            jacobian.set_column(j, &((rj - &r) * (dp_dx / h)));
        }
        Some(jacobian)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lab test 1's recording fitted in `A1Min`, the lower actuator's shortest length,
    /// started at 0.70 m: the initial pose puts the actuator at 709.3 mm, so a trial
    /// point above that has no run (the scenario's pose is outside the stroke).
    fn a1min_setup() -> (CalibrationSetup, Recording) {
        let mut setup = CalibrationSetup::new(Scenario::built_in("lab-test-1").unwrap(), &["A1Min"]);
        setup.fixed = vec![("A1Min".into(), 0.70)];
        (setup, Recording::built_in("lab-test-1", false).unwrap().unwrap())
    }

    #[test]
    fn a_trial_point_whose_run_fails_is_a_step_back_from_the_last_good_residuals() {
        let (setup, recording) = a1min_setup();
        let eval = Evaluator::new(&setup, &recording).unwrap();
        assert_eq!(eval.start, [0.70]);
        let mut problem = Problem::new(&eval, &eval.start, 100);
        let good = problem.residuals().expect("the start runs");
        assert!(good.norm() > 0.0);
        // 0.72 m: outside the stroke at the initial pose.
        problem.set_params(&DVector::from_element(1, 0.72 / 0.70));
        let stepped = problem.residuals().expect("a step back, not the end of the fit");
        assert_eq!(stepped, &good * FAILED_RUN_PENALTY);
        let why = problem.stepped_back.borrow().clone();
        assert_eq!(why.len(), 1);
        assert!(
            why[0].starts_with("the run at A1Min = 0.72") && why[0].contains("outside its stroke 720.0-946.0 mm"),
            "{why:?}"
        );
        // With the budget spent a failure ends the fit.
        let spent = Problem::new(&eval, &eval.start, eval.runs.get());
        assert!(spent.residuals().is_none());
        assert!(spent.failure.borrow().as_deref().is_some_and(|f| f.contains("budget")));
    }

    #[test]
    fn a_start_the_run_before_the_fit_evaluated_is_not_run_again() {
        let (setup, recording) = a1min_setup();
        let eval = Evaluator::new(&setup, &recording).unwrap();
        let before = eval.residuals(&eval.simulate(&eval.start).unwrap());
        let runs = eval.runs.get();
        let problem = Problem::new(&eval, &eval.start, 100);
        problem.remember(&before);
        assert_eq!(problem.residuals().unwrap(), before);
        assert_eq!(eval.runs.get(), runs, "no run taken");
        // And the same as the start's own run.
        let fresh = Problem::new(&eval, &eval.start, 100);
        assert_eq!(fresh.residuals().unwrap(), before);
        assert_eq!(eval.runs.get(), runs + 1);
    }
}
