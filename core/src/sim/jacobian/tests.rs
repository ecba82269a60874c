//! The difference Jacobian against the analytic one of a chain, its groups, its
//! pattern's growth and the crane's pattern at rest.

use super::*;
use crate::sim::integrator::DynSystem;

/// A chain: f_i = sin(x_{i−1}) + x_i² + cos(x_{i+1}); with `far` the last rate is
/// x_0²·x_1 instead, whose row is all zero where x_0 is.
fn chain(x: &[f64], y: &mut [f64], far: bool) {
    let n = x.len();
    for i in 0..n {
        let left = if i > 0 { x[i - 1].sin() } else { 0.0 };
        let right = if i + 1 < n { x[i + 1].cos() } else { 0.0 };
        y[i] = left + x[i] * x[i] + right;
    }
    if far {
        y[n - 1] = x[0] * x[0] * x[1];
    }
}

/// The chain's Jacobian, analytically (the oracle).
fn chain_jacobian(x: &[f64], far: bool) -> Vec<f64> {
    let n = x.len();
    let mut j = vec![0.0; n * n];
    for i in 0..n {
        if i > 0 {
            j[(i - 1) * n + i] = x[i - 1].cos();
        }
        j[i * n + i] = 2.0 * x[i];
        if i + 1 < n {
            j[(i + 1) * n + i] = -x[i + 1].sin();
        }
    }
    if far {
        for c in 0..n {
            j[c * n + n - 1] = 0.0;
        }
        j[n - 1] = 2.0 * x[0] * x[1];
        j[n + n - 1] = x[0] * x[0];
    }
    j
}

/// The whole Jacobian at `(t, x)` as diffsol asks for it, column by column.
fn jacobian_of(d: &mut DifferenceJacobian, x: &[f64], f: &mut impl FnMut(&[f64], f64, &mut [f64])) -> Vec<f64> {
    let n = x.len();
    let mut j = vec![0.0; n * n];
    for c in 0..n {
        let mut v = vec![0.0; n];
        v[c] = 1.0;
        d.product(x, 0.0, &v, &mut j[c * n..(c + 1) * n], &mut *f);
    }
    j
}

/// The whole Jacobian at `(t, x)`, its columns asked for in the order `columns`.
fn jacobian_in_order(
    d: &mut DifferenceJacobian,
    x: &[f64],
    columns: &[usize],
    f: &mut impl FnMut(&[f64], f64, &mut [f64]),
) -> Vec<f64> {
    let n = x.len();
    let mut j = vec![0.0; n * n];
    for &c in columns {
        let mut v = vec![0.0; n];
        v[c] = 1.0;
        d.product(x, 0.0, &v, &mut j[c * n..(c + 1) * n], &mut *f);
    }
    j
}

/// Columns asked for in reverse and in a shuffled order give the Jacobian of the
/// columns asked for in order bit for bit (the second implementation: a fresh
/// DifferenceJacobian asked in order), grouped after the first, and the analytic
/// Jacobian; a column asked for twice begins a new Jacobian.
#[test]
fn columns_in_any_order_give_the_same_jacobian() {
    let n = 9;
    let mut f = |x: &[f64], _t: f64, y: &mut [f64]| chain(x, y, false);
    let forward: Vec<usize> = (0..n).collect();
    let reverse: Vec<usize> = (0..n).rev().collect();
    let shuffled = [4, 0, 8, 2, 6, 1, 7, 3, 5];
    let mut in_order = DifferenceJacobian::new(JacobianStructure::none(n), true);
    let mut any_order = DifferenceJacobian::new(JacobianStructure::none(n), true);
    for (k, columns) in [&reverse[..], &shuffled[..], &reverse[..]].into_iter().enumerate() {
        let x = point(n, 0.05 * k as f64);
        let want = jacobian_in_order(&mut in_order, &x, &forward, &mut f);
        let got = jacobian_in_order(&mut any_order, &x, columns, &mut f);
        assert_eq!(got, want, "Jacobian {k}, columns {columns:?}");
        assert_close(&got, &chain_jacobian(&x, false), "the analytic Jacobian");
    }
    assert_eq!(any_order.counts(), JacobianCounts { dense: 1, grouped: 2 });
    // Column 3 twice at a new point: the second request begins a Jacobian there
    // (taken column by column, as a Jacobian asked for again at its point is).
    let x = point(n, 0.2);
    let columns: Vec<usize> = [3, 3].into_iter().chain((0..n).filter(|&c| c != 3)).collect();
    let got = jacobian_in_order(&mut any_order, &x, &columns, &mut f);
    assert_close(&got, &chain_jacobian(&x, false), "after a repeated column");
    assert_eq!(any_order.counts().grouped + any_order.counts().dense, 4, "one more Jacobian ended");
}

fn point(n: usize, shift: f64) -> Vec<f64> {
    (0..n).map(|i| 0.3 + 0.1 * i as f64 + shift).collect()
}

fn assert_close(j: &[f64], oracle: &[f64], what: &str) {
    for (k, (a, b)) in j.iter().zip(oracle).enumerate() {
        assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "{what}: entry {k}: {a} against {b}");
    }
}

/// After one Jacobian column by column, the chain's columns are differenced three
/// groups at a time (x_j, x_{j+3}, …), with the entries of the analytic Jacobian, and
/// bit for bit those of the column-by-column differences (no row depends on two
/// columns of a group).
#[test]
fn grouped_columns_are_the_single_columns() {
    let n = 9;
    let evaluations = std::cell::Cell::new(0);
    let mut f = |x: &[f64], _t: f64, y: &mut [f64]| {
        evaluations.set(evaluations.get() + 1);
        chain(x, y, false)
    };
    let mut grouped = DifferenceJacobian::new(JacobianStructure::none(n), true);
    let first = jacobian_of(&mut grouped, &point(n, 0.0), &mut f);
    assert_close(&first, &chain_jacobian(&point(n, 0.0), false), "the first Jacobian");
    let x = point(n, 0.05);
    let before = evaluations.get();
    let j = jacobian_of(&mut grouped, &x, &mut f);
    assert_eq!(grouped.counts(), JacobianCounts { dense: 1, grouped: 1 });
    assert_eq!(grouped.group_count(), 3);
    assert_eq!(evaluations.get() - before, 1 + 3, "f(x) and one difference per group");
    assert_close(&j, &chain_jacobian(&x, false), "the grouped Jacobian");
    let mut single = DifferenceJacobian::new(JacobianStructure::none(n), false);
    assert_eq!(j, jacobian_of(&mut single, &x, &mut f));
    assert_eq!(single.counts(), JacobianCounts { dense: 1, grouped: 0 });
}

/// A row that was all zero at the first Jacobian (as the reel's with the brake stuck)
/// shows in a grouped difference in a row none of the group's columns has: that
/// Jacobian is completed column by column (the analytic one, the new entries
/// included), and the next one groups on the larger pattern. A Jacobian asked for
/// twice at one point, or the first after [`DifferenceJacobian::begin_segment`], is
/// taken column by column.
#[test]
fn a_new_coupling_completes_the_jacobian_column_by_column() {
    let n = 9;
    let mut f = |x: &[f64], _t: f64, y: &mut [f64]| chain(x, y, true);
    let mut d = DifferenceJacobian::new(JacobianStructure::none(n), true);
    let mut start = point(n, 0.0);
    start[0] = 0.0;
    jacobian_of(&mut d, &start, &mut f);
    assert_eq!(d.group_count(), n, "no groups before the first Jacobian is formed into them");
    let x = point(n, 0.05);
    let j = jacobian_of(&mut d, &x, &mut f);
    assert_eq!(d.counts(), JacobianCounts { dense: 2, grouped: 0 });
    let oracle = chain_jacobian(&x, true);
    assert!(oracle[n - 1] != 0.0 && oracle[n + n - 1] != 0.0);
    assert_close(&j, &oracle, "the completed Jacobian");
    let y = point(n, 0.1);
    let j = jacobian_of(&mut d, &y, &mut f);
    assert_eq!(d.counts(), JacobianCounts { dense: 2, grouped: 1 });
    assert_close(&j, &chain_jacobian(&y, true), "grouped on the larger pattern");
    jacobian_of(&mut d, &y, &mut f);
    assert_eq!(d.counts(), JacobianCounts { dense: 3, grouped: 1 }, "the same point again");
    d.begin_segment(&JacobianStructure::none(n));
    jacobian_of(&mut d, &point(n, 0.2), &mut f);
    assert_eq!(d.counts(), JacobianCounts { dense: 4, grouped: 1 }, "a new segment");
}

/// A coupling the structure declares is in the pattern from the start, even where it
/// is zero at the first Jacobian: the grouped Jacobian then has it (no completion).
#[test]
fn declared_couplings_join_the_pattern() {
    let n = 9;
    let mut f = |x: &[f64], _t: f64, y: &mut [f64]| chain(x, y, true);
    let structure = JacobianStructure { blocks: (0..n).collect(), couplings: vec![(n - 1, 0), (n - 1, 1)] };
    let mut d = DifferenceJacobian::new(structure, true);
    let mut start = point(n, 0.0);
    start[0] = 0.0;
    jacobian_of(&mut d, &start, &mut f);
    let x = point(n, 0.05);
    let j = jacobian_of(&mut d, &x, &mut f);
    assert_eq!(d.counts(), JacobianCounts { dense: 1, grouped: 1 });
    assert_close(&j, &chain_jacobian(&x, true), "grouped with the declared coupling");
}

/// The crane with its wire: the pattern of a Jacobian at the hanging rest (p = 0,
/// where ∂q̇/∂q vanishes, and a taut element's cross-axis couplings are exactly
/// zero), closed over the crane's structure, holds every non-zero of the
/// column-by-column Jacobian later in the run, in that segment's modes: the load
/// swinging (`pendulum-release`), hoisted (`hoist`: the reel turning, its row on
/// every node), following the wave (`load-follow-wave`) and swinging with the slew
/// (`lab-test-3-wire`). The grouped Jacobian there agrees with it, with 24 groups
/// instead of 61 columns with the reel held, 46 with it turning (its row holds all
/// 30 of the wire's columns).
#[test]
fn the_cranes_pattern_at_rest_covers_the_runs() {
    for (name, t, most) in
        [("pendulum-release", 0.4, 24), ("hoist", 2.0, 46), ("load-follow-wave", 3.0, 46), ("lab-test-3-wire", 1.5, 24)]
    {
        let scenario = crate::scenario::Scenario::built_in(name).unwrap();
        let model = scenario.model(None, &[]).unwrap();
        let mut sim = scenario.simulation(&model).unwrap();
        let rest = sim.state().to_vec();
        sim.advance_to(t).unwrap();
        let later = sim.state().to_vec();
        let mut crane = sim.crane().clone();
        let n = crane.dimension();
        let structure = crane.jacobian_structure();
        // Both in the modes of the later segment.
        let mut f = |x: &[f64], _t: f64, y: &mut [f64]| crane.derivative(t, x, y).unwrap();
        let mut grouped = DifferenceJacobian::new(structure, true);
        jacobian_of(&mut grouped, &rest, &mut f);
        let j = jacobian_of(&mut grouped, &later, &mut f);
        assert_eq!(grouped.counts(), JacobianCounts { dense: 1, grouped: 1 }, "{name}: no coupling outside");
        assert!(grouped.group_count() <= most, "{name}: {} groups", grouped.group_count());
        let dense = jacobian_of(&mut DifferenceJacobian::new(JacobianStructure::none(n), false), &later, &mut f);
        let scale = dense.iter().fold(0.0f64, |m, a| m.max(a.abs()));
        for (k, (a, b)) in j.iter().zip(&dense).enumerate() {
            let (row, column) = (k % n, k / n);
            if *b != 0.0 {
                assert!(grouped.pattern[k], "{name}: entry ({row}, {column}) outside the pattern");
            }
            assert!((a - b).abs() <= 1e-9 * scale, "{name}: entry ({row}, {column}): {a} against {b}");
        }
    }
}
