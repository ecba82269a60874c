//! knuckle's sparse LU ([`SparseAwareLu`]): the factorization of the Newton iterations of
//! diffsol's ESDIRK34, which runs knuckle's crane with its wire, as a `diffsol`
//! `LinearSolver` for its nalgebra matrices.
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

//!
//! Why a crate of its own and not a library's LU: end to end on knuckle's seven wire runs,
//! diffsol's LUs took 1.42-2.95 times its instructions (the table and the command in
//! knuckle's `docs/performance.md`, section "The Newton iterations' LU"): the
//! best of them, SuiteSparse's KLU, 1.42-1.78 times. Its unsafe code (the AVX2 kernels
//! and the solves' unchecked gathers) stays here, out of the `knuckle` library.
//!
//! Modules: `ordering` (minimum degree), `factor` (analysis and refactorization), `solve`
//! (the triangular solves), `simd` (the AVX2 kernels).

mod factor;
mod ordering;
mod simd;
mod solve;
#[cfg(test)]
mod tests;

use std::cell::RefCell;

use diffsol_la::{
    Context, LaError, LinearOp, LinearSolver, Matrix, MatrixCommon, NalgebraContext, NalgebraMat, Vector,
};

/// diffsol's vector type for the nalgebra back end.
type NalgebraVector = <NalgebraMat<f64> as MatrixCommon>::V;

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

/// How the factorizations of a [`SparseAwareLu`] went.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct FactorizationCounts {
    /// Full factorizations with ordering and partial pivoting.
    analyses: usize,
    /// Refactorizations on the last analysis's pivots and pattern.
    refactorizations: usize,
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
