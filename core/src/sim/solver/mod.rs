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

mod hybrid;
#[cfg(feature = "lu-comparison")]
mod lu_comparison;
mod rows;
mod segment;

pub use rows::{RowGrid, Sampled};
use segment::Segment;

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
    /// Adds `other`'s counts (the runs of a study's points together).
    pub fn add(&mut self, other: &SolverStatistics) {
        self.segments += other.segments;
        self.steps += other.steps;
        self.rejected_steps += other.rejected_steps;
        self.newton_iterations += other.newton_iterations;
        self.newton_failures += other.newton_failures;
        self.factorizations += other.factorizations;
        self.right_hand_sides += other.right_hand_sides;
        self.jacobian_evaluations += other.jacobian_evaluations;
    }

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
