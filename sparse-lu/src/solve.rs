//! The solves on the factors: forward and back substitution on the columns' envelopes,
//! with AVX2 on the padded factors, and the transposed solve.

use super::*;
#[cfg(target_arch = "x86_64")]
use crate::simd::subtract_scaled_avx2;

impl SparseAwareLu {
    /// Solves L·U·y = b (b already row-pivoted: P·B·y = P·b for the permuted matrix B),
    /// in place, on each factor column's envelope (L's from its first to its last
    /// non-zero below the diagonal, U's from its first non-zero to the diagonal), which
    /// the ordering keeps short. Skipping the zeros outside it changes no rounding.
    #[inline(always)]
    pub(crate) fn solve_permuted_envelope(&self, y: &mut [f64]) {
        let (n, ld) = (self.n, self.ld);
        for j in 0..n {
            let yj = y[j];
            let (start, end) = (self.lower_start[j], self.lower_end[j]);
            if yj != 0.0 && end > start {
                let column = &self.dense[j * ld + start..j * ld + end];
                for (yi, l) in y[start..end].iter_mut().zip(column) {
                    *yi -= yj * l;
                }
            }
        }
        for j in (0..n).rev() {
            y[j] *= self.inverse_diagonal[j];
            let yj = y[j];
            let start = self.upper_start[j];
            if yj != 0.0 && start < j {
                let column = &self.dense[j * ld + start..j * ld + j];
                for (yi, u) in y[start..j].iter_mut().zip(column) {
                    *yi -= yj * u;
                }
            }
        }
    }

    /// [`Self::solve_permuted_envelope`] on the padded factors with AVX2: four values per
    /// operation in whole groups of four (separate multiply and subtract, so the
    /// rounding is the scalar loop's; the padding's zeros change no value). `y` holds
    /// `padded.stride` values, those past the order zero.
    ///
    /// # Safety
    /// The processor has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn solve_permuted_avx2(&self, y: &mut [f64]) {
        let PaddedFactors { stride, lower, upper, lower_updates, upper_updates } = &self.padded;
        let (n, stride) = (self.n, *stride);
        assert!(y.len() == stride && lower.len() == stride * n && upper.len() == stride * n);
        assert!(upper_updates.len() == n && self.inverse_diagonal.len() == n);
        let y = y.as_mut_ptr();
        // SAFETY: `end <= stride`, the length of `y` and of the column (`set_envelopes`
        // builds the updates so); AVX2 as this function's.
        let update = |yj: f64, column: *const f64, start: usize, end: usize| unsafe {
            subtract_scaled_avx2(y, yj, column, start, end)
        };
        for &(j, start, end) in lower_updates {
            debug_assert!(j < n && start < end && end <= stride && (end - start) % 4 == 0);
            // SAFETY: `j < n <= stride`.
            let yj = unsafe { *y.add(j) };
            if yj != 0.0 {
                update(yj, lower[j * stride..].as_ptr(), start, end);
            }
        }
        for (j, &(start, end)) in upper_updates.iter().enumerate().rev() {
            debug_assert!(end <= stride && (end - start) % 4 == 0);
            // SAFETY: `j < n <= stride`.
            let yj = unsafe {
                let yj = y.add(j);
                *yj *= self.inverse_diagonal[j];
                *yj
            };
            if yj != 0.0 && end > start {
                update(yj, upper[j * stride..].as_ptr(), start, end);
            }
        }
    }

    /// Solves L·U·y = b in place (b already row-pivoted).
    pub(crate) fn solve_permuted(&self, y: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set from `is_x86_feature_detected!("avx2")`.
            return unsafe { self.solve_permuted_avx2(y) };
        }
        self.solve_permuted_envelope(y)
    }

    /// Solves (L·U)ᵀ·w = b in place: Uᵀ·z = b, then Lᵀ·w = z (the caller applies Pᵀ,
    /// y = Pᵀ·w, as it scatters).
    pub(crate) fn solve_permuted_transpose(&self, y: &mut [f64]) {
        let (n, ld) = (self.n, self.ld);
        for j in 0..n {
            let start = self.upper_start[j];
            let column = &self.dense[j * ld + start..j * ld + j];
            let dot: f64 = y[start..j].iter().zip(column).map(|(a, u)| a * u).sum();
            y[j] = (y[j] - dot) * self.inverse_diagonal[j];
        }
        for j in (0..n).rev() {
            let (start, end) = (self.lower_start[j], self.lower_end[j]);
            let column = &self.dense[j * ld + start..j * ld + end];
            let dot: f64 = y[start..end].iter().zip(column).map(|(a, l)| a * l).sum();
            y[j] -= dot;
        }
    }

    /// Solves A·x = b (or Aᵀ·x = b) in place through the permuted matrix: with
    /// B = Q·A·Qᵀ, A·x = b is B·(Q·x) = Q·b.
    pub(crate) fn solve_slice(&self, x: &mut [f64], transpose: bool) {
        let mut y = self.scratch.borrow_mut();
        // A·x = b: the right-hand side gathered in the factors' row order (the ordering
        // and the pivots composed, `row_map`), the unknowns scattered from their column
        // order; Aᵀ·x = b the other way round.
        let (gather, scatter) = if transpose { (&self.order, &self.row_map) } else { (&self.row_map, &self.order) };
        assert!(x.len() >= self.n && y.len() >= self.n && gather.len() == self.n && scatter.len() == self.n);
        // The orderings are permutations of 0..n (`analyse`), which the bounds checks of
        // these 2n moves would test again on every solve.
        for (yk, &i) in y.iter_mut().zip(gather) {
            debug_assert!(i < self.n);
            // SAFETY: `i < n <= x.len()`: `gather` is a permutation of 0..n.
            *yk = unsafe { *x.get_unchecked(i) };
        }
        if transpose {
            self.solve_permuted_transpose(&mut y);
        } else {
            self.solve_permuted(&mut y);
        }
        for (yk, &i) in y.iter().zip(scatter) {
            debug_assert!(i < self.n);
            // SAFETY: as above, `scatter` is a permutation of 0..n.
            unsafe { *x.get_unchecked_mut(i) = *yk };
        }
    }

    pub(crate) fn solve(&self, b: &mut NalgebraVector, transpose: bool) -> Result<(), LaError> {
        if self.order.is_empty() && self.n > 0 {
            return Err(LaError::Other("the LU is used before its matrix is set".into()));
        }
        if self.singular {
            return Err(LaError::Other("the Newton iteration matrix is singular".into()));
        }
        if b.len() != self.n || b.context().nbatch() != 1 {
            return Err(LaError::Other(format!("a vector of {} values for an LU of order {}", b.len(), self.n)));
        }
        b.for_each_batch_host([], |x, [], _| self.solve_slice(x, transpose));
        Ok(())
    }
}
