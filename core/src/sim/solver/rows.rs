//! The rows of [`HybridSolver::advance_sampled`]: the times of a fixed output interval
//! ([`RowGrid`]) and the state there, interpolated inside the solver's last step (diffsol's
//! dense output) or taken where a step, breakpoint or event lands on a row's time.

use super::segment::Segment;
#[cfg(doc)]
use super::HybridSolver;
use super::SolverError;

/// The times of the rows of [`HybridSolver::advance_sampled`]: every `dt` (`dt`, 2 `dt`,
/// ..., the k-th computed as k `dt`, not summed) and the end of the advance, or the
/// times of a list (a recording's, [`crate::calibration`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RowGrid {
    times: RowTimes,
    /// The next row's index: k of k `dt`, or one past the list's next entry.
    k: u64,
    /// The time of the last row given \[s\].
    last: f64,
}

/// Where a [`RowGrid`]'s rows fall.
#[derive(Debug, Clone, PartialEq)]
enum RowTimes {
    Every(f64),
    At(Vec<f64>),
}

impl RowGrid {
    /// Rows every `dt` \[s\] (positive, finite) from `dt` on.
    pub fn new(dt: f64) -> Self {
        assert!(dt > 0.0 && dt.is_finite(), "a row interval is positive and finite");
        RowGrid { times: RowTimes::Every(dt), k: 1, last: f64::NEG_INFINITY }
    }

    /// Rows at `times` \[s\] (finite, strictly increasing, from 0 on) and no others.
    pub fn at(times: Vec<f64>) -> Self {
        assert!(times.iter().all(|t| t.is_finite() && *t >= 0.0), "row times are finite and not negative");
        assert!(times.windows(2).all(|w| w[0] < w[1]), "row times increase");
        RowGrid { times: RowTimes::At(times), k: 1, last: f64::NEG_INFINITY }
    }

    /// The time of row `k` (from 1), if there is one.
    fn time(&self, k: u64) -> Option<f64> {
        match &self.times {
            RowTimes::Every(dt) => Some(k as f64 * dt),
            RowTimes::At(times) => times.get(k as usize - 1).copied(),
        }
    }

    /// The next row's time before or at `t_end`, if any is left.
    fn next(&self, t_end: f64) -> Option<f64> {
        let t = self.time(self.k)?;
        let t = match self.times {
            RowTimes::Every(_) => t.min(t_end),
            RowTimes::At(_) => t,
        };
        (t > self.last && t <= t_end).then_some(t)
    }

    /// Marks the row at `t` as given.
    fn given(&mut self, t: f64) {
        self.last = t;
        while self.time(self.k).is_some_and(|next| next <= t) {
            self.k += 1;
        }
    }
}

/// What [`HybridSolver::advance_sampled`] hands its callback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampled {
    /// A solver instant: the start, a step's end, a breakpoint, an event.
    Step,
    /// A time of the [`RowGrid`], interpolated between steps or on one.
    Row,
}

/// The rows of one [`HybridSolver::advance_sampled`]: the grid, the advance's end and a
/// state buffer for the interpolant.
pub(super) struct Rows<'r> {
    pub(super) grid: &'r mut RowGrid,
    pub(super) t_end: f64,
    pub(super) scratch: &'r mut [f64],
}

impl Rows<'_> {
    /// What a step resolves at `t` \[s\]: rows closer to a step's end than this are on it.
    fn resolution(t: f64) -> f64 {
        1e-12 * (1.0 + t.abs())
    }

    /// The rows before `t_new`, inside the last step of `segment` (its interpolant);
    /// `false` if one stopped the advance.
    pub(super) fn within<S, E: std::error::Error + 'static>(
        &mut self,
        segment: &mut dyn Segment,
        sys: &mut S,
        t_new: f64,
        observe: &mut impl FnMut(&mut S, f64, &[f64], Sampled) -> bool,
    ) -> Result<bool, SolverError<E>> {
        while let Some(t) = self.grid.next(self.t_end).filter(|&t| t < t_new - Self::resolution(t_new)) {
            segment.interpolate_into(t, self.scratch).map_err(|e| SolverError::Solver { t, message: e.to_string() })?;
            self.grid.given(t);
            if !observe(sys, t, self.scratch, Sampled::Row) {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The row at the reported `(t, x)` if one falls there; `false` if it stopped the
    /// advance.
    pub(super) fn at<S>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &[f64],
        observe: &mut impl FnMut(&mut S, f64, &[f64], Sampled) -> bool,
    ) -> bool {
        match self.grid.next(self.t_end).filter(|&t_row| t_row <= t + Self::resolution(t)) {
            Some(t_row) => {
                self.grid.given(t_row.max(t));
                observe(sys, t, x, Sampled::Row)
            }
            None => true,
        }
    }
}
