//! The default integrator: diffsol's variable-order BDF, adaptive and error-controlled,
//! for the stiff crane (motor electrical time constants of 0.8 ms, a current limiter
//! that acts within a microsecond, friction slopes s = 100-1000). Any [`System`] runs on
//! it; the Jacobian-vector products it needs come from directional finite differences
//! of the right-hand side. Errors of the right-hand side stop the run with their time.
//!
//! Systems with discrete modes ([`Hybrid`]) run segment by segment: each segment ends
//! at the next time breakpoint (the solver stops exactly there) or at an event, which
//! diffsol's root finding locates on the step's interpolant; the modes switch and a
//! fresh BDF starts from the located state.

use std::cell::RefCell;

use diffsol::{NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason, Vector};
use nalgebra::SVector;

use crate::integrator::{settle_events, Hybrid, IntegrationError, System};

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
}

/// Tolerances of the adaptive solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance.
    pub relative: f64,
    /// Absolute tolerance, for every state.
    pub absolute: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances { relative: 1e-6, absolute: 1e-8 }
    }
}

/// Integrates `sys` from `(t0, x0)` to `t_end` with BDF, calling `observe(t, x)` after
/// every internal step (and at the start). `observe` returns `false` to stop the run
/// early. Returns the last time and state.
pub fn integrate_adaptive<const D: usize, S: System<D>>(
    sys: &mut S,
    t0: f64,
    x0: SVector<f64, D>,
    t_end: f64,
    tolerances: Tolerances,
    mut observe: impl FnMut(f64, &SVector<f64, D>) -> bool,
) -> Result<(f64, SVector<f64, D>), SolverError<S::Error>> {
    integrate_hybrid(&mut Smooth(sys), t0, x0, t_end, tolerances, |_, t, x| observe(t, x))
}

/// A system without modes as a [`Hybrid`] one: one event function that never changes
/// sign, no breakpoints.
struct Smooth<'a, S>(&'a mut S);

impl<const D: usize, S: System<D>> System<D> for Smooth<'_, S> {
    type Error = S::Error;
    fn derivative(&mut self, t: f64, x: &SVector<f64, D>) -> Result<SVector<f64, D>, S::Error> {
        self.0.derivative(t, x)
    }
}

impl<const D: usize, S: System<D>> Hybrid<D> for Smooth<'_, S> {
    const EVENTS: usize = 1;
    fn begin_segment(&mut self, _t: f64, _x: &SVector<f64, D>) -> Result<(), S::Error> {
        Ok(())
    }
    fn events(&mut self, _t: f64, _x: &SVector<f64, D>, out: &mut [f64]) -> Result<(), S::Error> {
        out.fill(1.0);
        Ok(())
    }
    fn handle_event(&mut self, _index: usize, _t: f64, _x: &SVector<f64, D>) {}
    fn next_breakpoint(&self, _t: f64) -> Option<f64> {
        None
    }
}

/// A right-hand side evaluated at (t, x): (t, x, f(t, x)).
type Evaluated<const D: usize> = (f64, SVector<f64, D>, SVector<f64, D>);

/// Integrates the hybrid system `sys` from `(t0, x0)` to `t_end` with BDF, segment by
/// segment (see the module documentation), calling `observe(sys, t, x)` at the start,
/// after every internal step, at every breakpoint and at every event. `observe` returns
/// `false` to stop early. Returns the last time and state.
pub fn integrate_hybrid<const D: usize, S: Hybrid<D>>(
    sys: &mut S,
    t0: f64,
    x0: SVector<f64, D>,
    t_end: f64,
    tolerances: Tolerances,
    mut observe: impl FnMut(&mut S, f64, &SVector<f64, D>) -> bool,
) -> Result<(f64, SVector<f64, D>), SolverError<S::Error>> {
    let (mut t, mut x) = (t0, x0);
    let wrap = |t: f64| move |source| SolverError::from(IntegrationError::System { t, source });
    sys.begin_segment(t, &x).map_err(wrap(t))?;
    settle_events(sys, t, &x).map_err(wrap(t))?;
    if !observe(sys, t, &x) {
        return Ok((t, x));
    }
    let cell = RefCell::new(sys);
    while t < t_end {
        let limit = cell.borrow().next_breakpoint(t).map_or(t_end, |b| b.min(t_end));
        let failure: RefCell<Option<IntegrationError<S::Error>>> = RefCell::new(None);
        let record = |t: f64, source| {
            failure.borrow_mut().get_or_insert(IntegrationError::System { t, source });
        };
        let eval = |x: &[f64], t: f64, y: &mut [f64]| {
            let state = SVector::<f64, D>::from_column_slice(x);
            match cell.borrow_mut().derivative(t, &state) {
                Ok(dx) => y.copy_from_slice(dx.as_slice()),
                Err(source) => {
                    record(t, source);
                    y.iter_mut().for_each(|v| *v = f64::NAN);
                }
            }
        };
        // f(x) of the last Jacobian-vector product: diffsol asks for one column per
        // state at the same x, and the difference quotient needs f(x) only once.
        let base: RefCell<Option<Evaluated<D>>> = RefCell::new(None);
        let x_start = x;
        let t_segment = t;
        let segment_failed =
            move |e: diffsol::error::DiffsolError| SolverError::Solver { t: t_segment, message: e.to_string() };
        let problem = OdeBuilder::<NalgebraMat<f64>>::new()
            .t0(t)
            .rtol(tolerances.relative)
            .atol([tolerances.absolute])
            .rhs_implicit(
                |x, _p, t, y| eval(x, t, y),
                |x, _p, t, v, y| {
                    let norm_v = v.iter().map(|a| a * a).sum::<f64>().sqrt();
                    if norm_v == 0.0 {
                        y.iter_mut().for_each(|a| *a = 0.0);
                        return;
                    }
                    let norm_x = x.iter().map(|a| a * a).sum::<f64>().sqrt();
                    let eps = f64::EPSILON.sqrt() * (1.0 + norm_x) / norm_v;
                    let shifted = SVector::<f64, D>::from_fn(|i, _| x[i] + eps * v[i]);
                    let here = SVector::<f64, D>::from_column_slice(x);
                    let cached = base.borrow().as_ref().filter(|(bt, bx, _)| *bt == t && *bx == here).map(|b| b.2);
                    let f0 = cached.unwrap_or_else(|| {
                        let mut f0 = SVector::<f64, D>::zeros();
                        eval(x, t, f0.as_mut_slice());
                        *base.borrow_mut() = Some((t, here, f0));
                        f0
                    });
                    eval(shifted.as_slice(), t, y);
                    for (a, b) in y.iter_mut().zip(&f0) {
                        *a = (*a - b) / eps;
                    }
                },
            )
            .root(
                |x, _p, t, y| {
                    let state = SVector::<f64, D>::from_column_slice(x);
                    if let Err(source) = cell.borrow_mut().events(t, &state, y) {
                        record(t, source);
                        y.iter_mut().for_each(|v| *v = 1.0);
                    }
                },
                S::EVENTS,
            )
            .init(move |_p, _t, y| y.copy_from_slice(x_start.as_slice()), D)
            .build()
            .map_err(segment_failed)?;
        let mut problem = problem;
        // The run's length is bounded by its end time, not by a step count.
        problem.ode_options.max_number_timesteps = usize::MAX;
        let mut solver = problem.bdf::<NalgebraLU<f64>>().map_err(segment_failed)?;
        solver.set_stop_time(limit).map_err(segment_failed)?;
        let read = |y: &<NalgebraMat<f64> as diffsol::matrix::MatrixCommon>::V| {
            SVector::<f64, D>::from_fn(|i, _| y.get_index(i))
        };
        loop {
            let reason = solver.step();
            if let Some(e) = failure.borrow_mut().take() {
                return Err(e.into());
            }
            let reason = reason.map_err(|e| SolverError::Solver { t, message: e.to_string() })?;
            let event = match reason {
                OdeSolverStopReason::RootFound(t_root, index) => {
                    t = t_root;
                    x = read(&solver.interpolate(t_root).map_err(segment_failed)?);
                    Some(index)
                }
                _ => {
                    t = solver.state().t;
                    x = read(solver.state().y);
                    None
                }
            };
            if !x.iter().all(|v| v.is_finite()) {
                return Err(IntegrationError::Diverged { t, state: x.as_slice().to_vec() }.into());
            }
            let mut sys = cell.borrow_mut();
            if let Some(index) = event {
                sys.handle_event(index, t, &x);
                settle_events(&mut **sys, t, &x).map_err(wrap(t))?;
            }
            // The stop time, or an event on it: the next segment starts here.
            let at_limit = matches!(reason, OdeSolverStopReason::TstopReached) || t >= limit;
            if at_limit {
                t = limit;
                if limit < t_end {
                    sys.begin_segment(t, &x).map_err(wrap(t))?;
                    settle_events(&mut **sys, t, &x).map_err(wrap(t))?;
                }
            }
            if !observe(&mut sys, t, &x) {
                return Ok((t, x));
            }
            if event.is_some() || at_limit {
                break;
            }
        }
    }
    Ok((t, x))
}
