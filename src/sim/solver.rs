//! The default integrator: diffsol's variable-order BDF, adaptive and error-controlled,
//! for the stiff crane (motor electrical time constants of 0.8 ms, a current limiter
//! that acts within a microsecond, friction slopes s = 100-1000), or diffsol's ESDIRK34
//! ([`Method`]) for the crane with the lumped wire, whose lightly damped stiff modes BDF
//! of high order cannot step over. Any [`System`] runs on either; the Jacobian-vector
//! products they need come from directional finite differences of the right-hand
//! side. Errors of the right-hand side stop the run with their time. (The segments
//! below are named after BDF, the default; they are the chosen method's.)
//!
//! Systems with discrete modes ([`Hybrid`]) run segment by segment: each segment ends
//! at the next time breakpoint (the solver stops exactly there) or at an event, which
//! diffsol's root finding locates on the step's interpolant; the modes switch and a
//! fresh BDF starts from the located state.
//!
//! [`HybridSolver`] keeps the BDF of the current segment between calls of
//! [`HybridSolver::advance_to`], so a run advanced in short chunks steps as one run
//! does, only landing on every chunk's end; [`HybridSolver::restart`] starts a new
//! segment where inputs changed. [`integrate_hybrid`] is one call of it.

use std::cell::{Cell, RefCell};
use std::rc::Rc;

use diffsol::ode_solver::OdeSolverStatistics;
use diffsol::{
    DiffsolError, NalgebraLU, NalgebraMat, OdeBuilder, OdeEquations, OdeSolverMethod, OdeSolverStopReason, Op, Vector,
};
use nalgebra::SVector;

use crate::sim::integrator::{
    settle_events, Borrowed, DynHybrid, DynSystem, Fixed, Hybrid, IntegrationError, Smooth, System,
};
use crate::sim::jacobian::{DifferenceJacobian, JacobianStructure};
use knuckle_sparse_lu::SparseAwareLu;

#[cfg(feature = "lu-comparison")]
mod lu_comparison;

/// Why an adaptive run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SolverError<E: std::error::Error + 'static> {
    /// The right-hand side failed or the state diverged.
    #[error(transparent)]
    Integration(#[from] IntegrationError<E>),
    /// The solver itself failed (step size underflow, no convergence).
    #[error("the adaptive solver failed at t = {t} s: {message}")]
    Solver {
        /// Time reached \[s\].
        t: f64,
        /// diffsol's message.
        message: String,
    },
    /// The run went over its [`Budget`]: its steps collapsed or their count exploded.
    #[error(
        "the run stalled at t = {t:.6} s: {steps} steps, the last {window} of them {mean_step:.2e} s long on average"
    )]
    Budget {
        /// Time reached \[s\].
        t: f64,
        /// Steps taken.
        steps: u64,
        /// Steps the mean is taken over.
        window: u64,
        /// Mean step over them \[s\].
        mean_step: f64,
    },
}

/// What a run may spend: a run whose mean step over `window` steps falls below
/// `min_mean_step`, or that takes more than `max_steps`, stops with
/// [`SolverError::Budget`] instead of crawling for ever.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Steps the mean step is taken over.
    pub window: u64,
    /// Least mean step \[s\].
    pub min_mean_step: f64,
    /// Most steps of a run.
    pub max_steps: u64,
}

impl Default for Budget {
    /// 20 000 steps of at least 0.1 µs on average (the crane's fastest transients, the
    /// current limiter's, take a few hundred steps of about a microsecond), at most 10⁸
    /// steps: a stalled run stops within a fraction of a second of stalling.
    fn default() -> Self {
        Budget { window: 20_000, min_mean_step: 1e-7, max_steps: 100_000_000 }
    }
}

/// What an adaptive run's solver did, summed over its segments: where its time goes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolverStatistics {
    /// Segments: fresh starts of the method (the run's start, each breakpoint, event and
    /// restart).
    pub segments: u64,
    /// Accepted steps.
    pub steps: u64,
    /// Steps rejected by the local error test.
    pub rejected_steps: u64,
    /// Newton iterations.
    pub newton_iterations: u64,
    /// Newton solves that did not converge (the step is tried again, with a fresh
    /// Jacobian and then a shorter step).
    pub newton_failures: u64,
    /// Set-ups of the Newton iteration matrix (a factorization each).
    pub factorizations: u64,
    /// Evaluations of the right-hand side, those of the Jacobians included.
    pub right_hand_sides: u64,
    /// Of them, those of the finite-difference Jacobians (a directional difference per
    /// column, and the point's own value once).
    pub jacobian_evaluations: u64,
}

impl SolverStatistics {
    /// Adds the counts diffsol kept for one segment.
    fn add_segment(&mut self, s: &OdeSolverStatistics) {
        self.rejected_steps += s.number_of_error_test_failures as u64;
        self.newton_iterations += s.number_of_nonlinear_solver_iterations as u64;
        self.newton_failures += s.number_of_nonlinear_solver_fails as u64;
        self.factorizations += s.number_of_linear_solver_setups as u64;
    }
}

impl std::fmt::Display for SolverStatistics {
    /// One line: `2784 steps (58 rejected by the error test) in 3 segments, ...`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} steps ({} rejected by the error test) in {} segments, {} right-hand sides ({} for Jacobians), {} factorizations, {} Newton iterations ({} failed to converge)",
            self.steps,
            self.rejected_steps,
            self.segments,
            self.right_hand_sides,
            self.jacobian_evaluations,
            self.factorizations,
            self.newton_iterations,
            self.newton_failures
        )
    }
}

/// The implicit method of the adaptive solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// diffsol's variable-order BDF (orders 1-5): few right-hand sides per step and
    /// excellent on stiffness along the negative real axis (the motors' electrical time
    /// constants, the current limiter, the friction slopes), but beyond order 2 it is
    /// stable only in a sector around that axis (BDF5: 51.8°), so stiff modes that
    /// oscillate with little damping force its steps down.
    #[default]
    Bdf,
    /// diffsol's ESDIRK34 (Kværnø's four-stage singly diagonally implicit Runge-Kutta,
    /// order 3 with an embedded order 4): A- and L-stable, so the lightly damped,
    /// kilohertz axial modes of the lumped wire's inner nodes (damping ratio about 0.3
    /// at `sigma` = 10 N·s/m) do not limit its step; `pendulum-release` takes 1 521 steps
    /// with it against 19 724 with BDF at the same tolerances.
    Esdirk34,
}

impl Method {
    /// Every method.
    pub const ALL: [Method; 2] = [Method::Bdf, Method::Esdirk34];

    /// The method's name: `BDF` or `ESDIRK34`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Bdf => "BDF",
            Method::Esdirk34 => "ESDIRK34",
        }
    }

    /// The method named `name` in any case (`bdf`, `esdirk34`).
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name().eq_ignore_ascii_case(name))
    }
}

/// Tolerances and method of the adaptive solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance.
    pub relative: f64,
    /// Absolute tolerance of the positions and angles (m, rad; see
    /// [`DynSystem::is_position`]), and of every state when `absolute_rates` is `None`.
    pub absolute: f64,
    /// Absolute tolerance of the other states (velocities, momenta, currents, controller
    /// states), in their own units; `None` for `absolute`.
    pub absolute_rates: Option<f64>,
    /// The implicit method.
    pub method: Method,
}

impl std::fmt::Display for Tolerances {
    /// `ESDIRK34, relative 1e-8, absolute 1e-6 on positions and angles, 1e-5 on the other states`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // To 12 digits, so that a tolerance derived from another (1e-5 · 10) reads 1e-4.
        let short = |v: f64| format!("{v:.11e}").parse::<f64>().unwrap_or(v);
        write!(f, "{}, relative {:e}, absolute {:e}", self.method.name(), short(self.relative), short(self.absolute))?;
        match self.absolute_rates {
            Some(rates) => write!(f, " on positions and angles, {:e} on the other states", short(rates)),
            None => write!(f, " on every state"),
        }
    }
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances { relative: 1e-6, absolute: 1e-8, absolute_rates: None, method: Method::Bdf }
    }
}

/// Integrates the fixed-size `sys` from `(t0, x0)` to `t_end` with BDF, calling
/// `observe(t, x)` after every internal step (and at the start). `observe` returns
/// `false` to stop the run early. Returns the last time and state.
pub fn integrate_adaptive<const D: usize, S: System<D>>(
    sys: &mut S,
    t0: f64,
    x0: SVector<f64, D>,
    t_end: f64,
    tolerances: Tolerances,
    mut observe: impl FnMut(f64, &SVector<f64, D>) -> bool,
) -> Result<(f64, SVector<f64, D>), SolverError<S::Error>> {
    let mut fixed = Fixed::<S, D>(sys);
    let mut solver = HybridSolver::new(Smooth(&mut fixed), t0, x0.as_slice().to_vec(), tolerances);
    solver.advance_to(t_end, |_, t, x| observe(t, &SVector::from_column_slice(x)))?;
    Ok((solver.time(), SVector::from_column_slice(solver.state())))
}

/// Integrates the fixed-size hybrid system `sys` from `(t0, x0)` to `t_end` with BDF,
/// segment by segment (see the module documentation), calling `observe(sys, t, x)` at
/// the start, after every internal step, at every breakpoint and at every event.
/// `observe` returns `false` to stop early. Returns the last time and state.
pub fn integrate_hybrid<const D: usize, S: Hybrid<D>>(
    sys: &mut S,
    t0: f64,
    x0: SVector<f64, D>,
    t_end: f64,
    tolerances: Tolerances,
    mut observe: impl FnMut(&mut S, f64, &SVector<f64, D>) -> bool,
) -> Result<(f64, SVector<f64, D>), SolverError<S::Error>> {
    let mut solver = HybridSolver::new(Fixed::<S, D>(sys), t0, x0.as_slice().to_vec(), tolerances);
    solver.advance_to(t_end, |s, t, x| observe(s.0, t, &SVector::from_column_slice(x)))?;
    Ok((solver.time(), SVector::from_column_slice(solver.state())))
}

/// [`integrate_hybrid`] for a [`DynHybrid`] system, borrowed for the run.
pub fn integrate_hybrid_dyn<S: DynHybrid>(
    sys: &mut S,
    t0: f64,
    x0: &[f64],
    t_end: f64,
    tolerances: Tolerances,
    mut observe: impl FnMut(&mut S, f64, &[f64]) -> bool,
) -> Result<(f64, Vec<f64>), SolverError<S::Error>> {
    let mut solver = HybridSolver::new(Borrowed(sys), t0, x0.to_vec(), tolerances);
    solver.advance_to(t_end, |s, t, x| observe(s.0, t, x))?;
    Ok((solver.time(), solver.state().to_vec()))
}

/// What the solver's closures share with the [`HybridSolver`]: the system and the first
/// failure of its right-hand side or event functions.
struct Shared<S: DynSystem> {
    system: RefCell<S>,
    failure: RefCell<Option<IntegrationError<S::Error>>>,
    /// Right-hand sides evaluated, and those of them evaluated for Jacobian-vector
    /// products.
    evaluations: Cell<u64>,
    jacobian_evaluations: Cell<u64>,
    /// The difference Jacobian, its pattern kept over the segments.
    jacobian: RefCell<DifferenceJacobian>,
}

impl<S: DynSystem> Shared<S> {
    /// f(t, x) into `y`; a failure is recorded and gives NaN, which makes diffsol reject
    /// the step, and the failure is reported after it.
    fn eval(&self, x: &[f64], t: f64, y: &mut [f64]) {
        self.evaluations.set(self.evaluations.get() + 1);
        let result = self.system.borrow_mut().derivative(t, x, y);
        if let Err(source) = result {
            self.failure.borrow_mut().get_or_insert(IntegrationError::System { t, source });
            y.iter_mut().for_each(|v| *v = f64::NAN);
        }
    }
}

/// One segment's BDF, behind an object so that the closures' types need no name.
trait Segment {
    fn step(&mut self) -> Result<OdeSolverStopReason<f64>, DiffsolError>;
    fn set_stop_time(&mut self, t: f64) -> Result<(), DiffsolError>;
    fn time(&self) -> f64;
    fn state_into(&self, out: &mut [f64]);
    fn interpolate_into(&mut self, t: f64, out: &mut [f64]) -> Result<(), DiffsolError>;
    fn statistics(&self) -> OdeSolverStatistics;
}

/// One segment's method (BDF or ESDIRK34) on its problem, with its last interpolated
/// state, reused so that interpolating does not allocate.
struct SegmentMethod<Eqn, B, V> {
    solver: B,
    interpolated: Option<V>,
    _equations: std::marker::PhantomData<fn() -> Eqn>,
}

fn read<V: Vector<T = f64>>(y: &V, out: &mut [f64]) {
    for (i, v) in out.iter_mut().enumerate() {
        *v = y.get_index(i);
    }
}

impl<'a, Eqn, B, V> Segment for SegmentMethod<Eqn, B, V>
where
    V: Vector<T = f64>,
    Eqn: OdeEquations + Op<T = f64, V = V> + 'a,
    B: OdeSolverMethod<'a, Eqn>,
{
    fn step(&mut self) -> Result<OdeSolverStopReason<f64>, DiffsolError> {
        self.solver.step()
    }
    fn set_stop_time(&mut self, t: f64) -> Result<(), DiffsolError> {
        self.solver.set_stop_time(t)
    }
    fn time(&self) -> f64 {
        self.solver.state().t
    }
    fn state_into(&self, out: &mut [f64]) {
        read(self.solver.state().y, out)
    }
    fn interpolate_into(&mut self, t: f64, out: &mut [f64]) -> Result<(), DiffsolError> {
        match self.interpolated.as_mut() {
            Some(y) => self.solver.interpolate_inplace(t, y)?,
            None => self.interpolated = Some(self.solver.interpolate(t)?),
        }
        read(self.interpolated.as_ref().expect("interpolated above"), out);
        Ok(())
    }
    fn statistics(&self) -> OdeSolverStatistics {
        self.solver.get_statistics().clone()
    }
}

/// A segment's problem and the method that borrows it, in one value (ouroboros keeps
/// the problem where the borrow can rely on it).
#[ouroboros::self_referencing]
struct Live<'s, P: 's> {
    lifetime: std::marker::PhantomData<&'s ()>,
    problem: P,
    #[borrows(problem)]
    #[not_covariant]
    method: Box<dyn Segment + 'this>,
}

impl<'s, P: 's> Segment for Live<'s, P> {
    fn step(&mut self) -> Result<OdeSolverStopReason<f64>, DiffsolError> {
        self.with_method_mut(|m| m.step())
    }
    fn set_stop_time(&mut self, t: f64) -> Result<(), DiffsolError> {
        self.with_method_mut(|m| m.set_stop_time(t))
    }
    fn time(&self) -> f64 {
        self.with_method(|m| m.time())
    }
    fn state_into(&self, out: &mut [f64]) {
        self.with_method(|m| m.state_into(out))
    }
    fn interpolate_into(&mut self, t: f64, out: &mut [f64]) -> Result<(), DiffsolError> {
        self.with_method_mut(|m| m.interpolate_into(t, out))
    }
    fn statistics(&self) -> OdeSolverStatistics {
        self.with_method(|m| m.statistics())
    }
}

/// A BDF for the hybrid system `S` that can be advanced in calls (see the module
/// documentation): it owns the system, its time and state, and the BDF of the current
/// segment.
pub struct HybridSolver<'s, S: DynHybrid + 's> {
    shared: Rc<Shared<S>>,
    segment: Option<Box<dyn Segment + 's>>,
    /// The stop time the live segment was last given.
    stop: f64,
    t: f64,
    x: Vec<f64>,
    tolerances: Tolerances,
    started: bool,
    /// An event the live segment located after the reported time (by
    /// [`HybridSolver::advance_beyond`]): its time and index, handled when reached.
    pending_event: Option<(f64, usize)>,
    budget: Budget,
    /// Steps taken, and (steps, time) at the start of the current budget window.
    steps: u64,
    window: (u64, f64),
    /// The counts of the ended segments, and how many segments have begun (see
    /// [`HybridSolver::statistics`]).
    ended: SolverStatistics,
}

/// Ends the live segment of `segment`, if any, adding its counts to `ended`.
fn end_segment(segment: &mut Option<Box<dyn Segment + '_>>, ended: &mut SolverStatistics) {
    if let Some(live) = segment.take() {
        ended.add_segment(&live.statistics());
    }
}

/// Begins a segment of `sys` at `(t, x)` and settles its events there: at the start, a
/// breakpoint or a restart.
fn begin_segment<S: DynHybrid>(sys: &mut S, t: f64, x: &[f64]) -> Result<(), SolverError<S::Error>> {
    let wrap = |source| SolverError::from(IntegrationError::System { t, source });
    sys.begin_segment(t, x).map_err(wrap)?;
    settle_events(sys, t, x).map_err(wrap)
}

// SAFETY: the solver's only non-`Send` parts are the `Rc` of `shared` and the boxed
// segment. Every clone of that `Rc` lives in the closures of the segment's problem, which
// the solver owns and never hands out (`system` and `system_mut` lend the system itself
// only, for the length of a borrow of the solver), and the segment holds nothing but
// its BDF and that problem. Moving the solver moves every clone together, so no two
// threads ever hold clones of one `Rc`, and `S` itself is `Send`. An FMU needs this:
// importers such as libcosim step their instances from a thread pool.
unsafe impl<S: DynHybrid + Send> Send for HybridSolver<'static, S> {}

impl<'s, S: DynHybrid + 's> HybridSolver<'s, S> {
    /// A solver of `system` from `(t0, x0)` (`x0` of the system's dimension); nothing is
    /// evaluated until the first [`HybridSolver::advance_to`].
    pub fn new(system: S, t0: f64, x0: Vec<f64>, tolerances: Tolerances) -> Self {
        assert_eq!(x0.len(), system.dimension(), "the initial state has the system's dimension");
        HybridSolver {
            shared: Rc::new(Shared {
                // The blocks now; the couplings of each segment's modes as it begins.
                jacobian: RefCell::new(DifferenceJacobian::new(
                    JacobianStructure { couplings: Vec::new(), ..system.jacobian_structure() },
                    false,
                )),
                system: RefCell::new(system),
                failure: RefCell::new(None),
                evaluations: Cell::new(0),
                jacobian_evaluations: Cell::new(0),
            }),
            segment: None,
            stop: f64::NAN,
            t: t0,
            x: x0,
            tolerances,
            started: false,
            pending_event: None,
            budget: Budget::default(),
            steps: 0,
            window: (0, t0),
            ended: SolverStatistics::default(),
        }
    }

    /// The same solver with `budget`.
    pub fn with_budget(mut self, budget: Budget) -> Self {
        self.budget = budget;
        self
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// What the solver did so far, over every segment (the live one included).
    pub fn statistics(&self) -> SolverStatistics {
        let mut s = self.ended;
        if let Some(live) = &self.segment {
            s.add_segment(&live.statistics());
        }
        s.steps = self.steps;
        s.right_hand_sides = self.shared.evaluations.get();
        s.jacobian_evaluations = self.shared.jacobian_evaluations.get();
        s
    }

    /// The implicit method.
    pub fn method(&self) -> Method {
        self.tolerances.method
    }

    /// The tolerances and method.
    pub fn tolerances(&self) -> Tolerances {
        self.tolerances
    }

    /// Replaces the tolerances and method. The current segment ends at the time reached,
    /// as at [`HybridSolver::restart`], and the next advance starts a fresh one with them.
    pub fn set_tolerances(&mut self, tolerances: Tolerances) -> Result<(), SolverError<S::Error>> {
        self.tolerances = tolerances;
        self.restart()
    }

    /// The time reached \[s\].
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The state reached.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The system, to read.
    pub fn system(&self) -> std::cell::Ref<'_, S> {
        self.shared.system.borrow()
    }

    /// The system, to change its inputs; call [`HybridSolver::restart`] when the change
    /// makes its right-hand side jump.
    pub fn system_mut(&mut self) -> std::cell::RefMut<'_, S> {
        self.shared.system.borrow_mut()
    }

    /// Ends the current segment at the time reached, as a breakpoint does: the system
    /// begins a new segment there (if the run has started) and the next advance starts
    /// a fresh BDF.
    pub fn restart(&mut self) -> Result<(), SolverError<S::Error>> {
        end_segment(&mut self.segment, &mut self.ended);
        (self.stop, self.pending_event) = (f64::NAN, None);
        if self.started {
            let t = self.t;
            let mut sys = self.shared.system.borrow_mut();
            begin_segment(&mut *sys, t, &self.x)?;
        }
        Ok(())
    }

    /// Puts the solver at `(t, x)` without a live segment, `started` or not; the
    /// system's discrete state is the caller's to restore. The next advance starts a
    /// fresh BDF there.
    pub fn reset_to(&mut self, t: f64, x: &[f64], started: bool) {
        self.x.copy_from_slice(x);
        end_segment(&mut self.segment, &mut self.ended);
        (self.t, self.started, self.stop, self.pending_event) = (t, started, f64::NAN, None);
        self.window = (self.steps, t);
    }

    /// Whether the start (first segment, settled events, first observation) is done.
    pub fn started(&self) -> bool {
        self.started
    }

    /// A fresh BDF from the time and state reached.
    fn start_segment(&mut self) -> Result<(), SolverError<S::Error>> {
        let t_segment = self.t;
        let failed = move |e: DiffsolError| SolverError::Solver { t: t_segment, message: e.to_string() };
        let (rhs, jac, root) = (self.shared.clone(), self.shared.clone(), self.shared.clone());
        let n = self.x.len();
        let events = self.shared.system.borrow().event_count();
        // ESDIRK34 (the crane with its wire) differences groups of columns at once, BDF
        // (the rigid crane's 21 states) every column on its own.
        {
            let mut jacobian = self.shared.jacobian.borrow_mut();
            jacobian.set_grouping(self.tolerances.method == Method::Esdirk34);
            jacobian.begin_segment(&self.shared.system.borrow().jacobian_structure());
        }
        let x_start = self.x.clone();
        let absolute: Vec<f64> = {
            let system = self.shared.system.borrow();
            let Tolerances { absolute, absolute_rates, .. } = self.tolerances;
            (0..n).map(|i| if system.is_position(i) { absolute } else { absolute_rates.unwrap_or(absolute) }).collect()
        };
        // The segment on diffsol's matrix type `$matrix`, its method `$method` (`bdf` or
        // `esdirk34`) and the LU `$lu` of its Newton iterations.
        macro_rules! live {
            ($matrix:ty, $method:ident, $lu:ty) => {{
                let problem = OdeBuilder::<$matrix>::new()
                    .t0(self.t)
                    .rtol(self.tolerances.relative)
                    .atol(absolute)
                    .rhs_implicit(
                        move |x, _p, t, y| rhs.eval(x, t, y),
                        move |x, _p, t, v, y| {
                            let before = jac.evaluations.get();
                            #[cfg(feature = "lu-comparison")]
                            if lu_comparison::answer_sparsity_probe(&jac, x, t, v, y) {
                                return;
                            }
                            jac.jacobian.borrow_mut().product(x, t, v, y, |x, t, y| jac.eval(x, t, y));
                            jac.jacobian_evaluations
                                .set(jac.jacobian_evaluations.get() + jac.evaluations.get() - before);
                        },
                    )
                    .root(
                        move |x, _p, t, y| {
                            let result = root.system.borrow_mut().events(t, x, y);
                            if let Err(source) = result {
                                root.failure.borrow_mut().get_or_insert(IntegrationError::System { t, source });
                                y.iter_mut().for_each(|v| *v = 1.0);
                            }
                        },
                        events,
                    )
                    .init(move |_p, _t, y| y.copy_from_slice(&x_start), n)
                    .build()
                    .map_err(failed)?;
                let mut problem = problem;
                // The run's length is bounded by its end time, not by a step count.
                problem.ode_options.max_number_timesteps = usize::MAX;
                let live = LiveTryBuilder {
                    lifetime: std::marker::PhantomData,
                    problem,
                    method_builder: |problem| -> Result<Box<dyn Segment + '_>, DiffsolError> {
                        let solver = problem.$method::<$lu>()?;
                        Ok(Box::new(SegmentMethod { solver, interpolated: None, _equations: std::marker::PhantomData }))
                    },
                }
                .try_build()
                .map_err(failed)?;
                Box::new(live) as Box<dyn Segment + 's>
            }};
        }
        // BDF (the rigid crane's 21 states) factorizes with diffsol's dense LU, ESDIRK34
        // (the crane with its wire, 61 states and more) with knuckle's LU that uses the
        // iteration matrix's sparsity (docs/performance.md, "The Newton iterations' LU":
        // it takes 0.56-0.70 of the instructions of the best of diffsol's LUs, KLU; on
        // BDF's rigid crane, pendulum-follow took 494 M instructions with diffsol's dense
        // LU, 509 M with it).
        self.ended.segments += 1;
        #[cfg(feature = "lu-comparison")]
        if self.tolerances.method == Method::Esdirk34 {
            if let Some(lu) = lu_comparison::chosen() {
                self.segment = Some(match lu {
                    lu_comparison::Lu::Nalgebra => live!(NalgebraMat<f64>, esdirk34, NalgebraLU<f64>),
                    lu_comparison::Lu::Faer => live!(diffsol::FaerMat<f64>, esdirk34, diffsol::FaerLU<f64>),
                    lu_comparison::Lu::FaerSparse => {
                        live!(diffsol::FaerSparseMat<f64>, esdirk34, diffsol::FaerSparseLU<f64>)
                    }
                    lu_comparison::Lu::Klu => {
                        live!(diffsol::FaerSparseMat<f64>, esdirk34, diffsol::KLU<diffsol::FaerSparseMat<f64>>)
                    }
                });
                self.stop = f64::NAN;
                return Ok(());
            }
        }
        self.segment = Some(match self.tolerances.method {
            Method::Bdf => live!(NalgebraMat<f64>, bdf, NalgebraLU<f64>),
            Method::Esdirk34 => live!(NalgebraMat<f64>, esdirk34, SparseAwareLu),
        });
        self.stop = f64::NAN;
        Ok(())
    }

    /// Advances to `t_end` (or until `observe` returns `false`), segment by segment,
    /// calling `observe(system, t, x)` at the start (first call only), after every
    /// internal step, at every breakpoint and at every event, and at `t_end`. Returns
    /// `false` if `observe` stopped it.
    pub fn advance_to(
        &mut self,
        t_end: f64,
        mut observe: impl FnMut(&mut S, f64, &[f64]) -> bool,
    ) -> Result<bool, SolverError<S::Error>> {
        if self.is_ahead() {
            // After `advance_beyond`: a fresh segment from the reported state.
            self.restart()?;
        }
        if !self.started {
            let mut sys = self.shared.system.borrow_mut();
            begin_segment(&mut *sys, self.t, &self.x)?;
            self.started = true;
            if !observe(&mut sys, self.t, &self.x) {
                return Ok(false);
            }
        }
        while self.t < t_end {
            let breakpoint = self.shared.system.borrow().next_breakpoint(self.t);
            let limit = breakpoint.map_or(t_end, |b| b.min(t_end));
            if limit - self.t <= 1e-12 * (1.0 + self.t.abs()) {
                // Closer than a step can resolve: the limit is here. The state stays, a
                // breakpoint starts its segment.
                let t = limit;
                self.t = t;
                let mut sys = self.shared.system.borrow_mut();
                if breakpoint.is_some_and(|b| b <= t_end) {
                    begin_segment(&mut *sys, t, &self.x)?;
                    end_segment(&mut self.segment, &mut self.ended);
                    self.stop = f64::NAN;
                }
                if !observe(&mut sys, t, &self.x) {
                    return Ok(false);
                }
                continue;
            }
            if self.segment.is_none() {
                self.start_segment()?;
            }
            if self.stop != limit {
                let t = self.t;
                let segment = self.segment.as_mut().expect("started above");
                segment.set_stop_time(limit).map_err(|e| SolverError::Solver { t, message: e.to_string() })?;
                self.stop = limit;
            }
            let (go_on, segment_ended) = self.step(limit, t_end, &mut observe)?;
            if !go_on {
                return Ok(false);
            }
            if segment_ended {
                end_segment(&mut self.segment, &mut self.ended);
            }
        }
        Ok(true)
    }

    /// Whether the live segment's BDF is past the reported time (after
    /// [`HybridSolver::advance_beyond`]).
    fn is_ahead(&self) -> bool {
        self.pending_event.is_some() || self.segment.as_ref().is_some_and(|s| s.time() > self.t)
    }

    /// Counts a step and checks the [`Budget`] at internal time `t`.
    fn count_step(&mut self, t: f64) -> Result<(), SolverError<S::Error>> {
        self.steps += 1;
        let b = self.budget;
        if self.steps - self.window.0 >= b.window || self.steps > b.max_steps {
            let mean_step = (t - self.window.1) / (self.steps - self.window.0) as f64;
            if mean_step < b.min_mean_step || self.steps > b.max_steps {
                return Err(SolverError::Budget {
                    t,
                    steps: self.steps,
                    window: self.steps - self.window.0,
                    mean_step,
                });
            }
            self.window = (self.steps, t);
        }
        Ok(())
    }

    /// Advances the reported time to `t_end` without making the BDF land there, for
    /// callers that read the state at many close times with the inputs unchanged (an
    /// FMU's communication points): the BDF steps on past `t_end`, stopping only at
    /// breakpoints, and the state at `t_end` is its interpolant's (to the solver's
    /// tolerance). Events are handled where they are located, up to `t_end`; one located
    /// after `t_end` waits for the next call. A short chunk then costs an interpolation,
    /// not a step. [`HybridSolver::restart`] (an input change) starts the next segment
    /// from the reported state; [`HybridSolver::advance_to`] does so first.
    pub fn advance_beyond(&mut self, t_end: f64) -> Result<(), SolverError<S::Error>> {
        let wrap = |t: f64| move |source| SolverError::from(IntegrationError::System { t, source });
        let solver_error = |t: f64| move |e: DiffsolError| SolverError::Solver { t, message: e.to_string() };
        if !self.started {
            let mut sys = self.shared.system.borrow_mut();
            begin_segment(&mut *sys, self.t, &self.x)?;
            self.started = true;
        }
        while self.t < t_end {
            if let Some((t_event, index)) = self.pending_event {
                let segment = self.segment.as_mut().expect("a pending event has its segment");
                let t = t_event.min(t_end);
                segment.interpolate_into(t, &mut self.x).map_err(solver_error(t))?;
                self.t = t;
                if t_event > t_end {
                    break;
                }
                end_segment(&mut self.segment, &mut self.ended);
                (self.pending_event, self.stop) = (None, f64::NAN);
                let mut sys = self.shared.system.borrow_mut();
                sys.handle_event(index, t, &self.x);
                settle_events(&mut *sys, t, &self.x).map_err(wrap(t))?;
                continue;
            }
            // The BDF ahead of the reported time, or stopped at a breakpoint.
            let stop = self.stop;
            if let Some(segment) = self.segment.as_mut().filter(|s| s.time() > self.t || s.time() >= stop) {
                let t_segment = segment.time();
                if t_segment > t_end {
                    segment.interpolate_into(t_end, &mut self.x).map_err(solver_error(t_end))?;
                    self.t = t_end;
                    break;
                }
                // Behind the BDF (or on it): catch up.
                segment.state_into(&mut self.x);
                self.t = t_segment;
                if t_segment >= stop {
                    // The breakpoint the segment stopped at starts the next one.
                    end_segment(&mut self.segment, &mut self.ended);
                    self.stop = f64::NAN;
                    let mut sys = self.shared.system.borrow_mut();
                    begin_segment(&mut *sys, t_segment, &self.x)?;
                }
                continue;
            }
            let breakpoint = self.shared.system.borrow().next_breakpoint(self.t);
            if let Some(b) = breakpoint.filter(|&b| b - self.t <= 1e-12 * (1.0 + self.t.abs())) {
                // A breakpoint closer than a step can resolve: it is here.
                self.t = b.min(t_end).max(self.t);
                end_segment(&mut self.segment, &mut self.ended);
                self.stop = f64::NAN;
                let mut sys = self.shared.system.borrow_mut();
                begin_segment(&mut *sys, self.t, &self.x)?;
                continue;
            }
            if self.segment.is_none() {
                self.start_segment()?;
            }
            let t_before = self.t;
            let segment = self.segment.as_mut().expect("started above");
            if let Some(b) = breakpoint.filter(|&b| self.stop != b) {
                segment.set_stop_time(b).map_err(solver_error(t_before))?;
                self.stop = b;
            }
            let reason = segment.step();
            if let Some(e) = self.shared.failure.borrow_mut().take() {
                return Err(e.into());
            }
            let reason = reason.map_err(solver_error(t_before))?;
            let t_segment = segment.time();
            if let OdeSolverStopReason::RootFound(t_root, index) = reason {
                self.pending_event = Some((t_root, index));
            }
            self.count_step(t_segment)?;
            if !t_segment.is_finite() {
                return Err(SolverError::Solver { t: t_before, message: "the step's end time is not finite".into() });
            }
        }
        if !self.x.iter().all(|v| v.is_finite()) {
            return Err(IntegrationError::Diverged { t: self.t, state: self.x.clone() }.into());
        }
        Ok(())
    }

    /// One internal step of the live segment towards `limit`; returns whether to go on
    /// and whether the segment ended (an event, or a breakpoint before `t_end`).
    fn step(
        &mut self,
        limit: f64,
        t_end: f64,
        observe: &mut impl FnMut(&mut S, f64, &[f64]) -> bool,
    ) -> Result<(bool, bool), SolverError<S::Error>> {
        let wrap = |t: f64| move |source| SolverError::from(IntegrationError::System { t, source });
        let segment = self.segment.as_mut().expect("a live segment");
        let reason = segment.step();
        if let Some(e) = self.shared.failure.borrow_mut().take() {
            return Err(e.into());
        }
        let t_before = self.t;
        let reason = reason.map_err(|e| SolverError::Solver { t: t_before, message: e.to_string() })?;
        let event = match reason {
            OdeSolverStopReason::RootFound(t_root, index) => {
                self.t = t_root;
                segment
                    .interpolate_into(t_root, &mut self.x)
                    .map_err(|e| SolverError::Solver { t: t_root, message: e.to_string() })?;
                Some(index)
            }
            _ => {
                self.t = segment.time();
                segment.state_into(&mut self.x);
                None
            }
        };
        let t = self.t;
        if !self.x.iter().all(|v| v.is_finite()) {
            return Err(IntegrationError::Diverged { t, state: self.x.to_vec() }.into());
        }
        self.count_step(t)?;
        let x = &self.x;
        let mut sys = self.shared.system.borrow_mut();
        if let Some(index) = event {
            sys.handle_event(index, t, x);
            settle_events(&mut *sys, t, x).map_err(wrap(t))?;
        }
        // The stop time, or an event on it.
        let at_limit = matches!(reason, OdeSolverStopReason::TstopReached) || t >= limit;
        let mut ended = event.is_some();
        if at_limit {
            self.t = limit;
            self.stop = f64::NAN;
            // A breakpoint: the next segment starts here. The end of a call is not one.
            let breakpoint = limit < t_end || sys.next_breakpoint(t_before).is_some_and(|b| b <= limit);
            if breakpoint {
                begin_segment(&mut *sys, limit, x)?;
                ended = true;
            }
        }
        Ok((observe(&mut sys, self.t, x), ended))
    }
}
