//! The Rosenbrock-W method ROS34PW2 (J. Rang, L. Angermann, "New Rosenbrock W-methods of
//! order 3 for partial differential algebraic equations of index 1", BIT 45 (2005)
//! 761-787), adaptive, with dense output and located events, for the crane with its
//! lumped wire ([`crate::sim::solver::Method::Ros34pw2`]).
//!
//! A Rosenbrock method solves four linear systems a step with one matrix,
//! W = I/(γh) − A, and no Newton iteration: the stiff spring of a wire element that turns
//! within a step, which makes ESDIRK34's Newton iterations fail (README, "The solver on
//! the wire"), costs accuracy here, which the error estimate sees and the step size
//! answers. A *W*-method keeps its order 3 whatever A is, so A is a finite-difference
//! Jacobian kept over many steps (renewed after a rejected step and when it grows old),
//! and W is factorized again only when the step has changed by more than a quarter
//! since: with the old factors the step is still a W-step, with A = J + δ·I.
//!
//! The scheme is written in the transformed variables uᵢ = Σⱼ γᵢⱼ kⱼ of Hairer and
//! Wanner (Solving ODEs II, section IV.7, eq. 7.25), whose coefficients are derived
//! here from the paper's α, γ, b and b̂; the time derivative of the right-hand side is
//! not used (for a W-method this is the method applied to the autonomous form with
//! A's time column zero). The embedded solution (order 2) gives the error estimate;
//! the dense output is the cubic Hermite interpolant between the steps' ends (f is
//! evaluated there anyway, as the next step's first stage).

#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use std::rc::Rc;

use diffsol::{DiffsolError, OdeSolverStopReason};

use crate::sim::integrator::DynHybrid;
use crate::sim::linear_solver::SparseAwareLu;
use crate::sim::solver::{Segment, Shared};

/// The coefficients of ROS34PW2 in the transformed variables.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Tableau {
    /// The diagonal γ.
    gamma: f64,
    /// Stage i is evaluated at x + Σⱼ a\[i\]\[j\] uⱼ ...
    a: [[f64; 4]; 4],
    /// ... and its right-hand side gains Σⱼ c\[i\]\[j\]/h uⱼ.
    c: [[f64; 4]; 4],
    /// Stage i's time is t + alpha\[i\]·h.
    alpha: [f64; 4],
    /// x₁ = x₀ + Σ m\[i\] uᵢ.
    m: [f64; 4],
    /// The error estimate Σ e\[i\] uᵢ (the order-3 minus the embedded order-2 solution).
    e: [f64; 4],
}

impl Tableau {
    /// ROS34PW2's coefficients (Rang & Angermann 2005, with the paper's digits),
    /// transformed.
    #[allow(clippy::excessive_precision)]
    pub(crate) fn ros34pw2() -> Tableau {
        let gamma = 4.358_665_215_084_590e-1;
        let alpha = [
            [0.0, 0.0, 0.0, 0.0],
            [8.717_330_430_169_180_1e-1, 0.0, 0.0, 0.0],
            [8.445_706_001_536_942_3e-1, -1.129_906_423_648_418_5e-1, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ];
        let gammas = [
            [gamma, 0.0, 0.0, 0.0],
            [-8.717_330_430_169_180_1e-1, gamma, 0.0, 0.0],
            [-9.033_805_701_304_408_2e-1, 5.418_067_238_809_532_6e-2, gamma, 0.0],
            [2.421_238_070_609_534_6e-1, -1.223_250_583_904_514_7, 5.452_602_553_351_021_4e-1, gamma],
        ];
        let b = [2.421_238_070_609_534_6e-1, -1.223_250_583_904_514_7, 1.545_260_255_335_102_0, gamma];
        let b_hat = [3.781_090_314_581_936_9e-1, -9.604_229_221_242_317_8e-2, 0.5, 2.179_332_607_542_295_0e-1];
        Tableau::transformed(gamma, &alpha, &gammas, &b, &b_hat)
    }

    /// The transformed coefficients (Hairer & Wanner II, eq. 7.25): with G the lower
    /// triangular γᵢⱼ, a = α·G⁻¹, c = diag(1/γ) − G⁻¹ (below the diagonal),
    /// m = bᵀ·G⁻¹ and m̂ = b̂ᵀ·G⁻¹.
    fn transformed(
        gamma: f64,
        alpha: &[[f64; 4]; 4],
        gammas: &[[f64; 4]; 4],
        b: &[f64; 4],
        b_hat: &[f64; 4],
    ) -> Tableau {
        // G⁻¹ by forward substitution, column by column.
        let mut inverse = [[0.0; 4]; 4];
        for j in 0..4 {
            for i in j..4 {
                let unit = if i == j { 1.0 } else { 0.0 };
                let sum: f64 = (j..i).map(|k| gammas[i][k] * inverse[k][j]).sum();
                inverse[i][j] = (unit - sum) / gammas[i][i];
            }
        }
        let mut tableau =
            Tableau { gamma, a: [[0.0; 4]; 4], c: [[0.0; 4]; 4], alpha: [0.0; 4], m: [0.0; 4], e: [0.0; 4] };
        for i in 0..4 {
            tableau.alpha[i] = alpha[i].iter().sum();
            for j in 0..i {
                tableau.a[i][j] = (j..i).map(|k| alpha[i][k] * inverse[k][j]).sum();
                tableau.c[i][j] = -inverse[i][j];
            }
            let m: f64 = (i..4).map(|k| b[k] * inverse[k][i]).sum();
            let m_hat: f64 = (i..4).map(|k| b_hat[k] * inverse[k][i]).sum();
            tableau.m[i] = m;
            tableau.e[i] = m - m_hat;
        }
        tableau
    }
}

/// When the Jacobian is renewed and W factorized again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Policy {
    /// Most accepted steps a Jacobian is kept for.
    pub max_jacobian_age: u32,
    /// W is factorized again when the step differs from the factorized one by more
    /// than this fraction.
    pub refactor_ratio: f64,
    /// Rejections in a row after which the Jacobian is renewed.
    pub rejections_before_renewal: u32,
    /// Largest growth of the step from one step to the next.
    pub max_growth: f64,
}

impl Default for Policy {
    fn default() -> Self {
        Policy { max_jacobian_age: 50, refactor_ratio: 0.25, rejections_before_renewal: 1, max_growth: 5.0 }
    }
}

/// Counts of a run's work.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Statistics {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejections: u64,
    /// Finite-difference Jacobians.
    pub jacobians: u64,
    /// Factorizations of W.
    pub factorizations: u64,
    /// Right-hand sides, the Jacobians' included.
    pub evaluations: u64,
}

/// The adaptive ROS34PW2 integrator of ẋ = f(t, x), without events: `f` is passed to
/// each call and writes ẋ into its last argument, returning `false` when it failed.
#[derive(Debug, Clone)]
pub(crate) struct Ros34pw2 {
    tableau: Tableau,
    policy: Policy,
    n: usize,
    relative: f64,
    absolute: Vec<f64>,
    /// The time, state and rate at the end of the last step.
    t: f64,
    x: Vec<f64>,
    f: Vec<f64>,
    /// The same at its start, for the dense output.
    t_previous: f64,
    x_previous: Vec<f64>,
    f_previous: Vec<f64>,
    /// The next step to try \[s\].
    h: f64,
    stop: Option<f64>,
    /// A, column-major, and whether it was taken at the present state; its age in
    /// accepted steps.
    jacobian: Vec<f64>,
    jacobian_fresh: bool,
    jacobian_age: u32,
    consecutive_rejections: u32,
    /// The factors of W and the step they were taken for (NaN: none).
    lu: SparseAwareLu,
    factored_h: f64,
    stages: [Vec<f64>; 4],
    work: Vec<f64>,
    rate: Vec<f64>,
    next: Vec<f64>,
    statistics: Statistics,
}

impl Ros34pw2 {
    /// An integrator from `(t0, x0)` with the relative tolerance `relative` and the
    /// absolute tolerances `absolute` (one per state). Call [`Ros34pw2::start`] first.
    pub(crate) fn new(t0: f64, x0: &[f64], relative: f64, absolute: Vec<f64>, policy: Policy) -> Ros34pw2 {
        let n = x0.len();
        assert_eq!(absolute.len(), n, "an absolute tolerance per state");
        Ros34pw2 {
            tableau: Tableau::ros34pw2(),
            policy,
            n,
            relative,
            absolute,
            t: t0,
            x: x0.to_vec(),
            f: vec![0.0; n],
            t_previous: t0,
            x_previous: x0.to_vec(),
            f_previous: vec![0.0; n],
            h: 0.0,
            stop: None,
            jacobian: vec![0.0; n * n],
            jacobian_fresh: false,
            jacobian_age: 0,
            consecutive_rejections: 0,
            lu: SparseAwareLu::with_order(n),
            factored_h: f64::NAN,
            stages: std::array::from_fn(|_| vec![0.0; n]),
            work: vec![0.0; n],
            rate: vec![0.0; n],
            next: vec![0.0; n],
            statistics: Statistics::default(),
        }
    }

    /// The time reached.
    pub(crate) fn time(&self) -> f64 {
        self.t
    }

    /// The state reached.
    pub(crate) fn state(&self) -> &[f64] {
        &self.x
    }

    /// The work done so far.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn statistics(&self) -> Statistics {
        self.statistics
    }

    /// The weighted RMS norm of `v` against the tolerances at the states `x` and `y`.
    fn norm(&self, v: &[f64], x: &[f64], y: &[f64]) -> f64 {
        let sum: f64 = (0..self.n)
            .map(|i| {
                let scale = self.absolute[i] + self.relative * x[i].abs().max(y[i].abs());
                (v[i] / scale).powi(2)
            })
            .sum();
        (sum / self.n.max(1) as f64).sqrt()
    }

    /// Evaluates f at the start and chooses the first step (Hairer, Nørsett & Wanner I,
    /// section II.4: from the sizes of x, f and f's change over an Euler step).
    pub(crate) fn start(&mut self, f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> bool) -> Result<(), DiffsolError> {
        let (t, n) = (self.t, self.n);
        self.evaluate(f, t, None)?;
        self.f.copy_from_slice(&self.rate);
        let d0 = self.norm(&self.x, &self.x, &self.x);
        let d1 = self.norm(&self.f, &self.x, &self.x);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        for i in 0..n {
            self.work[i] = self.x[i] + h0 * self.f[i];
        }
        self.evaluate(f, t + h0, Some(()))?;
        for i in 0..n {
            self.next[i] = (self.rate[i] - self.f[i]) / h0;
        }
        let d2 = self.norm(&self.next, &self.x, &self.x);
        let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(1.0 / 4.0) };
        self.h = (100.0 * h0).min(h1);
        self.jacobian_fresh = false;
        self.factored_h = f64::NAN;
        Ok(())
    }

    /// f at `t` and the state (`work` if `shifted`, else `x`) into `rate`.
    fn evaluate(
        &mut self,
        f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> bool,
        t: f64,
        shifted: Option<()>,
    ) -> Result<(), DiffsolError> {
        self.statistics.evaluations += 1;
        let x = if shifted.is_some() { &self.work } else { &self.x };
        if f(t, x, &mut self.rate) {
            Ok(())
        } else {
            Err(DiffsolError::Other(format!("the right-hand side failed at t = {t} s")))
        }
    }

    /// A finite-difference Jacobian at the present state, column by column.
    fn renew_jacobian(&mut self, f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> bool) -> Result<(), DiffsolError> {
        let n = self.n;
        self.work.copy_from_slice(&self.x);
        for j in 0..n {
            let delta = f64::EPSILON.sqrt() * (1.0 + self.x[j].abs());
            self.work[j] = self.x[j] + delta;
            // The step as it is represented.
            let delta = self.work[j] - self.x[j];
            self.evaluate(f, self.t, Some(()))?;
            for i in 0..n {
                self.jacobian[j * n + i] = (self.rate[i] - self.f[i]) / delta;
            }
            self.work[j] = self.x[j];
        }
        self.statistics.jacobians += 1;
        self.jacobian_fresh = true;
        self.jacobian_age = 0;
        self.factored_h = f64::NAN;
        Ok(())
    }

    /// Factorizes W = I/(γh) − A for the step `h`.
    fn factorize(&mut self, h: f64) -> Result<(), DiffsolError> {
        let (n, shift) = (self.n, 1.0 / (self.tableau.gamma * h));
        let jacobian = &self.jacobian;
        self.lu.factorize(|i, j| if i == j { shift - jacobian[j * n + i] } else { -jacobian[j * n + i] });
        if self.lu.is_singular() {
            return Err(DiffsolError::Other("the Rosenbrock matrix is singular".into()));
        }
        self.factored_h = h;
        self.statistics.factorizations += 1;
        Ok(())
    }

    /// Sets the time the integrator must stop at exactly.
    pub(crate) fn set_stop_time(&mut self, stop: f64) -> Result<(), DiffsolError> {
        if stop < self.t {
            return Err(DiffsolError::Other(format!("the stop time {stop} s is behind the solver's {} s", self.t)));
        }
        self.stop = Some(stop);
        Ok(())
    }

    /// One accepted step (rejected tries are repeated with shorter steps); returns
    /// whether it ended on the stop time.
    pub(crate) fn step(&mut self, f: &mut impl FnMut(f64, &[f64], &mut [f64]) -> bool) -> Result<bool, DiffsolError> {
        let n = self.n;
        let mut rejected = false;
        loop {
            let mut h = self.h;
            let mut at_stop = false;
            if let Some(stop) = self.stop {
                let left = stop - self.t;
                if h >= left * (1.0 - 1e-12) {
                    (h, at_stop) = (left, true);
                } else if h > 0.5 * left {
                    // Two even steps rather than a long one and a sliver.
                    h = 0.5 * left;
                }
            }
            if !(h > 1e-14 * (1.0 + self.t.abs())) {
                return Err(DiffsolError::Other(format!("the step size fell to {h:e} s at t = {} s", self.t)));
            }
            if !self.jacobian_fresh && (self.jacobian_age >= self.policy.max_jacobian_age || self.factored_h.is_nan()) {
                self.renew_jacobian(f)?;
            }
            let ratio = h / self.factored_h;
            if self.factored_h.is_nan() || (ratio - 1.0).abs() > self.policy.refactor_ratio {
                self.factorize(h)?;
            }
            let tableau = self.tableau.clone();
            for s in 0..4 {
                if s == 0 {
                    self.rate.copy_from_slice(&self.f);
                } else {
                    for i in 0..n {
                        let mut v = self.x[i];
                        for j in 0..s {
                            v += tableau.a[s][j] * self.stages[j][i];
                        }
                        self.work[i] = v;
                    }
                    self.evaluate(f, self.t + tableau.alpha[s] * h, Some(()))?;
                }
                let (done, rest) = self.stages.split_at_mut(s);
                let u = &mut rest[0];
                for i in 0..n {
                    let mut v = self.rate[i];
                    for (j, stage) in done.iter().enumerate() {
                        v += tableau.c[s][j] / h * stage[i];
                    }
                    u[i] = v;
                }
                self.lu.solve_in(u);
            }
            for i in 0..n {
                let (mut x, mut e) = (self.x[i], 0.0);
                for s in 0..4 {
                    x += tableau.m[s] * self.stages[s][i];
                    e += tableau.e[s] * self.stages[s][i];
                }
                self.next[i] = x;
                self.work[i] = e;
            }
            let error = self.norm(&self.work, &self.x, &self.next);
            if error.is_finite() && error <= 1.0 {
                let t_new = if at_stop { self.stop.expect("stopping at it") } else { self.t + h };
                std::mem::swap(&mut self.x_previous, &mut self.x);
                std::mem::swap(&mut self.f_previous, &mut self.f);
                self.t_previous = self.t;
                std::mem::swap(&mut self.x, &mut self.next);
                self.t = t_new;
                self.evaluate(f, t_new, None)?;
                std::mem::swap(&mut self.f, &mut self.rate);
                self.statistics.steps += 1;
                self.jacobian_fresh = false;
                self.jacobian_age += 1;
                // Error ∝ h³ (the embedded solution's order 2).
                self.consecutive_rejections = 0;
                let max_grow = self.policy.max_growth;
                let grow = if error == 0.0 { max_grow } else { (0.9 * error.powf(-1.0 / 3.0)).clamp(0.2, max_grow) };
                let grow = if rejected { grow.min(1.0) } else { grow };
                // The step as tried when it was cut to the stop time.
                let base = if at_stop { self.h.max(h) } else { h };
                self.h = base * grow;
                if at_stop {
                    self.stop = None;
                }
                return Ok(at_stop);
            }
            self.statistics.rejections += 1;
            rejected = true;
            let shrink = if error.is_finite() { (0.9 * error.powf(-1.0 / 3.0)).clamp(0.1, 0.9) } else { 0.25 };
            self.h = h * shrink;
            self.consecutive_rejections += 1;
            if !self.jacobian_fresh && self.consecutive_rejections >= self.policy.rejections_before_renewal {
                self.renew_jacobian(f)?;
            }
        }
    }

    /// The dense output at `t` (cubic Hermite on the last step) into `out`.
    pub(crate) fn interpolate(&self, t: f64, out: &mut [f64]) {
        let h = self.t - self.t_previous;
        if h <= 0.0 {
            out.copy_from_slice(&self.x);
            return;
        }
        let s = (t - self.t_previous) / h;
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        for (i, o) in out.iter_mut().enumerate() {
            *o = h00 * self.x_previous[i] + h * h10 * self.f_previous[i] + h01 * self.x[i] + h * h11 * self.f[i];
        }
    }

    /// The start of the last step.
    pub(crate) fn previous_time(&self) -> f64 {
        self.t_previous
    }
}

/// A segment of a [`crate::sim::solver::HybridSolver`] on ROS34PW2, with its events
/// located on the dense output (the modified secant method of SUNDIALS, as diffsol's
/// root finder does).
pub(crate) struct RosenbrockSegment<S: DynHybrid> {
    shared: Rc<Shared<S>>,
    method: Ros34pw2,
    /// The event functions at the last step's end, then at its start while locating.
    g0: Vec<f64>,
    g1: Vec<f64>,
    g_mid: Vec<f64>,
    x_mid: Vec<f64>,
    started: bool,
}

impl<S: DynHybrid> RosenbrockSegment<S> {
    /// A segment from `(t0, x0)`.
    pub(crate) fn new(shared: Rc<Shared<S>>, t0: f64, x0: &[f64], relative: f64, absolute: Vec<f64>) -> Self {
        let events = shared.system.borrow().event_count();
        let n = x0.len();
        RosenbrockSegment {
            shared,
            method: Ros34pw2::new(t0, x0, relative, absolute, Policy::default()),
            g0: vec![0.0; events],
            g1: vec![0.0; events],
            g_mid: vec![0.0; events],
            x_mid: vec![0.0; n],
            started: false,
        }
    }

    fn events(shared: &Shared<S>, t: f64, x: &[f64], out: &mut [f64]) {
        let result = shared.system.borrow_mut().events(t, x, out);
        if let Err(source) = result {
            shared.failure.borrow_mut().get_or_insert(crate::sim::integrator::IntegrationError::System { t, source });
            out.iter_mut().for_each(|v| *v = 1.0);
        }
    }

    /// The first event whose function changed sign over the last step, located to
    /// about 100 ε of the time.
    fn locate_event(&mut self) -> Option<(f64, usize)> {
        let (t0, t1) = (self.method.previous_time(), self.method.time());
        Self::events(&self.shared, t1, self.method.state(), &mut self.g1);
        let crossing = |g0: &[f64], g1: &[f64]| {
            let mut best: Option<(usize, f64)> = None;
            let mut zero = false;
            for (i, (&a, &b)) in g0.iter().zip(g1).enumerate() {
                zero |= b == 0.0;
                if a * b < 0.0 {
                    let fraction = (b / (b - a)).abs();
                    if best.is_none_or(|(_, f)| fraction > f) {
                        best = Some((i, fraction));
                    }
                }
            }
            (zero, best.map(|(i, _)| i))
        };
        let (zero, index) = crossing(&self.g0, &self.g1);
        let Some(mut index) = index else {
            std::mem::swap(&mut self.g0, &mut self.g1);
            return if zero {
                let i = (0..self.g0.len())
                    .min_by(|&a, &b| self.g0[a].abs().total_cmp(&self.g0[b].abs()))
                    .expect("an event function is zero");
                Some((t1, i))
            } else {
                None
            };
        };
        let (mut lo, mut hi) = (t0, t1);
        let tolerance = 100.0 * f64::EPSILON * (t1.abs() + (t1 - t0).abs());
        let mut weight = 1.0;
        let mut sides = [false, true];
        let mut iteration = 0;
        // g0 is the start's and g1 the end's; both move in as the bracket closes.
        while (hi - lo).abs() > tolerance {
            let (g_hi, g_lo) = (self.g1[index], self.g0[index]);
            let mut mid = hi - (hi - lo) * g_hi / (g_hi - weight * g_lo);
            let width = (hi - lo).abs();
            let fraction = if width / tolerance > 5.0 { 0.1 } else { 0.5 * tolerance / width };
            if (mid - lo).abs() < 0.5 * tolerance {
                mid = lo + fraction * (hi - lo);
            }
            if (hi - mid).abs() < 0.5 * tolerance {
                mid = hi - fraction * (hi - lo);
            }
            self.method.interpolate(mid, &mut self.x_mid);
            Self::events(&self.shared, mid, &self.x_mid, &mut self.g_mid);
            let (zero, lower) = crossing(&self.g0, &self.g_mid);
            if let Some(i) = lower {
                hi = mid;
                index = i;
                std::mem::swap(&mut self.g1, &mut self.g_mid);
            } else if zero {
                return Some((mid, index));
            } else {
                lo = mid;
                std::mem::swap(&mut self.g0, &mut self.g_mid);
            }
            sides[iteration % 2] = lower.is_some();
            if iteration >= 2 {
                weight = if sides[0] != sides[1] {
                    1.0
                } else if sides[0] {
                    0.5 * weight
                } else {
                    2.0 * weight
                };
            }
            iteration += 1;
        }
        Some((hi, index))
    }
}

impl<S: DynHybrid> Segment for RosenbrockSegment<S> {
    fn step(&mut self) -> Result<OdeSolverStopReason<f64>, DiffsolError> {
        let shared = self.shared.clone();
        let mut f = |t: f64, x: &[f64], y: &mut [f64]| {
            shared.eval(x, t, y);
            shared.failure.borrow().is_none()
        };
        if !self.started {
            self.method.start(&mut f)?;
            let t = self.method.time();
            Self::events(&self.shared, t, self.method.state(), &mut self.g0);
            self.started = true;
        }
        let at_stop = self.method.step(&mut f)?;
        if let Some((t, index)) = self.locate_event() {
            return Ok(OdeSolverStopReason::RootFound(t, index));
        }
        Ok(if at_stop { OdeSolverStopReason::TstopReached } else { OdeSolverStopReason::InternalTimestep })
    }
    fn set_stop_time(&mut self, t: f64) -> Result<(), DiffsolError> {
        self.method.set_stop_time(t)
    }
    fn time(&self) -> f64 {
        self.method.time()
    }
    fn state_into(&self, out: &mut [f64]) {
        out.copy_from_slice(self.method.state())
    }
    fn interpolate_into(&mut self, t: f64, out: &mut [f64]) -> Result<(), DiffsolError> {
        self.method.interpolate(t, out);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order conditions of a W-method of order 3 (Hairer & Wanner II, table 7.1 with
    /// the W-method's extra conditions of section IV.7), checked on the paper's table in
    /// its original variables, recovered from the transformed one: a wrong entry in either
    /// breaks them.
    #[test]
    fn ros34pw2_satisfies_the_order_conditions() {
        let t = Tableau::ros34pw2();
        // Back to the original variables: G = (diag(1/γ) − C)⁻¹, α = a·G, b = m·G.
        let mut g_inverse = [[0.0; 4]; 4];
        for i in 0..4 {
            g_inverse[i][i] = 1.0 / t.gamma;
            for j in 0..i {
                g_inverse[i][j] = -t.c[i][j];
            }
        }
        let mut g = [[0.0; 4]; 4];
        for j in 0..4 {
            for i in j..4 {
                let unit = if i == j { 1.0 } else { 0.0 };
                let sum: f64 = (j..i).map(|k| g_inverse[i][k] * g[k][j]).sum();
                g[i][j] = (unit - sum) / g_inverse[i][i];
            }
        }
        let alpha: Vec<Vec<f64>> =
            (0..4).map(|i| (0..4).map(|j| (0..4).map(|k| t.a[i][k] * g[k][j]).sum()).collect()).collect();
        let b: Vec<f64> = (0..4).map(|j| (0..4).map(|k| t.m[k] * g[k][j]).sum()).collect();
        let gamma = t.gamma;
        // β = α + G (with the diagonal), β'ᵢ = Σⱼ<ᵢ βᵢⱼ, αᵢ = Σⱼ αᵢⱼ.
        let beta = |i: usize, j: usize| alpha[i][j] + g[i][j];
        let beta_sum = |i: usize| (0..i).map(|j| beta(i, j)).sum::<f64>();
        let alpha_sum = |i: usize| (0..i).map(|j| alpha[i][j]).sum::<f64>();
        let sum = |f: &dyn Fn(usize) -> f64| (0..4).map(f).sum::<f64>();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-14;
        assert!(close(sum(&|i| b[i]), 1.0));
        assert!(close(sum(&|i| b[i] * beta_sum(i)), 0.5 - gamma));
        assert!(close(sum(&|i| b[i] * alpha_sum(i).powi(2)), 1.0 / 3.0));
        let bbb = sum(&|i| b[i] * (0..i).map(|j| beta(i, j) * beta_sum(j)).sum::<f64>());
        assert!(close(bbb, 1.0 / 6.0 - gamma + gamma * gamma));
        // The W-method's conditions: with A ≠ J the α- and γ-parts enter separately.
        assert!(close(sum(&|i| b[i] * alpha_sum(i)), 0.5));
        let gamma_sum = |i: usize| (0..i).map(|j| g[i][j]).sum::<f64>();
        assert!(close(sum(&|i| b[i] * gamma_sum(i)), -gamma));
        let aa = sum(&|i| b[i] * (0..i).map(|j| alpha[i][j] * alpha_sum(j)).sum::<f64>());
        assert!(close(aa, 1.0 / 6.0));
        let ag = sum(&|i| b[i] * (0..i).map(|j| alpha[i][j] * gamma_sum(j)).sum::<f64>());
        assert!(close(ag, -gamma / 2.0));
        let ga = sum(&|i| b[i] * (0..i).map(|j| g[i][j] * alpha_sum(j)).sum::<f64>());
        assert!(close(ga, -gamma / 2.0));
        let gg = sum(&|i| b[i] * (0..i).map(|j| g[i][j] * gamma_sum(j)).sum::<f64>());
        assert!(close(gg, gamma * gamma));
    }

    /// A nonlinear test problem with a known solution: the Prothero-Robinson equation
    /// ẋ = λ (x − φ(t)) + φ'(t) in two components, coupled so the Jacobian is not
    /// diagonal, with φ = (sin t, cos t): x = φ for all t when x(0) = φ(0).
    fn prothero_robinson(lambda: f64) -> impl FnMut(f64, &[f64], &mut [f64]) -> bool {
        move |t, x, y| {
            let (p, dp) = ([t.sin(), t.cos()], [t.cos(), -t.sin()]);
            let (e0, e1) = (x[0] - p[0], x[1] - p[1]);
            y[0] = lambda * e0 + 0.3 * e1 + e0 * e0 + dp[0];
            y[1] = 0.3 * e0 + lambda * e1 + dp[1];
            true
        }
    }

    /// The global error of fixed steps `h` to t = 1 with A = scale·J (a wrong matrix
    /// when scale ≠ 1).
    fn fixed_step_error(lambda: f64, h: f64, scale: f64) -> f64 {
        let mut f = prothero_robinson(lambda);
        let mut method = Ros34pw2::new(0.0, &[0.0, 1.0], 1.0, vec![1.0; 2], Policy::default());
        method.start(&mut f).unwrap();
        let steps = (1.0 / h).round() as usize;
        for _ in 0..steps {
            method.renew_jacobian(&mut f).unwrap();
            method.jacobian.iter_mut().for_each(|v| *v *= scale);
            method.factorize(h).unwrap();
            method.h = h;
            // A huge tolerance: every step is accepted as tried.
            method.relative = 1e30;
            method.step(&mut f).unwrap();
        }
        let x = method.state();
        ((x[0] - 1f64.sin()).powi(2) + (x[1] - 1f64.cos()).powi(2)).sqrt()
    }

    /// Order 3 with the exact Jacobian and with a wrong one (the W-method's property),
    /// measured by halving the step on a non-stiff problem.
    #[test]
    fn ros34pw2_converges_with_order_three_whatever_the_matrix() {
        for scale in [1.0, 0.5, 0.0] {
            let e1 = fixed_step_error(-1.0, 0.05, scale);
            let e2 = fixed_step_error(-1.0, 0.025, scale);
            let order = (e1 / e2).log2();
            assert!((2.8..3.4).contains(&order), "scale {scale}: order {order} ({e1:e}, {e2:e})");
        }
    }

    /// On a stiff problem (λ = −10⁶) with the exact Jacobian the steps far longer than
    /// 1/|λ| stay stable and accurate (L-stability, stiff accuracy).
    #[test]
    fn ros34pw2_is_stable_and_accurate_on_a_stiff_problem() {
        let error = fixed_step_error(-1e6, 0.01, 1.0);
        assert!(error < 1e-6, "error {error:e}");
    }

    /// The adaptive run meets its tolerance on the stiff problem, and the dense output
    /// between steps matches the solution to the same order.
    #[test]
    fn adaptive_ros34pw2_meets_its_tolerance_and_interpolates() {
        let mut f = prothero_robinson(-1e4);
        let mut method = Ros34pw2::new(0.0, &[0.0, 1.0], 1e-8, vec![1e-8; 2], Policy::default());
        method.start(&mut f).unwrap();
        method.set_stop_time(2.0).unwrap();
        let mut worst: f64 = 0.0;
        let mut out = [0.0; 2];
        loop {
            let at_stop = method.step(&mut f).unwrap();
            let (t0, t1) = (method.previous_time(), method.time());
            for k in 1..4 {
                let t = t0 + (t1 - t0) * k as f64 / 4.0;
                method.interpolate(t, &mut out);
                worst = worst.max((out[0] - t.sin()).abs()).max((out[1] - t.cos()).abs());
            }
            if at_stop {
                break;
            }
        }
        assert_eq!(method.time(), 2.0);
        let x = method.state();
        assert!((x[0] - 2f64.sin()).abs() < 1e-6 && (x[1] - 2f64.cos()).abs() < 1e-6, "{x:?}");
        assert!(worst < 1e-5, "interpolation error {worst:e}");
        let stats = method.statistics();
        assert!(stats.steps < 2000, "{stats:?}");
    }
}
