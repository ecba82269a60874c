//! Where each derived quantity sits in the generated functions' output arrays.

/// Offsets of each block in [`Derivation::outputs`](super::Derivation::outputs).
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    /// Coordinates.
    pub n: usize,
    /// Links.
    pub links: usize,
    /// Points.
    pub points: usize,
}

impl Layout {
    /// Entries of one upper triangle.
    pub fn tri(&self) -> usize {
        self.n * (self.n + 1) / 2
    }
    /// Index of (i, j), i ≤ j, within an upper triangle.
    pub fn tri_index(&self, i: usize, j: usize) -> usize {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        i * self.n - i * (i + 1) / 2 + j
    }
    /// Start of B.
    pub fn mass(&self) -> usize {
        0
    }
    /// Start of ∂B/∂qₖ.
    pub fn dmass(&self, k: usize) -> usize {
        self.tri() * (1 + k)
    }
    /// Start of the gravity force.
    pub fn gravity(&self) -> usize {
        self.tri() * (1 + self.n)
    }
    /// Start of the link length gradients (row-major links × n).
    pub fn length_gradients(&self) -> usize {
        self.gravity() + self.n
    }
    /// Start of point `p`: position (3) then Jacobian (3 × n, row-major).
    pub fn point(&self, p: usize) -> usize {
        self.length_gradients() + self.links * self.n + p * 3 * (1 + self.n)
    }
    /// The potential energy of gravity.
    pub fn potential(&self) -> usize {
        self.point(self.points)
    }
    /// The first mass moment Σ m r (3, world frame).
    pub fn mass_moment(&self) -> usize {
        self.potential() + 1
    }
    /// The total mass Σ m.
    pub fn total_mass(&self) -> usize {
        self.mass_moment() + 3
    }
    /// Start of the Hessian of link `j`'s length (upper triangle).
    pub fn length_hessian(&self, j: usize) -> usize {
        self.total_mass() + 1 + j * self.tri()
    }
    /// Start of the momentum matrix A (6 × n, row-major): the crane's linear momentum
    /// (rows 0-2, = ∂(Σ m r)/∂q) and its angular momentum about the world origin (rows
    /// 3-5) per unit rate of each coordinate, both world frame.
    pub fn momentum(&self) -> usize {
        self.length_hessian(self.links)
    }
    /// Start of ∂A/∂qₖ (6 × n, row-major).
    pub fn dmomentum(&self, k: usize) -> usize {
        self.momentum() + (1 + k) * 6 * self.n
    }
    /// Total number of outputs.
    pub fn len(&self) -> usize {
        self.dmomentum(self.n)
    }
    /// Whether there are no outputs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
