//! The hybrid solver's life: its construction and accessors, restarts, and the
//! advance through segments, steps, breakpoints and events.

use super::rows::{Rows, Sampled};
use super::*;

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

    /// Advances to `t_end` (or until `observe` returns `false`), segment by segment,
    /// calling `observe(system, t, x)` at the start (first call only), after every
    /// internal step, at every breakpoint and at every event, and at `t_end`. Returns
    /// `false` if `observe` stopped it.
    pub fn advance_to(
        &mut self,
        t_end: f64,
        mut observe: impl FnMut(&mut S, f64, &[f64]) -> bool,
    ) -> Result<bool, SolverError<S::Error>> {
        self.advance(t_end, |sys, t, x, _| observe(sys, t, x), None)
    }

    /// Advances to `t_end` as [`HybridSolver::advance_to`] does, with the same steps,
    /// calling `observe(system, t, x, Sampled::Step)` where that calls its `observe`,
    /// and `observe(system, t, x, Sampled::Row)` at every time of `grid` up to `t_end`
    /// besides: the state there is the step's interpolant (diffsol's dense output)
    /// between the solver's own steps, so the rows never change the solution. At a time
    /// a step, breakpoint or event lands on, the row comes after the step. Returns
    /// `false` if `observe` stopped it.
    pub fn advance_sampled(
        &mut self,
        t_end: f64,
        grid: &mut RowGrid,
        observe: impl FnMut(&mut S, f64, &[f64], Sampled) -> bool,
    ) -> Result<bool, SolverError<S::Error>> {
        let mut scratch = vec![0.0; self.x.len()];
        let mut rows = Rows { grid, t_end, scratch: &mut scratch };
        self.advance(t_end, observe, Some(&mut rows))
    }

    /// [`HybridSolver::advance_to`], with the rows of `rows` if given.
    fn advance(
        &mut self,
        t_end: f64,
        mut observe: impl FnMut(&mut S, f64, &[f64], Sampled) -> bool,
        mut rows: Option<&mut Rows<'_>>,
    ) -> Result<bool, SolverError<S::Error>> {
        if self.is_ahead() {
            // After `advance_beyond`: a fresh segment from the reported state.
            self.restart()?;
        }
        if !self.started {
            let mut sys = self.shared.system.borrow_mut();
            begin_segment(&mut *sys, self.t, &self.x)?;
            self.started = true;
            if !observe(&mut sys, self.t, &self.x, Sampled::Step) {
                return Ok(false);
            }
            if let Some(rows) = rows.as_deref_mut() {
                if !rows.at(&mut *sys, self.t, &self.x, &mut observe) {
                    return Ok(false);
                }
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
                if !observe(&mut sys, t, &self.x, Sampled::Step) {
                    return Ok(false);
                }
                if let Some(rows) = rows.as_deref_mut() {
                    if !rows.at(&mut *sys, t, &self.x, &mut observe) {
                        return Ok(false);
                    }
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
            let (go_on, segment_ended) = self.step(limit, t_end, &mut observe, rows.as_deref_mut())?;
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
        observe: &mut impl FnMut(&mut S, f64, &[f64], Sampled) -> bool,
        mut rows: Option<&mut Rows<'_>>,
    ) -> Result<(bool, bool), SolverError<S::Error>> {
        let wrap = |t: f64| move |source| SolverError::from(IntegrationError::System { t, source });
        let segment = self.segment.as_mut().expect("a live segment");
        let reason = segment.step();
        if let Some(e) = self.shared.failure.borrow_mut().take() {
            return Err(e.into());
        }
        let t_before = self.t;
        let reason = reason.map_err(|e| SolverError::Solver { t: t_before, message: e.to_string() })?;
        if let Some(rows) = rows.as_deref_mut() {
            // The rows inside the step, from its interpolant, before the step's end is
            // reported (and an event there switches the modes).
            let t_new = match reason {
                OdeSolverStopReason::RootFound(t_root, _) => t_root,
                _ => segment.time().min(limit),
            };
            let mut sys = self.shared.system.borrow_mut();
            if !rows.within(&mut **segment, &mut *sys, t_new, observe)? {
                return Ok((false, false));
            }
        }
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
        let go_on = observe(&mut sys, self.t, x, Sampled::Step)
            && rows.is_none_or(|rows| rows.at(&mut *sys, self.t, x, observe));
        Ok((go_on, ended))
    }
}
