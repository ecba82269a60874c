//! The factorizations: the analysis (minimum-degree order, partial pivoting, the
//! symbolic pattern and the envelopes) and the refactorization on its pivots.

use super::*;
use crate::ordering::minimum_degree_order;
use crate::simd::any_outside;
#[cfg(target_arch = "x86_64")]
use crate::simd::{any_outside_avx2, subtract_scaled_avx2};

impl SparseAwareLu {
    /// Factorizes the column-major matrix `a` (n × n): by refactorization on the last
    /// analysis if it holds for this matrix, else by a new analysis, in the ordering of
    /// the first one (found by minimum degree on its matrix) once there is one.
    pub(crate) fn factorize(&mut self, a: &[f64]) {
        assert_eq!(a.len(), self.n * self.n, "an n × n matrix");
        if !self.row_map.is_empty() && self.refactor(a) {
            self.counts.refactorizations += 1;
        } else if !self.row_map.is_empty() {
            // Pivoting again in the segment's ordering, on the pattern with the matrix's
            // new non-zeros (as KLU factorizes on its one symbolic analysis).
            self.analyse_in_order(a);
            self.counts.analyses += 1;
        } else {
            self.analyse(a);
            self.counts.analyses += 1;
        }
        let (n, ld) = (self.n, self.ld);
        self.inverse_diagonal.resize(n, 0.0);
        for (j, inverse) in self.inverse_diagonal.iter_mut().enumerate() {
            *inverse = 1.0 / self.dense[j * ld + j];
        }
        if self.avx2 {
            self.copy_padded_factors();
        }
    }

    /// Copies the factors' envelopes from `dense` into [`PaddedFactors`], whose entries
    /// outside them stay zero (set by [`Self::set_envelopes`]).
    pub(crate) fn copy_padded_factors(&mut self) {
        let (n, ld) = (self.n, self.ld);
        for j in 0..n {
            let (start, end) = (self.lower_start[j], self.lower_end[j]);
            self.padded.lower[j * ld + start..j * ld + end].copy_from_slice(&self.dense[j * ld + start..j * ld + end]);
            let start = self.upper_start[j];
            self.padded.upper[j * ld + start..j * ld + j].copy_from_slice(&self.dense[j * ld + start..j * ld + j]);
        }
    }

    /// The full factorization: adds the matrix's non-zeros to the analysed pattern,
    /// orders the unknowns by minimum degree on it, factorizes with partial pivoting and
    /// derives the factors' symbolic pattern for the refactorizations that follow.
    pub(crate) fn analyse(&mut self, a: &[f64]) {
        let n = self.n;
        let pattern = &self.pattern;
        self.order = minimum_degree_order(n, |i, j| pattern[j * n + i] || a[j * n + i] != 0.0);
        self.analyse_in_order(a);
    }

    /// [`Self::analyse`] in the ordering `order`.
    pub(crate) fn analyse_in_order(&mut self, a: &[f64]) {
        let (n, ld) = (self.n, self.ld);
        for (structural, &value) in self.pattern.iter_mut().zip(a) {
            *structural |= value != 0.0;
        }
        for (&j, column) in self.order.iter().zip(self.dense.chunks_exact_mut(ld)) {
            let source = &a[j * n..(j + 1) * n];
            for (value, &i) in column.iter_mut().zip(&self.order) {
                *value = source[i];
            }
        }
        self.factor();
        self.row_map.clear();
        if self.singular {
            self.find_envelopes();
            return;
        }
        let mut row_map = self.order.clone();
        for (k, &p) in self.pivots.iter().enumerate() {
            row_map.swap(k, p);
        }
        // The symbolic elimination on the columns as bit sets: L's column k (its rows
        // below k) joins every column j > k that U's row k reaches (its fill).
        let words = n.div_ceil(64);
        let mut columns = vec![0u64; n * words];
        for (&j, bits) in self.order.iter().zip(columns.chunks_exact_mut(words)) {
            let structural = &self.pattern[j * n..(j + 1) * n];
            for (k, &i) in row_map.iter().enumerate() {
                bits[k / 64] |= u64::from(structural[i]) << (k % 64);
            }
        }
        self.lower_rows.clear();
        self.upper_columns.clear();
        self.lower_offsets.clear();
        self.upper_offsets.clear();
        self.lower_offsets.push(0);
        self.upper_offsets.push(0);
        let mut lower = vec![0u64; words];
        for k in 0..n {
            // L's column k: its rows below k.
            for (w, (l, &c)) in lower.iter_mut().zip(&columns[k * words..(k + 1) * words]).enumerate() {
                let below = if (w + 1) * 64 <= k + 1 {
                    0
                } else if w * 64 > k {
                    u64::MAX
                } else {
                    !0u64 << ((k + 1) % 64)
                };
                *l = c & below;
            }
            self.lower_rows.extend((k + 1..n).filter(|&i| lower[i / 64] >> (i % 64) & 1 == 1));
            let (word, bit) = (k / 64, k % 64);
            for (j, column) in columns.chunks_exact_mut(words).enumerate().skip(k + 1) {
                if column[word] >> bit & 1 == 1 {
                    self.upper_columns.push(j);
                    column.iter_mut().zip(&lower).for_each(|(c, l)| *c |= l);
                }
            }
            self.lower_offsets.push(self.lower_rows.len());
            self.upper_offsets.push(self.upper_columns.len());
        }
        for (column, bits) in self.symbolic.chunks_exact_mut(n).zip(columns.chunks_exact(words)) {
            for (k, s) in column.iter_mut().enumerate() {
                *s = bits[k / 64] >> (k % 64) & 1 == 1;
            }
        }
        self.outside.clear();
        self.outside.extend(self.pattern.iter().map(|&structural| if structural { 0 } else { !(1u64 << 63) }));
        // What a refactorization copies from A, and the fill it clears.
        self.copies.clear();
        self.fill.clear();
        for (l, (&j, symbolic)) in self.order.iter().zip(self.symbolic.chunks_exact(n)).enumerate() {
            let structural = &self.pattern[j * n..(j + 1) * n];
            for (k, (&i, &s)) in row_map.iter().zip(symbolic).enumerate() {
                if structural[i] {
                    self.copies.push((l * ld + k, j * n + i));
                } else if s {
                    self.fill.push(l * ld + k);
                }
            }
        }
        // The envelopes of the symbolic factors, which hold for every refactorization.
        let symbolic = std::mem::take(&mut self.symbolic);
        self.set_envelopes(|i, j| symbolic[j * n + i]);
        self.symbolic = symbolic;
        self.row_map = row_map;
    }

    /// Refactorizes on the last analysis's ordering, pivots and symbolic pattern.
    /// Returns `false`, leaving `dense` to a new analysis, if the matrix has a non-zero
    /// outside that pattern or a pivot below [`PIVOT_THRESHOLD`] of its column.
    pub(crate) fn refactor(&mut self, a: &[f64]) -> bool {
        #[cfg(target_arch = "x86_64")]
        let outside = if self.avx2 {
            // SAFETY: `avx2` is set from `is_x86_feature_detected!("avx2")`.
            unsafe { any_outside_avx2(a, &self.outside) }
        } else {
            any_outside(a, &self.outside)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let outside = any_outside(a, &self.outside);
        if outside {
            return false;
        }
        for &(to, from) in &self.copies {
            self.dense[to] = a[from];
        }
        for &to in &self.fill {
            self.dense[to] = 0.0;
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set from `is_x86_feature_detected!("avx2")`.
            return unsafe { self.eliminate_avx2() };
        }
        self.eliminate()
    }

    /// The refactorization's elimination on the symbolic pattern, each update over L's
    /// column's span (its first to its last row: contiguous loops, in which the zeros
    /// between its rows change nothing, so the rounding is the sparse update's).
    #[inline(always)]
    pub(crate) fn eliminate(&mut self) -> bool {
        let (n, ld) = (self.n, self.ld);
        for k in 0..n {
            let Ok(span) = self.pivot_column(k) else { return false };
            let Some((first, last)) = span else { continue };
            let (left, right) = self.dense.split_at_mut((k + 1) * ld);
            let multipliers = &left[k * ld + first..=k * ld + last];
            for &j in &self.upper_columns[self.upper_offsets[k]..self.upper_offsets[k + 1]] {
                let target = &mut right[(j - k - 1) * ld..(j - k) * ld];
                let u = target[k];
                if u != 0.0 {
                    for (t, l) in target[first..=last].iter_mut().zip(multipliers) {
                        *t -= u * l;
                    }
                }
            }
        }
        self.singular = false;
        true
    }

    /// Step `k` of a refactorization: `Err` if its pivot is zero or below
    /// [`PIVOT_THRESHOLD`] of the largest entry under it, else L's column `k` divided by
    /// the pivot and its first and last row below the diagonal (`None` without any).
    #[inline(always)]
    pub(crate) fn pivot_column(&mut self, k: usize) -> Result<Option<(usize, usize)>, ()> {
        let rows = &self.lower_rows[self.lower_offsets[k]..self.lower_offsets[k + 1]];
        let column = &mut self.dense[k * self.ld..(k + 1) * self.ld];
        let pivot = column[k];
        let largest = rows.iter().fold(0.0f64, |m, &i| m.max(column[i].abs()));
        if pivot == 0.0 || pivot.abs() < PIVOT_THRESHOLD * largest {
            return Err(());
        }
        let (Some(&first), Some(&last)) = (rows.first(), rows.last()) else { return Ok(None) };
        let inverse = 1.0 / pivot;
        column[first..=last].iter_mut().for_each(|l| *l *= inverse);
        Ok(Some((first, last)))
    }

    /// [`Self::eliminate`] with AVX2: each update over L's column's span widened to
    /// whole groups of four rows, four values per operation, with the multipliers taken
    /// from a copy that is zero outside the column's rows (so the rows added change
    /// nothing: t − u·0 = t), and separate multiply and subtract, so the rounding is
    /// the scalar loop's.
    ///
    /// # Safety
    /// The processor has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn eliminate_avx2(&mut self) -> bool {
        let (n, ld) = (self.n, self.ld);
        assert!(self.multipliers.len() == ld && self.dense.len() == ld * n);
        for k in 0..n {
            let Ok(span) = self.pivot_column(k) else { return false };
            let Some((first, last)) = span else { continue };
            let (left, right) = self.dense.split_at_mut((k + 1) * ld);
            let multipliers = &mut self.multipliers;
            multipliers[first..=last].copy_from_slice(&left[k * ld + first..=k * ld + last]);
            let (start, end) = (first / 4 * 4, (last + 1).div_ceil(4) * 4);
            let m = multipliers.as_ptr();
            for &j in &self.upper_columns[self.upper_offsets[k]..self.upper_offsets[k + 1]] {
                let target = &mut right[(j - k - 1) * ld..(j - k) * ld];
                let u = target[k];
                if u != 0.0 {
                    // SAFETY: `end <= ld`, the length of `target` and of `multipliers`;
                    // AVX2 as this function's.
                    unsafe { subtract_scaled_avx2(target.as_mut_ptr(), u, m, start, end) };
                }
            }
            multipliers[first..=last].fill(0.0);
        }
        self.singular = false;
        true
    }

    /// Factorizes the column-major matrix in `dense` in place with partial pivoting.
    pub(crate) fn factor(&mut self) {
        let (n, ld) = (self.n, self.ld);
        self.singular = false;
        for k in 0..n {
            let column = &self.dense[k * ld..(k + 1) * ld];
            let mut p = k;
            for i in k + 1..n {
                if column[i].abs() > column[p].abs() {
                    p = i;
                }
            }
            self.pivots[k] = p;
            if column[p] == 0.0 {
                self.singular = true;
                continue;
            }
            if p != k {
                for j in 0..n {
                    self.dense.swap(j * ld + k, j * ld + p);
                }
            }
            let (left, right) = self.dense.split_at_mut((k + 1) * ld);
            let column = &mut left[k * ld..];
            let inverse = 1.0 / column[k];
            column[k + 1..].iter_mut().for_each(|l| *l *= inverse);
            // The updates stop at the last non-zero multiplier (skipping only exact
            // zeros, so the rounding is the dense update's).
            let end = column[k + 1..].iter().rposition(|&v| v != 0.0).map_or(k + 1, |i| k + 2 + i);
            let multipliers = &column[k + 1..end];
            if multipliers.is_empty() {
                continue;
            }
            for target in right.chunks_exact_mut(ld) {
                let u = target[k];
                if u != 0.0 {
                    for (a, l) in target[k + 1..end].iter_mut().zip(multipliers) {
                        *a -= u * l;
                    }
                }
            }
        }
    }

    /// Finds each factor column's envelope (`lower_start`, `lower_end`, `upper_start`) in
    /// the numeric factors in `dense` (for a singular matrix, which has no symbolic
    /// factors).
    pub(crate) fn find_envelopes(&mut self) {
        let (dense, ld) = (std::mem::take(&mut self.dense), self.ld);
        self.set_envelopes(|i, j| dense[j * ld + i] != 0.0);
        self.dense = dense;
    }

    /// Sets each factor column's envelope from where the factors may be non-zero
    /// (`non_zero(i, j)` for row `i` and column `j`): L's from its first to its last
    /// non-zero below the diagonal, U's from its first non-zero to the diagonal.
    pub(crate) fn set_envelopes(&mut self, non_zero: impl Fn(usize, usize) -> bool) {
        let n = self.n;
        for j in 0..n {
            let below = j + 1..n;
            self.lower_start[j] = below.clone().find(|&i| non_zero(i, j)).unwrap_or(j + 1);
            self.lower_end[j] = below.rev().find(|&i| non_zero(i, j)).map_or(j + 1, |i| i + 1);
            self.upper_start[j] = (0..j).find(|&i| non_zero(i, j)).unwrap_or(j);
        }
        // The padded factors' envelopes in whole groups of four, their values zero until
        // the factorization copies them.
        let stride = self.ld;
        let groups = |start: usize, end: usize| if end > start { (start / 4 * 4, end.div_ceil(4) * 4) } else { (0, 0) };
        self.padded = PaddedFactors {
            stride,
            lower: vec![0.0; stride * n],
            upper: vec![0.0; stride * n],
            lower_updates: (0..n)
                .map(|j| (j, groups(self.lower_start[j], self.lower_end[j])))
                .filter(|(_, (start, end))| end > start)
                .map(|(j, (start, end))| (j, start, end))
                .collect(),
            upper_updates: (0..n).map(|j| groups(self.upper_start[j], j)).collect(),
        };
    }
}
