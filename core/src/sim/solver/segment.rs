//! One segment of a run: the diffsol method (BDF or ESDIRK34) on the segment's
//! problem, both in one value, built from the system's closures.

use super::*;

/// One segment's BDF, behind an object so that the closures' types need no name.
pub(super) trait Segment {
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

impl<'s, S: DynHybrid + 's> HybridSolver<'s, S> {
    /// A fresh BDF from the time and state reached.
    pub(super) fn start_segment(&mut self) -> Result<(), SolverError<S::Error>> {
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
}
