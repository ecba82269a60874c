//! Fixed-step classical Runge-Kutta (RK4): the reference integrator that adaptive
//! solutions are cross-checked against, for plain systems ([`System`]) and for systems
//! with discrete modes ([`Hybrid`]), whose time breakpoints it lands on and whose
//! events it locates by bisection of the step. A state that turns non-finite stops the
//! run with an error naming the time and the state.

use nalgebra::SVector;

/// A first-order system ẋ = f(t, x) of dimension `D`.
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

/// After an event or at a segment start: switches every event whose function is
/// already negative at `(t, x)` (events that fell on the same instant as the one
/// located), so that each segment starts with all event functions positive.
pub fn settle_events<const D: usize, S: Hybrid<D>>(sys: &mut S, t: f64, x: &SVector<f64, D>) -> Result<(), S::Error> {
    let mut values = vec![0.0; S::EVENTS];
    for _ in 0..S::EVENTS {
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

impl Rk4 {
    /// One step of size `h` from `(t, x)`.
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

    /// Integrates from `(t0, x0)` to `t_end`, calling `observe(t, x)` at the start and
    /// after every step. The last step is shortened to land on `t_end`.
    pub fn integrate<const D: usize, S: System<D>>(
        &self,
        sys: &mut S,
        t0: f64,
        x0: SVector<f64, D>,
        t_end: f64,
        mut observe: impl FnMut(f64, &SVector<f64, D>),
    ) -> Result<SVector<f64, D>, IntegrationError<S::Error>> {
        if !(self.step > 0.0 && self.step.is_finite()) {
            return Err(IntegrationError::BadStep(self.step));
        }
        let (mut t, mut x) = (t0, x0);
        observe(t, &x);
        let steps = ((t_end - t0) / self.step).ceil().max(0.0) as usize;
        for i in 0..steps {
            let next_t = (t0 + (i + 1) as f64 * self.step).min(t_end);
            x = Self::step(sys, t, &x, next_t - t)?;
            t = next_t;
            observe(t, &x);
        }
        Ok(x)
    }
}

impl Rk4 {
    /// Integrates the hybrid system `sys` from `(t0, x0)` to `t_end`: steps are shortened
    /// to land on every breakpoint, and a step across which an event function changes
    /// sign is bisected (40 times, to 1e-12 of the step) to the event, where the modes
    /// switch. `observe(sys, t, x)` is called at the start, after every step and at
    /// every event; it returns `false` to stop.
    pub fn integrate_hybrid<const D: usize, S: Hybrid<D>>(
        &self,
        sys: &mut S,
        t0: f64,
        x0: SVector<f64, D>,
        t_end: f64,
        mut observe: impl FnMut(&mut S, f64, &SVector<f64, D>) -> bool,
    ) -> Result<(f64, SVector<f64, D>), IntegrationError<S::Error>> {
        if !(self.step > 0.0 && self.step.is_finite()) {
            return Err(IntegrationError::BadStep(self.step));
        }
        let (mut t, mut x) = (t0, x0);
        let wrap = |t: f64| move |source| IntegrationError::System { t, source };
        sys.begin_segment(t, &x).map_err(wrap(t))?;
        settle_events(sys, t, &x).map_err(wrap(t))?;
        if !observe(sys, t, &x) {
            return Ok((t, x));
        }
        let mut before = vec![0.0; S::EVENTS];
        let mut after = vec![0.0; S::EVENTS];
        // The event functions at the step's start: the last step's end unless the modes
        // or the segment changed there.
        let mut before_valid = false;
        while t < t_end {
            let limit = sys.next_breakpoint(t).map_or(t_end, |b| b.min(t_end));
            let h = self.step.min(limit - t);
            if !before_valid {
                sys.events(t, &x, &mut before).map_err(wrap(t))?;
            }
            let next = Self::step(sys, t, &x, h)?;
            sys.events(t + h, &next, &mut after).map_err(wrap(t + h))?;
            if let Some(i) = (0..S::EVENTS).find(|&i| before[i] > 0.0 && after[i] <= 0.0) {
                // Bisect the step to the first crossing of event i.
                let (mut lo, mut hi) = (0.0, h);
                for _ in 0..40 {
                    let mid = 0.5 * (lo + hi);
                    let xm = Self::step(sys, t, &x, mid)?;
                    sys.events(t + mid, &xm, &mut after).map_err(wrap(t + mid))?;
                    if after[i] <= 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                x = Self::step(sys, t, &x, hi)?;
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
            x = next;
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
