//! Fixed-step classical Runge-Kutta (RK4): the reference integrator that adaptive
//! solutions are cross-checked against, for plain systems and for systems with discrete
//! modes, whose time breakpoints it lands on and whose events it locates by bisection
//! of the step. A state that turns non-finite stops the run with an error naming the
//! time and the state.
//!
//! Systems come in two shapes: [`DynSystem`] and [`DynHybrid`], whose dimension is known
//! at run time and whose states and rates are slices (the crane, whose wire has `NWE`
//! elements), and the fixed-size [`System`] and [`Hybrid`] on `SVector`s (small test
//! systems), which every integrator takes through the [`Fixed`] view.

use crate::sim::jacobian::JacobianStructure;
use nalgebra::SVector;

/// A first-order system ẋ = f(t, x) of dimension `D`, on fixed-size vectors.
pub trait System<const D: usize> {
    /// Error of the right-hand side.
    type Error: std::error::Error + 'static;
    /// ẋ at `(t, x)`.
    fn derivative(&mut self, t: f64, x: &SVector<f64, D>) -> Result<SVector<f64, D>, Self::Error>;
}

/// A system whose right-hand side has discrete modes: constant within a segment,
/// switched by events (sign changes of event functions of the state) and by time
/// breakpoints known in advance. Integrators stop on each, then go on from there.
pub trait Hybrid<const D: usize>: System<D> {
    /// Number of event functions.
    const EVENTS: usize;
    /// Starts a segment at `(t, x)`: the right-hand side is smooth from here to the next
    /// breakpoint or event. The first call also sets the initial modes.
    fn begin_segment(&mut self, t: f64, x: &SVector<f64, D>) -> Result<(), Self::Error>;
    /// The event functions at `(t, x)` in the current modes; all positive between events.
    fn events(&mut self, t: f64, x: &SVector<f64, D>, out: &mut [f64]) -> Result<(), Self::Error>;
    /// Event `index` happened at `(t, x)`: switch the modes.
    fn handle_event(&mut self, index: usize, t: f64, x: &SVector<f64, D>);
    /// The first time after `t` at which the right-hand side jumps by time alone.
    fn next_breakpoint(&self, t: f64) -> Option<f64>;
}

/// A first-order system ẋ = f(t, x) whose dimension is known at run time; states and
/// rates are slices of [`DynSystem::dimension`] values.
pub trait DynSystem {
    /// Error of the right-hand side.
    type Error: std::error::Error + 'static;
    /// Number of states.
    fn dimension(&self) -> usize;
    /// ẋ at `(t, x)` into `dx`.
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), Self::Error>;
    /// Whether state `i` is a position (a length or an angle), which the adaptive solver
    /// holds to [`crate::sim::solver::Tolerances::absolute`]; the other states (rates,
    /// momenta, currents, controller states) take its `absolute_rates`. Every state by
    /// default.
    fn is_position(&self, _i: usize) -> bool {
        true
    }
    /// The couplings its Jacobian may have whatever the state, for the adaptive solver's
    /// grouped difference Jacobians ([`crate::sim::jacobian`]); none known by default.
    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure::none(self.dimension())
    }
}

/// A [`DynSystem`] with discrete modes (see [`Hybrid`]).
pub trait DynHybrid: DynSystem {
    /// Number of event functions.
    fn event_count(&self) -> usize;
    /// Starts a segment at `(t, x)` (see [`Hybrid::begin_segment`]).
    fn begin_segment(&mut self, t: f64, x: &[f64]) -> Result<(), Self::Error>;
    /// The event functions at `(t, x)` in the current modes; all positive between events.
    fn events(&mut self, t: f64, x: &[f64], out: &mut [f64]) -> Result<(), Self::Error>;
    /// Event `index` happened at `(t, x)`: switch the modes.
    fn handle_event(&mut self, index: usize, t: f64, x: &[f64]);
    /// The first time after `t` at which the right-hand side jumps by time alone.
    fn next_breakpoint(&self, t: f64) -> Option<f64>;
}

/// A fixed-size system seen as a [`DynSystem`] (and a [`Hybrid`] one as a
/// [`DynHybrid`]): the slices are copied to and from `SVector`s on the stack.
pub struct Fixed<'a, S, const D: usize>(pub &'a mut S);

impl<S: System<D>, const D: usize> DynSystem for Fixed<'_, S, D> {
    type Error = S::Error;
    fn dimension(&self) -> usize {
        D
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), S::Error> {
        let rates = self.0.derivative(t, &SVector::from_column_slice(x))?;
        dx.copy_from_slice(rates.as_slice());
        Ok(())
    }
}

impl<S: Hybrid<D>, const D: usize> DynHybrid for Fixed<'_, S, D> {
    fn event_count(&self) -> usize {
        S::EVENTS
    }
    fn begin_segment(&mut self, t: f64, x: &[f64]) -> Result<(), S::Error> {
        self.0.begin_segment(t, &SVector::from_column_slice(x))
    }
    fn events(&mut self, t: f64, x: &[f64], out: &mut [f64]) -> Result<(), S::Error> {
        self.0.events(t, &SVector::from_column_slice(x), out)
    }
    fn handle_event(&mut self, index: usize, t: f64, x: &[f64]) {
        self.0.handle_event(index, t, &SVector::from_column_slice(x))
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.0.next_breakpoint(t)
    }
}

/// A [`DynSystem`] without modes as a [`DynHybrid`] one: one event function that never
/// changes sign, no breakpoints.
pub struct Smooth<'a, S>(pub &'a mut S);

impl<S: DynSystem> DynSystem for Smooth<'_, S> {
    type Error = S::Error;
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), S::Error> {
        self.0.derivative(t, x, dx)
    }
    fn is_position(&self, i: usize) -> bool {
        self.0.is_position(i)
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        self.0.jacobian_structure()
    }
}

impl<S: DynSystem> DynHybrid for Smooth<'_, S> {
    fn event_count(&self) -> usize {
        1
    }
    fn begin_segment(&mut self, _t: f64, _x: &[f64]) -> Result<(), S::Error> {
        Ok(())
    }
    fn events(&mut self, _t: f64, _x: &[f64], out: &mut [f64]) -> Result<(), S::Error> {
        out.fill(1.0);
        Ok(())
    }
    fn handle_event(&mut self, _index: usize, _t: f64, _x: &[f64]) {}
    fn next_breakpoint(&self, _t: f64) -> Option<f64> {
        None
    }
}

/// A borrowed system, so that a caller can lend its system to an integrator that owns
/// one.
pub struct Borrowed<'a, S>(pub &'a mut S);

impl<S: DynSystem> DynSystem for Borrowed<'_, S> {
    type Error = S::Error;
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), S::Error> {
        self.0.derivative(t, x, dx)
    }
    fn is_position(&self, i: usize) -> bool {
        self.0.is_position(i)
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        self.0.jacobian_structure()
    }
}

impl<S: DynHybrid> DynHybrid for Borrowed<'_, S> {
    fn event_count(&self) -> usize {
        self.0.event_count()
    }
    fn begin_segment(&mut self, t: f64, x: &[f64]) -> Result<(), S::Error> {
        self.0.begin_segment(t, x)
    }
    fn events(&mut self, t: f64, x: &[f64], out: &mut [f64]) -> Result<(), S::Error> {
        self.0.events(t, x, out)
    }
    fn handle_event(&mut self, index: usize, t: f64, x: &[f64]) {
        self.0.handle_event(index, t, x)
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.0.next_breakpoint(t)
    }
}

/// After an event or at a segment start: switches every event whose function is
/// already negative at `(t, x)` (events that fell on the same instant as the one
/// located), so that each segment starts with all event functions positive.
pub fn settle_events<S: DynHybrid>(sys: &mut S, t: f64, x: &[f64]) -> Result<(), S::Error> {
    let n = sys.event_count();
    let mut values = vec![0.0; n];
    for _ in 0..n {
        sys.events(t, x, &mut values)?;
        match values.iter().position(|v| *v <= 0.0) {
            Some(i) => sys.handle_event(i, t, x),
            None => break,
        }
    }
    Ok(())
}

/// Why an integration stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrationError<E: std::error::Error + 'static> {
    /// The right-hand side failed.
    #[error("at t = {t} s: {source}")]
    System {
        /// Time \[s\].
        t: f64,
        /// The failure.
        #[source]
        source: E,
    },
    /// The state became NaN or infinite: the simulation diverged.
    #[error("the state diverged at t = {t} s: {state:?}")]
    Diverged {
        /// Time \[s\].
        t: f64,
        /// The state at the start of the failing step.
        state: Vec<f64>,
    },
    /// A step size that is not positive and finite.
    #[error("step size {0} s is not positive and finite")]
    BadStep(f64),
}

/// Classical fourth-order Runge-Kutta with a fixed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4 {
    /// Step size \[s\].
    pub step: f64,
}

/// The stages of an RK4 step of a [`DynSystem`]: five vectors of its dimension, made once
/// per run so that steps do not allocate.
#[derive(Debug, Clone, PartialEq)]
pub struct Rk4Workspace {
    values: Vec<f64>,
}

impl Rk4Workspace {
    /// A workspace for systems of `dimension` states.
    pub fn new(dimension: usize) -> Self {
        Rk4Workspace { values: vec![0.0; 5 * dimension] }
    }
}

impl Rk4 {
    /// One step of size `h` from `(t, x)` of a fixed-size system.
    pub fn step<const D: usize, S: System<D>>(
        sys: &mut S,
        t: f64,
        x: &SVector<f64, D>,
        h: f64,
    ) -> Result<SVector<f64, D>, IntegrationError<S::Error>> {
        let wrap = |t: f64| move |source| IntegrationError::System { t, source };
        let k1 = sys.derivative(t, x).map_err(wrap(t))?;
        let k2 = sys.derivative(t + 0.5 * h, &(x + 0.5 * h * k1)).map_err(wrap(t + 0.5 * h))?;
        let k3 = sys.derivative(t + 0.5 * h, &(x + 0.5 * h * k2)).map_err(wrap(t + 0.5 * h))?;
        let k4 = sys.derivative(t + h, &(x + h * k3)).map_err(wrap(t + h))?;
        let next = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        if next.iter().all(|v| v.is_finite()) {
            Ok(next)
        } else {
            Err(IntegrationError::Diverged { t, state: x.as_slice().to_vec() })
        }
    }

    /// One step of size `h` from `(t, x)` into `next`, with the stages in `work`.
    pub fn step_into<S: DynSystem>(
        sys: &mut S,
        t: f64,
        x: &[f64],
        h: f64,
        next: &mut [f64],
        work: &mut Rk4Workspace,
    ) -> Result<(), IntegrationError<S::Error>> {
        let wrap = |t: f64| move |source| IntegrationError::System { t, source };
        let n = x.len();
        let (k1, rest) = work.values.split_at_mut(n);
        let (k2, rest) = rest.split_at_mut(n);
        let (k3, rest) = rest.split_at_mut(n);
        let (k4, stage) = rest.split_at_mut(n);
        let stage = &mut stage[..n];
        sys.derivative(t, x, k1).map_err(wrap(t))?;
        for i in 0..n {
            stage[i] = x[i] + 0.5 * h * k1[i];
        }
        sys.derivative(t + 0.5 * h, stage, k2).map_err(wrap(t + 0.5 * h))?;
        for i in 0..n {
            stage[i] = x[i] + 0.5 * h * k2[i];
        }
        sys.derivative(t + 0.5 * h, stage, k3).map_err(wrap(t + 0.5 * h))?;
        for i in 0..n {
            stage[i] = x[i] + h * k3[i];
        }
        sys.derivative(t + h, stage, k4).map_err(wrap(t + h))?;
        for i in 0..n {
            next[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if next.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(IntegrationError::Diverged { t, state: x.to_vec() })
        }
    }

    /// Integrates a fixed-size system from `(t0, x0)` to `t_end`, calling `observe(t, x)`
    /// at the start and after every step. The last step is shortened to land on `t_end`.
    pub fn integrate<const D: usize, S: System<D>>(
        &self,
        sys: &mut S,
        t0: f64,
        x0: SVector<f64, D>,
        t_end: f64,
        mut observe: impl FnMut(f64, &SVector<f64, D>),
    ) -> Result<SVector<f64, D>, IntegrationError<S::Error>> {
        let x = self.integrate_dyn(&mut Fixed::<S, D>(sys), t0, x0.as_slice(), t_end, |t, x| {
            observe(t, &SVector::from_column_slice(x))
        })?;
        Ok(SVector::from_column_slice(&x))
    }

    /// [`Rk4::integrate`] for a [`DynSystem`].
    pub fn integrate_dyn<S: DynSystem>(
        &self,
        sys: &mut S,
        t0: f64,
        x0: &[f64],
        t_end: f64,
        mut observe: impl FnMut(f64, &[f64]),
    ) -> Result<Vec<f64>, IntegrationError<S::Error>> {
        if !(self.step > 0.0 && self.step.is_finite()) {
            return Err(IntegrationError::BadStep(self.step));
        }
        let (mut t, mut x, mut next) = (t0, x0.to_vec(), x0.to_vec());
        let mut work = Rk4Workspace::new(x.len());
        observe(t, &x);
        let steps = ((t_end - t0) / self.step).ceil().max(0.0) as usize;
        for i in 0..steps {
            let next_t = (t0 + (i + 1) as f64 * self.step).min(t_end);
            Self::step_into(sys, t, &x, next_t - t, &mut next, &mut work)?;
            std::mem::swap(&mut x, &mut next);
            t = next_t;
            observe(t, &x);
        }
        Ok(x)
    }

    /// Integrates the fixed-size hybrid system `sys` (see [`Rk4::integrate_hybrid_dyn`]).
    pub fn integrate_hybrid<const D: usize, S: Hybrid<D>>(
        &self,
        sys: &mut S,
        t0: f64,
        x0: SVector<f64, D>,
        t_end: f64,
        mut observe: impl FnMut(&mut S, f64, &SVector<f64, D>) -> bool,
    ) -> Result<(f64, SVector<f64, D>), IntegrationError<S::Error>> {
        let (t, x) = self.integrate_hybrid_dyn(&mut Fixed::<S, D>(sys), t0, x0.as_slice(), t_end, |s, t, x| {
            observe(s.0, t, &SVector::from_column_slice(x))
        })?;
        Ok((t, SVector::from_column_slice(&x)))
    }

    /// Integrates the hybrid system `sys` from `(t0, x0)` to `t_end`: steps are shortened
    /// to land on every breakpoint, and a step across which an event function changes
    /// sign is bisected (40 times, to 1e-12 of the step) to the event, where the modes
    /// switch. `observe(sys, t, x)` is called at the start, after every step and at
    /// every event; it returns `false` to stop.
    pub fn integrate_hybrid_dyn<S: DynHybrid>(
        &self,
        sys: &mut S,
        t0: f64,
        x0: &[f64],
        t_end: f64,
        mut observe: impl FnMut(&mut S, f64, &[f64]) -> bool,
    ) -> Result<(f64, Vec<f64>), IntegrationError<S::Error>> {
        if !(self.step > 0.0 && self.step.is_finite()) {
            return Err(IntegrationError::BadStep(self.step));
        }
        let (mut t, mut x) = (t0, x0.to_vec());
        let mut next = x.clone();
        let mut work = Rk4Workspace::new(x.len());
        let wrap = |t: f64| move |source| IntegrationError::System { t, source };
        sys.begin_segment(t, &x).map_err(wrap(t))?;
        settle_events(sys, t, &x).map_err(wrap(t))?;
        if !observe(sys, t, &x) {
            return Ok((t, x));
        }
        let events = sys.event_count();
        let mut before = vec![0.0; events];
        let mut after = vec![0.0; events];
        // The event functions at the step's start: the last step's end unless the modes
        // or the segment changed there.
        let mut before_valid = false;
        while t < t_end {
            let limit = sys.next_breakpoint(t).map_or(t_end, |b| b.min(t_end));
            let h = self.step.min(limit - t);
            if !before_valid {
                sys.events(t, &x, &mut before).map_err(wrap(t))?;
            }
            Self::step_into(sys, t, &x, h, &mut next, &mut work)?;
            sys.events(t + h, &next, &mut after).map_err(wrap(t + h))?;
            if let Some(i) = (0..events).find(|&i| before[i] > 0.0 && after[i] <= 0.0) {
                // Bisect the step to the first crossing of event i.
                let (mut lo, mut hi) = (0.0, h);
                for _ in 0..40 {
                    let mid = 0.5 * (lo + hi);
                    Self::step_into(sys, t, &x, mid, &mut next, &mut work)?;
                    sys.events(t + mid, &next, &mut after).map_err(wrap(t + mid))?;
                    if after[i] <= 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                Self::step_into(sys, t, &x, hi, &mut next, &mut work)?;
                std::mem::swap(&mut x, &mut next);
                t += hi;
                sys.handle_event(i, t, &x);
                if t >= limit && limit < t_end {
                    // The event fell on the breakpoint: the next segment starts here.
                    sys.begin_segment(t, &x).map_err(wrap(t))?;
                }
                settle_events(sys, t, &x).map_err(wrap(t))?;
                before_valid = false;
                if !observe(sys, t, &x) {
                    return Ok((t, x));
                }
                continue;
            }
            std::mem::swap(&mut x, &mut next);
            t = if h == limit - t { limit } else { t + h };
            std::mem::swap(&mut before, &mut after);
            before_valid = true;
            if t == limit && limit < t_end {
                sys.begin_segment(t, &x).map_err(wrap(t))?;
                settle_events(sys, t, &x).map_err(wrap(t))?;
                before_valid = false;
            }
            if !observe(sys, t, &x) {
                return Ok((t, x));
            }
        }
        Ok((t, x))
    }
}
