//! The default integrator: diffsol's variable-order BDF, adaptive and error-controlled,
//! for the stiff crane (motor electrical time constants of 0.8 ms, a current limiter
//! that acts within a microsecond, friction slopes s = 100-1000). Any [`System`] runs on
//! it; the Jacobian-vector products it needs come from directional finite differences
//! of the right-hand side. Errors of the right-hand side stop the run with their time.

use std::cell::RefCell;

use diffsol::{NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason, Vector};
use nalgebra::SVector;

use crate::integrator::{IntegrationError, System};

/// Why an adaptive run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SolverError<E: std::error::Error + 'static> {
    /// The right-hand side failed or the state diverged.
    #[error(transparent)]
    Integration(#[from] IntegrationError<E>),
    /// The solver itself failed (step size underflow, no convergence).
    #[error("the adaptive solver failed at t = {t} s: {message}")]
    Solver {
        /// Time reached [s].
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
    let cell = RefCell::new(sys);
    let failure: RefCell<Option<IntegrationError<S::Error>>> = RefCell::new(None);
    let eval = |x: &[f64], t: f64, y: &mut [f64]| {
        let state = SVector::<f64, D>::from_column_slice(x);
        match cell.borrow_mut().derivative(t, &state) {
            Ok(dx) => y.copy_from_slice(dx.as_slice()),
            Err(source) => {
                failure.borrow_mut().get_or_insert(IntegrationError::System { t, source });
                y.iter_mut().for_each(|v| *v = f64::NAN);
            }
        }
    };
    let problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .t0(t0)
        .rtol(tolerances.relative)
        .atol([tolerances.absolute])
        .rhs_implicit(
            |x, _p, t, y| eval(x, t, y),
            |x, _p, t, v, y| {
                // Directional difference: J v ≈ (f(x + εv) − f(x)) / ε.
                let norm_v = v.iter().map(|a| a * a).sum::<f64>().sqrt();
                if norm_v == 0.0 {
                    y.iter_mut().for_each(|a| *a = 0.0);
                    return;
                }
                let norm_x = x.iter().map(|a| a * a).sum::<f64>().sqrt();
                let eps = f64::EPSILON.sqrt() * (1.0 + norm_x) / norm_v;
                let shifted = SVector::<f64, D>::from_fn(|i, _| x[i] + eps * v[i]);
                let mut f0 = SVector::<f64, D>::zeros();
                eval(x, t, f0.as_mut_slice());
                eval(shifted.as_slice(), t, y);
                for (a, b) in y.iter_mut().zip(&f0) {
                    *a = (*a - b) / eps;
                }
            },
        )
        .init(move |_p, _t, y| y.copy_from_slice(x0.as_slice()), D)
        .build()
        .map_err(|e| SolverError::Solver { t: t0, message: e.to_string() })?;
    let mut solver =
        problem.bdf::<NalgebraLU<f64>>().map_err(|e| SolverError::Solver { t: t0, message: e.to_string() })?;
    solver.set_stop_time(t_end).map_err(|e| SolverError::Solver { t: t0, message: e.to_string() })?;
    let read =
        |y: &<NalgebraMat<f64> as diffsol::matrix::MatrixCommon>::V| SVector::<f64, D>::from_fn(|i, _| y.get_index(i));
    let mut x = x0;
    let mut t = t0;
    if !observe(t, &x) {
        return Ok((t, x));
    }
    loop {
        let reason = solver.step();
        if let Some(e) = failure.borrow_mut().take() {
            return Err(e.into());
        }
        let reason = reason.map_err(|e| SolverError::Solver { t, message: e.to_string() })?;
        t = solver.state().t;
        x = read(solver.state().y);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(IntegrationError::Diverged { t, state: x.as_slice().to_vec() }.into());
        }
        if !observe(t, &x) {
            return Ok((t, x));
        }
        if let OdeSolverStopReason::TstopReached = reason {
            return Ok((t, x));
        }
    }
}
