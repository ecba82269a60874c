//! The comparison of the Newton iterations' LUs (`docs/performance.md`, "The Newton
//! iterations' LU"), built with the `lu-comparison` feature only: `KNUCKLE_LU` chooses
//! one of diffsol's LUs for the runs on the ESDIRK34 instead of knuckle's own
//! ([`knuckle_sparse_lu::SparseAwareLu`]), and the right-hand side answers diffsol's probe
//! of a sparse matrix's pattern. `scripts/lu-comparison.sh` runs it.

use super::Shared;
use crate::sim::integrator::DynSystem;

/// The LUs compared with knuckle's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Lu {
    /// diffsol's `NalgebraLU` on its dense nalgebra matrices.
    Nalgebra,
    /// diffsol's `FaerLU` on its dense faer matrices.
    Faer,
    /// diffsol's `FaerSparseLU` on its sparse faer matrices (diffsol's coloured
    /// difference Jacobian).
    FaerSparse,
    /// SuiteSparse's KLU through diffsol, on its sparse faer matrices (diffsol's
    /// coloured difference Jacobian).
    Klu,
}

/// The LU `KNUCKLE_LU` names (`nalgebra`, `faer`, `faer-sparse`, `klu`); `None` for
/// knuckle's own (unset or `own`).
///
/// # Panics
/// On any other value: a comparison must not run the wrong LU unnoticed.
pub(super) fn chosen() -> Option<Lu> {
    match std::env::var("KNUCKLE_LU").as_deref() {
        Err(_) | Ok("own") => None,
        Ok("nalgebra") => Some(Lu::Nalgebra),
        Ok("faer") => Some(Lu::Faer),
        Ok("faer-sparse") => Some(Lu::FaerSparse),
        Ok("klu") => Some(Lu::Klu),
        Ok(other) => panic!("KNUCKLE_LU={other}: expected own, nalgebra, faer, faer-sparse or klu"),
    }
}

/// Answers diffsol's probe of the Jacobian's pattern, which it makes once per segment
/// for a sparse matrix type: a Jacobian-vector product whose vector is NaN in the
/// probed column `j` (and zero elsewhere), whose result must be NaN in every row that
/// may depend on it. The right-hand side's NaN alone misses rows (`f64::max` and the
/// comparisons of the friction and the wire's slackness drop a NaN, and at the vertical
/// rest a taut element's cross-axis couplings are exactly zero): the rows are those the
/// NaN reaches, those whose difference quotient at the point is non-zero, every row of
/// their blocks, and the rows the system's [`crate::sim::jacobian::JacobianStructure`]
/// couples to the column's block, as knuckle's own difference Jacobian closes its
/// pattern. Returns `false` (nothing written) for any other vector.
pub(super) fn answer_sparsity_probe<S: DynSystem>(
    shared: &Shared<S>,
    x: &[f64],
    t: f64,
    v: &[f64],
    y: &mut [f64],
) -> bool {
    let Some(j) = v.iter().position(|a| a.is_nan()) else { return false };
    let n = x.len();
    let mut probe = x.to_vec();
    probe[j] = f64::NAN;
    shared.eval(&probe, t, y);
    // A NaN state may well fail the right-hand side; that is no failure of the run.
    shared.failure.borrow_mut().take();
    let (mut at_point, mut shifted) = (vec![0.0; n], vec![0.0; n]);
    shared.eval(x, t, &mut at_point);
    probe.copy_from_slice(x);
    probe[j] += f64::EPSILON.sqrt() * (1.0 + x[j].abs());
    shared.eval(&probe, t, &mut shifted);
    let structure = shared.system.borrow().jacobian_structure();
    let blocks = &structure.blocks;
    let reached: Vec<usize> =
        (0..n).filter(|&i| shifted[i] != at_point[i] || y[i].is_nan()).map(|i| blocks[i]).collect();
    for i in 0..n {
        let (row, column) = (blocks[i], blocks[j]);
        if row == column || structure.couplings.contains(&(row, column)) || reached.contains(&row) {
            y[i] = f64::NAN;
        }
    }
    true
}
