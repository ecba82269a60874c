//! The LU against nalgebra's, and its analyses and refactorizations.

use super::*;
use crate::ordering::minimum_degree_order;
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
