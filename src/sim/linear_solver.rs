//! The LU factorization of the Newton iterations of the adaptive solver's ESDIRK34
//! ([`SparseAwareLu`]), which runs the crane with its wire.
//!
//! The iteration matrices of the crane are sparse: with the load on the wire (61 states
//! for 5 elements) about 12 % of the entries are non-zero, since each wire node couples
//! to its neighbours only and each drive to its own coordinate. diffsol's `NalgebraLU`
//! factorizes and solves them densely through nalgebra's generic triangular solves,
//! which took 62 % of the instructions of `lab-test-3-wire` (callgrind). This solver
//! orders the unknowns by minimum degree on the pattern of the segment's matrices so
//! far, factorizes densely with partial pivoting, skipping zero multipliers and
//! stopping each column's updates at its last non-zero one (an analysis, below), and
//! solves on each factor column's envelope (from the diagonal to
//! its last non-zero: contiguous loops, four values at a time where the processor has
//! AVX2), so that the many solves of the Newton iterations cost little more than the
//! factors' non-zeros (about 950 in the minimum-degree order, 1 200 in the natural
//! one). The result is the same solution to rounding; what it changes is the cost
//! (`lab-test-3-wire` at a uniform 1e-6: 1.95·10⁹ instructions against 2.29·10⁹).
//!
//! The matrices of one segment share their pattern and change little in value, so the
//! later ones are refactorized as circuit simulators' sparse LUs do (KLU's
//! `refactor`): with the ordering and the row pivots of the last full factorization
//! (the analysis) and only on the factors' symbolic pattern, the fill included. A
//! refactorization falls back to a new analysis, which pivots again, when the matrix
//! has a non-zero outside the analysed pattern (a coupling that was exactly zero at the
//! analysis, as at a symmetric pose) or when a pivot has become small: less than
//! [`PIVOT_THRESHOLD`] of the largest entry below it in its column, so that no
//! multiplier exceeds 1/[`PIVOT_THRESHOLD`] = 100 (partial pivoting keeps them at most
//! 1).
//! A new analysis keeps the ordering of the segment's first (as KLU keeps its symbolic
//! analysis for its factorizations): it pivots again and extends the symbolic pattern
//! by the matrix's new non-zeros (the minimum-degree order cost a third of an analysis).
//! A refactorization gives the analysis's factors bit for bit when its pivots are the
//! ones partial pivoting would choose, and costs a tenth of one or less: about 65 000
//! instructions on the wire runs' matrices (6 100 multiply-adds on the factors' 1 000
//! entries, over each column's span), against 500 000-700 000 for an analysis with its
//! symbolic pattern and padded factors (callgrind, 2026-12-22). The solves use the
//! envelopes of the symbolic factors, which hold for every refactorization; with AVX2
//! they and the refactorizations run on whole groups of four rows (`PaddedFactors`): a
//! solve of `pendulum-release` costs about 5 300 instructions, against 8 400 on the
//! envelopes alone (callgrind, 2026-12-22).

use std::cell::RefCell;

use diffsol::matrix::MatrixCommon;
use diffsol::{LaError, NalgebraContext, NalgebraMat};
use diffsol_la::{Context, LinearOp, LinearSolver, Matrix, Vector};

/// diffsol's vector type for the nalgebra back end.
type NalgebraVector = <NalgebraMat<f64> as diffsol::matrix::MatrixCommon>::V;

/// An LU factorization P·(Q·A·Qᵀ) = L·U for diffsol's nalgebra matrices (one batch): Q a
/// fill-reducing symmetric permutation (minimum degree), P the row pivoting, L with a
/// unit diagonal.
#[derive(Debug, Clone, Default)]
pub struct SparseAwareLu {
    /// Order of the matrix.
    n: usize,
    /// diffsol's matrix, which the operator writes into.
    matrix: Option<NalgebraMat<f64>>,
    /// The ordering: unknown `k` of the factorized matrix is unknown `order[k]` of A;
    /// empty until the first matrix arrives.
    order: Vec<usize>,
    /// The permuted matrix, then its factors (L below the diagonal, U on and above it),
    /// dense and column-major, as LAPACK's `dgetrf` stores them, with leading dimension
    /// `ld`.
    dense: Vec<f64>,
    /// The column stride of `dense` and of the padded factors: the order rounded up to
    /// a multiple of four, so that every column holds whole groups of four rows.
    ld: usize,
    /// L's column of the current elimination step, zero outside its rows, for the
    /// refactorization's updates in whole groups of four rows.
    multipliers: Vec<f64>,
    /// Row `k` was swapped with row `pivots[k]` at step `k`.
    pivots: Vec<usize>,
    /// L's column `j` is zero above row `lower_start[j]` (below the diagonal)...
    lower_start: Vec<usize>,
    /// ... and below row `lower_end[j]` (exclusive).
    lower_end: Vec<usize>,
    /// U's column `j` is zero above row `upper_start[j]`.
    upper_start: Vec<usize>,
    /// Whether this processor has AVX2, for the solves' loops.
    avx2: bool,
    /// Whether a pivot was exactly zero (the matrix is singular).
    singular: bool,
    /// The permuted right-hand side of a solve (the order rounded up to a multiple of
    /// four, as the padded factors' columns; the values past the order stay zero).
    scratch: RefCell<Vec<f64>>,
    /// The pattern analysed so far (`pattern[j * n + i]`: entry (i, j) of A has been
    /// non-zero in a matrix of this segment), the union of every analysed matrix's.
    pattern: Vec<bool>,
    /// Row `k` of the factorized matrix is row `row_map[k]` of A (the ordering and the
    /// row pivots composed); empty until an analysis succeeds.
    row_map: Vec<usize>,
    /// The factors' symbolic pattern in the factorized matrix's indices (column-major):
    /// the analysed pattern with its fill.
    symbolic: Vec<bool>,
    /// The rows below the diagonal in L's column `k`:
    /// `lower_rows[lower_offsets[k]..lower_offsets[k + 1]]`, ascending.
    lower_rows: Vec<usize>,
    /// Offsets into `lower_rows`, `n + 1` of them.
    lower_offsets: Vec<usize>,
    /// The columns right of the diagonal in U's row `k`:
    /// `upper_columns[upper_offsets[k]..upper_offsets[k + 1]]`, ascending.
    upper_columns: Vec<usize>,
    /// Offsets into `upper_columns`, `n + 1` of them.
    upper_offsets: Vec<usize>,
    /// The entries a refactorization copies: (index in `dense`, index in A), both
    /// column-major, for each entry of the analysed pattern.
    copies: Vec<(usize, usize)>,
    /// The factors' fill (symbolic entries outside the analysed pattern), which a
    /// refactorization clears.
    fill: Vec<usize>,
    /// Per entry of A (column-major): the bits of a value's magnitude where the analysed
    /// pattern has no entry, none where it has one.
    outside: Vec<u64>,
    /// Factorizations by analysis (ordering and pivoting) and by refactorization.
    counts: FactorizationCounts,
    /// 1/U's diagonal, which the solves multiply by: on the back substitution's chain of
    /// dependent columns a division costs several times a multiplication's latency.
    inverse_diagonal: Vec<f64>,
    /// The AVX2 solves' copy of the factors ([`PaddedFactors`]).
    padded: PaddedFactors,
}

/// The factors as the AVX2 solves read them: L below and U above the diagonal in two
/// column-major arrays of column stride `stride` (the order rounded up to a multiple of
/// four), zero outside each column's envelope, and each envelope widened to whole
/// aligned groups of four rows. The solves then run on groups of four values without a
/// remainder loop; the zeros they add change no value (y − y_j·0 = y).
#[derive(Debug, Clone, Default)]
struct PaddedFactors {
    /// The order rounded up to a multiple of four.
    stride: usize,
    /// L's entries below the diagonal, column `j` at `lower[j * stride..]`.
    lower: Vec<f64>,
    /// U's entries above the diagonal, column `j` at `upper[j * stride..]`.
    upper: Vec<f64>,
    /// The forward substitution's updates, in order: (j, first row, end row) for each
    /// of L's columns with entries, in whole groups of four rows.
    lower_updates: Vec<(usize, usize, usize)>,
    /// The back substitution's updates, column `j` at `upper_updates[j]`: U's rows
    /// (first, end) in whole groups of four, empty where the column has no entry above
    /// the diagonal.
    upper_updates: Vec<(usize, usize)>,
}

/// The smallest pivot a refactorization accepts, relative to the largest entry below it
/// in its column; a smaller one makes it analyse (pivot) again. Multipliers stay at most
/// 100. The factors only serve the Newton iterations as their matrix, whose residual
/// sets the solution: a less exact factorization could slow them, not change what they
/// converge to. With UMFPACK's 0.1 (its threshold for choosing pivots) small pivots
/// made 7-67 of the wire runs' analyses (67 of 75 in `load-follow-wave`); with 0.01 the
/// runs take as many steps and Newton iterations within 2 % and 1.3-6 % fewer
/// instructions (callgrind, 2026-12-22).
pub const PIVOT_THRESHOLD: f64 = 0.01;

/// Whether `a` has a non-zero where `outside` (per entry, the bits of a value's
/// magnitude where the analysed pattern has no entry) says the pattern has none: a −0.0
/// is a zero, a NaN is not. Branch-free over the whole matrix.
#[inline(always)]
fn any_outside(a: &[f64], outside: &[u64]) -> bool {
    a.iter().zip(outside).fold(0u64, |any, (v, mask)| any | (v.to_bits() & mask)) != 0
}

/// [`any_outside`] compiled for AVX2 (four entries per operation).
///
/// # Safety
/// The processor has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn any_outside_avx2(a: &[f64], outside: &[u64]) -> bool {
    any_outside(a, outside)
}

/// y[start..end] −= factor · x[start..end], four values per operation (separate multiply
/// and subtract, so the rounding is the scalar loop's).
///
/// # Safety
/// The processor has AVX2; `end − start` is a multiple of four and `y` and `x` hold `end`
/// values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn subtract_scaled_avx2(y: *mut f64, factor: f64, x: *const f64, start: usize, end: usize) {
    use std::arch::x86_64::{_mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd, _mm256_sub_pd};
    let factor = _mm256_set1_pd(factor);
    let mut i = start;
    while i < end {
        // SAFETY: `i + 4 <= end`, within `y` and `x` (the caller's contract).
        unsafe {
            let product = _mm256_mul_pd(factor, _mm256_loadu_pd(x.add(i)));
            _mm256_storeu_pd(y.add(i), _mm256_sub_pd(_mm256_loadu_pd(y.add(i)), product));
        }
        i += 4;
    }
}

/// How the factorizations of a [`SparseAwareLu`] went.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct FactorizationCounts {
    /// Full factorizations with ordering and partial pivoting.
    analyses: usize,
    /// Refactorizations on the last analysis's pivots and pattern.
    refactorizations: usize,
}

/// A minimum-degree ordering of the graph of the symmetric pattern `pattern(i, j)`
/// (order `n`): repeatedly eliminates the node with the fewest remaining neighbours (the
/// lowest index among equals) and joins its neighbours, as the fill of Gaussian
/// elimination does.
fn minimum_degree_order(n: usize, pattern: impl Fn(usize, usize) -> bool) -> Vec<usize> {
    let words = n.div_ceil(64);
    let mut adjacent = vec![0u64; n * words];
    for i in 0..n {
        for j in i + 1..n {
            if pattern(i, j) || pattern(j, i) {
                adjacent[i * words + j / 64] |= 1 << (j % 64);
                adjacent[j * words + i / 64] |= 1 << (i % 64);
            }
        }
    }
    let mut remaining = vec![0u64; words];
    for j in 0..n {
        remaining[j / 64] |= 1 << (j % 64);
    }
    let degree_of = |adjacent: &[u64], remaining: &[u64], i: usize| -> u32 {
        adjacent[i * words..(i + 1) * words].iter().zip(remaining).map(|(a, r)| (a & r).count_ones()).sum()
    };
    // The remaining nodes' degrees, kept as the graph changes: eliminating a node
    // changes the degrees of its neighbours only.
    // An eliminated node's degree is u32::MAX, above every remaining one's.
    let mut degree: Vec<u32> = (0..n).map(|i| degree_of(&adjacent, &remaining, i)).collect();
    let mut order = Vec::with_capacity(n);
    let mut neighbours = vec![0u64; words];
    for _ in 0..n {
        // The first node of the least degree.
        let (mut pick, mut least) = (0, u32::MAX);
        for (i, &d) in degree.iter().enumerate() {
            if d < least {
                (pick, least) = (i, d);
            }
        }
        degree[pick] = u32::MAX;
        remaining[pick / 64] &= !(1 << (pick % 64));
        for (w, neighbour) in neighbours.iter_mut().enumerate() {
            *neighbour = adjacent[pick * words + w] & remaining[w];
        }
        for i in 0..n {
            if neighbours[i / 64] & (1 << (i % 64)) != 0 {
                for w in 0..words {
                    adjacent[i * words + w] |= neighbours[w];
                }
                adjacent[i * words + i / 64] &= !(1 << (i % 64));
                degree[i] = degree_of(&adjacent, &remaining, i);
            }
        }
        order.push(pick);
    }
    order
}

impl SparseAwareLu {
    /// An empty factorization of order `n`.
    fn of_order(n: usize) -> SparseAwareLu {
        SparseAwareLu {
            n,
            ld: n.div_ceil(4) * 4,
            dense: vec![0.0; n.div_ceil(4) * 4 * n],
            multipliers: vec![0.0; n.div_ceil(4) * 4],
            pivots: vec![0; n],
            lower_start: vec![0; n],
            lower_end: vec![0; n],
            upper_start: vec![0; n],
            #[cfg(target_arch = "x86_64")]
            avx2: std::arch::is_x86_feature_detected!("avx2"),
            scratch: RefCell::new(vec![0.0; n.div_ceil(4) * 4]),
            pattern: vec![false; n * n],
            symbolic: vec![false; n * n],
            ..SparseAwareLu::default()
        }
    }

    /// How the factorizations went so far.
    #[cfg(test)]
    fn counts(&self) -> FactorizationCounts {
        self.counts
    }

    /// Factorizes the column-major matrix `a` (n × n): by refactorization on the last
    /// analysis if it holds for this matrix, else by a new analysis, in the ordering of
    /// the first one (found by minimum degree on its matrix) once there is one.
    fn factorize(&mut self, a: &[f64]) {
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
    fn copy_padded_factors(&mut self) {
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
    fn analyse(&mut self, a: &[f64]) {
        let n = self.n;
        let pattern = &self.pattern;
        self.order = minimum_degree_order(n, |i, j| pattern[j * n + i] || a[j * n + i] != 0.0);
        self.analyse_in_order(a);
    }

    /// [`Self::analyse`] in the ordering `order`.
    fn analyse_in_order(&mut self, a: &[f64]) {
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
    fn refactor(&mut self, a: &[f64]) -> bool {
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
    fn eliminate(&mut self) -> bool {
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
    fn pivot_column(&mut self, k: usize) -> Result<Option<(usize, usize)>, ()> {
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
    unsafe fn eliminate_avx2(&mut self) -> bool {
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
    fn factor(&mut self) {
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
    fn find_envelopes(&mut self) {
        let (dense, ld) = (std::mem::take(&mut self.dense), self.ld);
        self.set_envelopes(|i, j| dense[j * ld + i] != 0.0);
        self.dense = dense;
    }

    /// Sets each factor column's envelope from where the factors may be non-zero
    /// (`non_zero(i, j)` for row `i` and column `j`): L's from its first to its last
    /// non-zero below the diagonal, U's from its first non-zero to the diagonal.
    fn set_envelopes(&mut self, non_zero: impl Fn(usize, usize) -> bool) {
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

    /// Solves L·U·y = b (b already row-pivoted: P·B·y = P·b for the permuted matrix B),
    /// in place, on each factor column's envelope (L's from its first to its last
    /// non-zero below the diagonal, U's from its first non-zero to the diagonal), which
    /// the ordering keeps short. Skipping the zeros outside it changes no rounding.
    #[inline(always)]
    fn solve_permuted_envelope(&self, y: &mut [f64]) {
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
    unsafe fn solve_permuted_avx2(&self, y: &mut [f64]) {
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
    fn solve_permuted(&self, y: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set from `is_x86_feature_detected!("avx2")`.
            return unsafe { self.solve_permuted_avx2(y) };
        }
        self.solve_permuted_envelope(y)
    }

    /// Solves (L·U)ᵀ·w = b in place: Uᵀ·z = b, then Lᵀ·w = z (the caller applies Pᵀ,
    /// y = Pᵀ·w, as it scatters).
    fn solve_permuted_transpose(&self, y: &mut [f64]) {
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
    fn solve_slice(&self, x: &mut [f64], transpose: bool) {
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

    fn solve(&self, b: &mut NalgebraVector, transpose: bool) -> Result<(), LaError> {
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

impl LinearSolver<NalgebraMat<f64>> for SparseAwareLu {
    fn set_sparsity<C: LinearOp<V = NalgebraVector, T = f64, M = NalgebraMat<f64>, C = NalgebraContext>>(
        &mut self,
        op: &C,
    ) {
        assert_eq!(op.nrows(), op.ncols(), "the Newton iteration matrix is square");
        assert_eq!(op.context().nbatch(), 1, "one batch");
        let n = op.ncols();
        *self = SparseAwareLu::of_order(n);
        self.matrix = Some(NalgebraMat::new_from_sparsity(n, n, op.sparsity(), *op.context()));
    }

    fn set_linearisation<C: LinearOp<V = NalgebraVector, T = f64, M = NalgebraMat<f64>, C = NalgebraContext>>(
        &mut self,
        op: &C,
    ) {
        let mut matrix = self.matrix.take().expect("set_sparsity comes first");
        op.matrix_inplace(&mut matrix);
        // One batch (`set_sparsity`): the matrix's storage is n × n, column-major, read
        // as a slice rather than entry by entry through diffsol's batched indexing.
        self.factorize(matrix.inner().as_slice());
        self.matrix = Some(matrix);
    }

    fn solve_in_place(&self, b: &mut NalgebraVector) -> Result<(), LaError> {
        self.solve(b, false)
    }

    fn solve_transpose_in_place(&self, b: &mut NalgebraVector) -> Result<(), LaError> {
        self.solve(b, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// A reproducible matrix of order `n` with about `density` of its off-diagonal
    /// entries non-zero (a linear congruential generator), diagonally weighted by
    /// `diagonal`, so that it is regular but needs pivoting when `diagonal` is small.
    fn sparse_matrix(n: usize, density: f64, diagonal: f64, seed: u64) -> DMatrix<f64> {
        let mut state = seed;
        let mut uniform = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                diagonal * (1.0 + uniform())
            } else if uniform() < density {
                2.0 * uniform() - 1.0
            } else {
                0.0
            }
        })
    }

    /// Solves of A·x = b (or Aᵀ·x = b) with `lu` agree with nalgebra's LU of `a` (a
    /// second implementation) to 1e-12 relative.
    fn assert_solves(lu: &SparseAwareLu, a: &DMatrix<f64>, transpose: bool, what: &str) {
        let b = DVector::from_fn(a.nrows(), |i, _| (i as f64 * 0.7).sin() + 0.1);
        let oracle = if transpose { a.transpose() } else { a.clone() }.lu().solve(&b).expect("regular");
        let mut x = b.as_slice().to_vec();
        lu.solve_slice(&mut x, transpose);
        let error = (DVector::from_vec(x) - &oracle).norm() / oracle.norm();
        assert!(error < 1e-12, "{what}: relative error {error:e}");
    }

    fn factorized(a: &DMatrix<f64>) -> SparseAwareLu {
        let mut lu = SparseAwareLu::of_order(a.nrows());
        lu.factorize(a.as_slice());
        lu
    }

    /// Solves of A·x = b and Aᵀ·x = b agree with nalgebra's LU (a second
    /// implementation) to 1e-12 relative, on sparse matrices with and without pivoting,
    /// on a dense one and on one with a zero diagonal.
    #[test]
    fn solves_agree_with_nalgebras_lu() {
        for (seed, (n, density, diagonal)) in
            [(61, 0.12, 10.0), (61, 0.12, 1e-3), (40, 1.0, 1.0), (7, 1.0, 0.0), (1, 0.0, 2.0)].into_iter().enumerate()
        {
            let a = sparse_matrix(n, density, diagonal, seed as u64 + 1);
            let lu = factorized(&a);
            assert!(!lu.singular, "matrix {seed} is regular");
            for transpose in [false, true] {
                assert_solves(&lu, &a, transpose, &format!("matrix {seed} (n = {n}), transpose {transpose}"));
            }
        }
    }

    /// The AVX2 loops give the scalar loops' result bit for bit.
    #[test]
    fn avx2_solve_is_the_scalar_solve() {
        let a = sparse_matrix(61, 0.12, 1e-2, 9);
        let mut lu = factorized(&a);
        let b: Vec<f64> = (0..61).map(|i| (i as f64).cos()).collect();
        let mut fast = b.clone();
        lu.solve_slice(&mut fast, false);
        lu.avx2 = false;
        let mut scalar = b;
        lu.solve_slice(&mut scalar, false);
        assert_eq!(fast, scalar);
    }

    /// The ordering is a permutation, and on an arrow matrix (a dense first row and
    /// column) it keeps the hub for the end, so the factors have no fill: as many
    /// non-zeros as the matrix.
    #[test]
    fn minimum_degree_factors_an_arrow_without_fill() {
        let n = 70;
        let order = minimum_degree_order(n, |i, j| i == 0 || j == 0 || i == j);
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (0..n).collect::<Vec<_>>());
        let a = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                4.0
            } else if i == 0 || j == 0 {
                1.0
            } else {
                0.0
            }
        });
        let lu = factorized(&a);
        let factor_non_zeros = lu.dense.iter().filter(|&&v| v != 0.0).count();
        assert_eq!(factor_non_zeros, 3 * n - 2);
        let natural_fill = {
            let mut natural = SparseAwareLu::of_order(n);
            natural.order = (0..n).collect();
            natural.analyse_in_order(a.as_slice());
            natural.dense.iter().filter(|&&v| v != 0.0).count()
        };
        assert!(natural_fill > n * n / 2, "in the natural order the hub fills the factors: {natural_fill}");
    }

    /// Refactorizing the analysed matrix itself takes the analysis's pivots and gives
    /// its factors bit for bit.
    #[test]
    fn refactorization_reproduces_the_analysis() {
        let a = sparse_matrix(61, 0.12, 1e-2, 21);
        let mut lu = factorized(&a);
        let analysed = lu.dense.clone();
        lu.factorize(a.as_slice());
        assert_eq!(lu.counts(), FactorizationCounts { analyses: 1, refactorizations: 1 });
        assert_eq!(lu.dense, analysed);
        // The same without AVX2.
        lu.avx2 = false;
        lu.factorize(a.as_slice());
        assert_eq!(lu.counts(), FactorizationCounts { analyses: 1, refactorizations: 2 });
        assert_eq!(lu.dense, analysed);
    }

    /// Matrices of one pattern whose values drift by up to ±20 % are refactorized, not
    /// analysed, and solve as nalgebra's LU does.
    #[test]
    fn refactorizations_follow_changing_values() {
        let a = sparse_matrix(61, 0.12, 10.0, 5);
        let mut lu = factorized(&a);
        let mut state = 17u64;
        for step in 0..20 {
            let b = a.map(|v| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                v * (0.8 + 0.4 * (state >> 11) as f64 / (1u64 << 53) as f64)
            });
            lu.factorize(b.as_slice());
            assert_solves(&lu, &b, step % 2 == 1, &format!("drifted matrix {step}"));
        }
        assert_eq!(lu.counts(), FactorizationCounts { analyses: 1, refactorizations: 20 });
    }

    /// A non-zero outside the analysed pattern, or a pivot that has become small, makes
    /// the factorization analyse (pivot) again in the first analysis's ordering, its
    /// symbolic pattern holding the new entry, and the solves stay right.
    #[test]
    fn a_new_non_zero_or_a_small_pivot_is_analysed_again() {
        let a = sparse_matrix(61, 0.12, 10.0, 8);
        let n = a.nrows();
        let mut lu = factorized(&a);
        // An entry where neither the matrix nor the factors' fill has one.
        let (l, k) = (0..n)
            .flat_map(|l| (0..n).map(move |k| (l, k)))
            .find(|&(l, k)| !lu.symbolic[l * n + k])
            .expect("the factors are not full");
        let mut b = a.clone();
        let row = lu.row_map[k];
        b[(row, lu.order[l])] = 0.5;
        let order = lu.order.clone();
        lu.factorize(b.as_slice());
        assert_eq!(lu.counts().analyses, 2, "a new non-zero");
        assert_eq!(lu.order, order, "the analysis keeps the ordering");
        let k = lu.row_map.iter().position(|&r| r == row).expect("a permutation");
        assert!(lu.symbolic[l * n + k], "and its symbolic pattern has the new entry");
        assert_solves(&lu, &b, false, "the new non-zero");
        // The first pivot with entries below it, made a thousandth of the largest.
        let k = (0..n).find(|&k| lu.lower_offsets[k + 1] > lu.lower_offsets[k]).expect("L has entries");
        let (row, column) = (lu.row_map[k], lu.order[k]);
        let largest = (0..n).filter(|&i| i != row).map(|i| b[(i, column)].abs()).fold(0.0, f64::max);
        b[(row, column)] = 1e-3 * largest;
        lu.factorize(b.as_slice());
        assert_eq!(lu.counts(), FactorizationCounts { analyses: 3, refactorizations: 0 }, "a small pivot");
        assert_solves(&lu, &b, true, "the small pivot");
    }

    /// A singular matrix gives an error, not a solution.
    #[test]
    fn a_singular_matrix_is_an_error() {
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 0.0, 2.0, 4.0, 0.0, 0.0, 0.0, 1.0]);
        let lu = factorized(&a);
        assert!(lu.singular);
        let mut b = NalgebraVector::from_vec(vec![1.0, 2.0, 3.0], NalgebraContext::default());
        let error = lu.solve(&mut b, false).expect_err("singular");
        assert!(error.to_string().contains("singular"), "{error}");
    }
}
