//! The finite-difference Jacobian of the adaptive solver ([`DifferenceJacobian`]): the
//! columns diffsol asks for one at a time, each a forward difference, and with the
//! load on the wire whole groups of columns from one right-hand side.
//!
//! diffsol builds the Jacobian column by column, J·e_j for j = 0..n, from the
//! Jacobian-vector products of its closure (in that order today; [`DifferenceJacobian`]
//! takes the columns of a point in any order, a Jacobian ending when all n are
//! delivered); a forward difference costs one right-hand side per column, 61 with the
//! crane on 5 wire elements, and those were 45-71 % of the
//! wire runs' right-hand sides. Columns that share no non-zero row can be differenced
//! together (Curtis, Powell and Reid 1974): f(x + ε Σ_{k∈G} e_k) − f(x) holds each
//! column k of the group G in its own rows. [`DifferenceJacobian`] finds the pattern
//! from whole (dense) difference Jacobians, closes it over the system's blocks and
//! structure ([`JacobianStructure`]: a wire node's three coordinates couple together
//! and to its neighbours' whatever the pose, since at the vertical rest a taut
//! element's cross-axis couplings are exactly zero and a slack one's vanish), groups
//! the columns greedily, and differences a group per right-hand side. A pattern seen
//! once stays (the union over the run), so that a coupling that comes and goes, as a
//! reel that the brake holds and then lets turn, has its rows kept.
//!
//! The first Jacobian of every segment is taken column by column: a segment begins at
//! an event or a breakpoint, where the modes change what couples (a stuck brake makes
//! the reel's row zero, a released one couples it to every node of the wire), and its
//! non-zeros join the pattern. A grouped difference that is non-zero in a row none of
//! its columns has in the pattern shows that the pattern misses an entry: that
//! Jacobian is completed column by column (its earlier groups are exact, since the
//! missed row was not given to any of their columns), the entries join the pattern and
//! the groups are formed again. A Jacobian asked for again at the point of the last
//! one (diffsol does so when the Newton iterations fail with a fresh Jacobian) is also
//! taken column by column. What a grouped column can get wrong is an entry missing
//! from the pattern in a row that another column of its group has: the closure over
//! the blocks and the structure is there to leave none. A wrong entry would slow the
//! Newton iterations, not change the solution, which the residual sets.

/// The couplings a system's Jacobian may have whatever its state, beyond those a
/// difference Jacobian has shown: states in one block couple as a whole, and the
/// listed pairs of blocks couple always.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct JacobianStructure {
    /// The block of each state, a number below the number of states (states of a block
    /// couple as a whole: a non-zero between two states makes every entry between their
    /// blocks one).
    pub blocks: Vec<usize>,
    /// Pairs (rows' block, columns' block) whose entries may be non-zero at any state.
    pub couplings: Vec<(usize, usize)>,
}

impl JacobianStructure {
    /// No structure for `n` states: each its own block, no coupling known in advance.
    pub fn none(n: usize) -> JacobianStructure {
        JacobianStructure { blocks: (0..n).collect(), couplings: Vec::new() }
    }
}

/// How the Jacobians were taken.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct JacobianCounts {
    /// Jacobians differenced column by column.
    pub dense: u64,
    /// Jacobians differenced a group of columns at a time.
    pub grouped: u64,
}

/// The forward-difference Jacobian of a right-hand side, column by column as diffsol
/// asks for it (see the module documentation).
#[derive(Debug, Clone)]
pub struct DifferenceJacobian {
    n: usize,
    /// Whether columns may be grouped (else every column is its own difference).
    grouping: bool,
    structure: JacobianStructure,
    /// The point of the cached right-hand side `f`, and |x|.
    point: Option<(f64, Vec<f64>)>,
    norm_x: f64,
    f: Vec<f64>,
    shifted: Vec<f64>,
    /// The pattern (column-major, `pattern[j * n + i]` for row i of column j): every
    /// non-zero a dense Jacobian has shown, closed over the structure.
    pattern: Vec<bool>,
    /// The pattern as bit masks (all ones where it has an entry), as the grouped columns
    /// are read out.
    masks: Vec<u64>,
    /// Whether `groups` are formed from the current pattern.
    grouped_pattern: bool,
    /// The column groups, each column's group, and the rows each group holds.
    groups: Vec<Vec<usize>>,
    group_of: Vec<usize>,
    group_rows: Vec<Vec<bool>>,
    /// The current Jacobian, at the point of `f`: whether one is open, the columns it
    /// has delivered (in any order) and how many are left, the column likely asked for
    /// next (after the last, as diffsol asks), whether it is taken column by column, and
    /// the differences of its groups evaluated so far (`group_differences[g]` of length
    /// n, valid where `evaluated[g]`).
    open: bool,
    delivered: Vec<bool>,
    remaining: usize,
    next_column: usize,
    dense: bool,
    evaluated: Vec<bool>,
    group_differences: Vec<Vec<f64>>,
    /// The point of the last complete Jacobian.
    last_jacobian: Option<(f64, Vec<f64>)>,
    /// Whether a segment has begun since the last Jacobian.
    segment_start: bool,
    counts: JacobianCounts,
}

impl DifferenceJacobian {
    /// The Jacobian of a right-hand side with `structure.blocks.len()` states; with
    /// `grouping` false every column is its own difference.
    pub fn new(structure: JacobianStructure, grouping: bool) -> DifferenceJacobian {
        let n = structure.blocks.len();
        assert!(structure.blocks.iter().all(|&b| b < n), "blocks are numbered below the number of states");
        assert!(structure.couplings.iter().all(|&(r, c)| r < n && c < n), "couplings between blocks");
        DifferenceJacobian {
            n,
            grouping,
            structure,
            point: None,
            norm_x: 0.0,
            f: vec![0.0; n],
            shifted: vec![0.0; n],
            pattern: vec![false; n * n],
            masks: Vec::new(),
            grouped_pattern: false,
            groups: Vec::new(),
            group_of: vec![0; n],
            group_rows: Vec::new(),
            open: false,
            delivered: vec![false; n],
            remaining: 0,
            next_column: 0,
            dense: true,
            evaluated: Vec::new(),
            group_differences: Vec::new(),
            last_jacobian: None,
            segment_start: false,
            counts: JacobianCounts::default(),
        }
    }

    /// Groups columns from the next Jacobian on (`true`) or differences each on its own.
    pub fn set_grouping(&mut self, grouping: bool) {
        if grouping != self.grouping {
            self.grouping = grouping;
            self.grouped_pattern = false;
            self.open = false;
        }
    }

    /// A new segment begins, whose modes couple as `structure` says (they may couple
    /// what the last ones did not): its couplings join those known, and its first
    /// Jacobian is taken column by column.
    pub fn begin_segment(&mut self, structure: &JacobianStructure) {
        assert_eq!(structure.blocks, self.structure.blocks, "a system's blocks stay");
        assert!(structure.couplings.iter().all(|&(r, c)| r < self.n && c < self.n), "couplings between blocks");
        for coupling in &structure.couplings {
            if !self.structure.couplings.contains(coupling) {
                self.structure.couplings.push(*coupling);
                self.grouped_pattern = false;
            }
        }
        self.segment_start = true;
    }

    /// How the Jacobians were taken so far.
    pub fn counts(&self) -> JacobianCounts {
        self.counts
    }

    /// The number of column groups of the current pattern (n while none are formed:
    /// before the first Jacobian, and after the pattern or the couplings grew until the
    /// next one).
    pub fn group_count(&self) -> usize {
        if self.grouped_pattern {
            self.groups.len()
        } else {
            self.n
        }
    }

    /// J(t, x)·v into `y`, with `f(x, t, y)` the right-hand side. A unit vector
    /// v = e_j is a Jacobian column (from its group's difference where columns are
    /// grouped), in whatever order the columns are asked for: a column at another point
    /// than the open Jacobian's, or one it has delivered already, begins a new Jacobian,
    /// which ends when it has delivered all n. Any other v is a directional difference.
    pub fn product(&mut self, x: &[f64], t: f64, v: &[f64], y: &mut [f64], mut f: impl FnMut(&[f64], f64, &mut [f64])) {
        let n = self.n;
        assert!(x.len() == n && v.len() == n && y.len() == n, "vectors of the system's dimension");
        let column = unit_index(v, self.next_column);
        // |e_j| = 1 exactly, as the sum below gives it.
        let norm_v = if column.is_some() { 1.0 } else { v.iter().map(|a| a * a).sum::<f64>().sqrt() };
        if norm_v == 0.0 {
            y.fill(0.0);
            return;
        }
        // The same point, bit for bit (branch-free: the compare runs on every column).
        let same = self.point.as_ref().is_some_and(|(tp, xp)| {
            *tp == t && xp.iter().zip(x).fold(0u64, |d, (a, b)| d | (a.to_bits() ^ b.to_bits())) == 0
        });
        if !same {
            f(x, t, &mut self.f);
            store_point(&mut self.point, t, x);
            self.norm_x = x.iter().map(|a| a * a).sum::<f64>().sqrt();
        }
        let eps = f64::EPSILON.sqrt() * (1.0 + self.norm_x) / norm_v;
        match column {
            Some(j) => {
                if !self.open || !same || self.delivered[j] {
                    self.begin_jacobian(x, t);
                }
                self.next_column = j + 1;
                if self.dense || !self.grouped_column(j, eps, x, t, y, &mut f) {
                    self.directional(eps, x, t, v, y, &mut f);
                    self.record_column(j, y);
                }
                self.delivered[j] = true;
                self.remaining -= 1;
                if self.remaining == 0 {
                    self.end_jacobian(x, t);
                }
            }
            None => self.directional(eps, x, t, v, y, &mut f),
        }
    }

    /// Starts a Jacobian at `(t, x)`: column by column without grouping or groups yet,
    /// at a segment's start, or if the last Jacobian was taken at this very point.
    fn begin_jacobian(&mut self, x: &[f64], t: f64) {
        if self.grouping && !self.grouped_pattern && self.counts.dense > 0 {
            self.form_groups();
        }
        let again = self.last_jacobian.as_ref().is_some_and(|(tl, xl)| *tl == t && xl.as_slice() == x);
        self.dense = !self.grouping || !self.grouped_pattern || again || self.segment_start;
        self.segment_start = false;
        self.evaluated.clear();
        self.evaluated.resize(self.groups.len(), false);
        self.delivered.fill(false);
        (self.open, self.remaining) = (true, self.n);
    }

    /// Ends a Jacobian at `(t, x)`.
    fn end_jacobian(&mut self, x: &[f64], t: f64) {
        if self.dense {
            self.counts.dense += 1;
        } else {
            self.counts.grouped += 1;
        }
        store_point(&mut self.last_jacobian, t, x);
        self.open = false;
    }

    /// (f(x + ε v) − f(x))/ε into `y`.
    fn directional(
        &mut self,
        eps: f64,
        x: &[f64],
        t: f64,
        v: &[f64],
        y: &mut [f64],
        f: &mut impl FnMut(&[f64], f64, &mut [f64]),
    ) {
        for (s, (a, b)) in self.shifted.iter_mut().zip(x.iter().zip(v)) {
            *s = a + eps * b;
        }
        f(&self.shifted, t, y);
        for (a, b) in y.iter_mut().zip(&self.f) {
            *a = (*a - b) / eps;
        }
    }

    /// The non-zeros of column `j`, differenced on its own into `y`, join the pattern.
    fn record_column(&mut self, j: usize, y: &[f64]) {
        if self.grouping {
            let n = self.n;
            for (i, &value) in y.iter().enumerate() {
                if value != 0.0 && !self.pattern[j * n + i] {
                    self.pattern[j * n + i] = true;
                    self.grouped_pattern = false;
                }
            }
        }
    }

    /// Column `j` from its group's difference into `y`; `false` (nothing written) if
    /// that difference shows an entry outside the pattern, which makes the rest of this
    /// Jacobian dense.
    fn grouped_column(
        &mut self,
        j: usize,
        eps: f64,
        x: &[f64],
        t: f64,
        y: &mut [f64],
        f: &mut impl FnMut(&[f64], f64, &mut [f64]),
    ) -> bool {
        let n = self.n;
        let g = self.group_of[j];
        if !self.evaluated[g] {
            // x + ε Σ_{k∈G} e_k, with the arithmetic of x + ε e_k in each column.
            for (s, &a) in self.shifted.iter_mut().zip(x) {
                *s = a + eps * 0.0;
            }
            for &k in &self.groups[g] {
                self.shifted[k] = x[k] + eps * 1.0;
            }
            let difference = &mut self.group_differences[g];
            f(&self.shifted, t, difference);
            let rows = &self.group_rows[g];
            let mut outside = false;
            for (i, (d, b)) in difference.iter_mut().zip(&self.f).enumerate() {
                *d = (*d - b) / eps;
                outside |= *d != 0.0 && !rows[i];
            }
            if outside {
                self.dense = true;
                return false;
            }
            self.evaluated[g] = true;
        }
        let difference = &self.group_differences[g];
        let masks = &self.masks[j * n..(j + 1) * n];
        // The column's rows of the difference, the others zero (branch-free).
        for ((value, d), mask) in y.iter_mut().zip(difference).zip(masks) {
            *value = f64::from_bits(d.to_bits() & mask);
        }
        true
    }

    /// Closes the pattern over the structure and groups the columns greedily: each
    /// column, in order, joins the first group none of whose columns shares a row with
    /// it.
    fn form_groups(&mut self) {
        let n = self.n;
        let blocks = &self.structure.blocks;
        // Which (rows' block, columns' block) pairs couple, indexed by block (< n).
        let mut coupled = vec![false; n * n];
        for &(r, c) in &self.structure.couplings {
            coupled[c * n + r] = true;
        }
        for j in 0..n {
            for i in 0..n {
                if self.pattern[j * n + i] {
                    coupled[blocks[j] * n + blocks[i]] = true;
                }
            }
        }
        for j in 0..n {
            for i in 0..n {
                self.pattern[j * n + i] |= coupled[blocks[j] * n + blocks[i]];
            }
        }
        self.groups.clear();
        self.group_rows.clear();
        // The columns with the most rows first (Welsh and Powell's order), ties by index.
        let mut columns: Vec<usize> = (0..n).collect();
        columns.sort_by_key(|&j| std::cmp::Reverse(self.pattern[j * n..(j + 1) * n].iter().filter(|&&p| p).count()));
        for j in columns {
            let rows = (0..n).filter(|&i| self.pattern[j * n + i]);
            let g =
                (0..self.groups.len()).find(|&g| rows.clone().all(|i| !self.group_rows[g][i])).unwrap_or_else(|| {
                    self.groups.push(Vec::new());
                    self.group_rows.push(vec![false; n]);
                    self.groups.len() - 1
                });
            self.groups[g].push(j);
            for i in rows {
                self.group_rows[g][i] = true;
            }
            self.group_of[j] = g;
        }
        self.group_differences = vec![vec![0.0; n]; self.groups.len()];
        self.masks.clear();
        self.masks.extend(self.pattern.iter().map(|&p| if p { u64::MAX } else { 0 }));
        self.grouped_pattern = true;
    }
}

/// Keeps `(t, x)` in `slot`, reusing its buffer.
fn store_point(slot: &mut Option<(f64, Vec<f64>)>, t: f64, x: &[f64]) {
    let mut stored = slot.take().map_or_else(Vec::new, |(_, xs)| xs);
    stored.clear();
    stored.extend_from_slice(x);
    *slot = Some((t, stored));
}

/// The index of the one entry of `v` that is 1, the others 0 (a unit vector e_j),
/// tried first at `expected`, the column diffsol asks for next.
fn unit_index(v: &[f64], expected: usize) -> Option<usize> {
    let j = if v.get(expected) == Some(&1.0) { expected } else { v.iter().position(|&a| a != 0.0)? };
    // The others zero (±0), branch-free.
    let others = |w: &[f64]| w.iter().fold(0u64, |any, a| any | (a.to_bits() << 1));
    (v[j] == 1.0 && others(&v[..j]) | others(&v[j + 1..]) == 0).then_some(j)
}

#[cfg(test)]
mod tests {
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
        for (name, t, most) in [
            ("pendulum-release", 0.4, 24),
            ("hoist", 2.0, 46),
            ("load-follow-wave", 3.0, 46),
            ("lab-test-3-wire", 1.5, 24),
        ] {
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
}
