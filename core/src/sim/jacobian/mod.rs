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
mod tests;
