//! The radiation's memory in the time domain: Cummins' equation
//!
//! (M + A∞) ẍ + ∫₀ᵗ K(t − τ) ẋ(τ) dτ + C x = F,  K(t) = (2/π) ∫₀^∞ B(ω) cos ωt dω,
//!
//! with the convolution replaced by a state-space model of each significant entry of K,
//! fitted in the frequency domain to K(iω) = B(ω) + iω (A(ω) − A∞) over the database's
//! frequencies (Perez and Fossen, "A Matlab toolbox for parametric identification of
//! radiation-force models of ships and offshore structures", Modeling, Identification and
//! Control 30(1), 2009: a rational K(s) = P(s)/Q(s), strictly proper, with a zero at
//! s = 0, Q monic, by linearised least squares iterated as Sanathanan and Koerner's;
//! the order the lowest of 2, 4, 6 that fits within [`FIT_TOLERANCE`] and is stable).
//! Each entry's model is realised in controllable canonical form: ż = A z + e_n ẋ_j,
//! F_i = −c·z. The fit is written here: no maintained Rust crate identifies rational
//! transfer functions.

use nalgebra::{Complex, DMatrix, DVector};

use crate::sea::database::HydroDatabase;
use crate::sea::vessel::Vessel;

/// The largest difference a fit may leave, relative to the entry's largest |K(iω)|.
pub const FIT_TOLERANCE: f64 = 0.05;

/// An entry (i, j) of K is fitted when its largest |B_ij| is at least this share of
/// √(max |B_ii| · max |B_jj|).
pub const SIGNIFICANT: f64 = 0.01;

/// One entry of the radiation's memory: the force on coordinate `force` from the
/// velocity of coordinate `motion`.
#[derive(Debug, Clone, PartialEq)]
pub struct MemoryEntry {
    /// The coordinate the force acts on.
    pub force: usize,
    /// The coordinate whose velocity drives it.
    pub motion: usize,
    /// ż = a z + e_n u, n × n.
    pub a: DMatrix<f64>,
    /// F = −c·z.
    pub c: DVector<f64>,
    /// The fit's largest difference from the database, relative to the entry's largest.
    pub fit_error: f64,
}

impl MemoryEntry {
    /// Its number of states.
    pub fn order(&self) -> usize {
        self.c.len()
    }

    /// Its transfer function K(iω) \[N s/m, ...\].
    pub fn response(&self, omega: f64) -> Complex<f64> {
        let n = self.order();
        let s = Complex::new(0.0, omega);
        // (sI − A) z = e_n, K = c·z.
        let system = DMatrix::from_fn(n, n, |i, j| if i == j { s } else { Complex::new(0.0, 0.0) } - self.a[(i, j)]);
        let mut e = DVector::from_element(n, Complex::new(0.0, 0.0));
        e[n - 1] = Complex::new(1.0, 0.0);
        let z = system.lu().solve(&e).unwrap_or(e);
        self.c.iter().zip(z.iter()).map(|(c, z)| z * *c).sum()
    }
}

/// The radiation's memory of a vessel: the fitted entries.
#[derive(Debug, Clone, PartialEq)]
pub struct RadiationMemory {
    /// The entries, each with its states in turn.
    pub entries: Vec<MemoryEntry>,
}

impl RadiationMemory {
    /// Fits the memory of `vessel`'s database; the error names an entry that no order
    /// fits.
    pub fn fit(vessel: &Vessel) -> Result<RadiationMemory, String> {
        Self::fit_database(&vessel.database)
    }

    /// Fits the memory of database `db`.
    pub fn fit_database(db: &HydroDatabase) -> Result<RadiationMemory, String> {
        let a_inf = db.added_mass_infinite;
        let largest = |i: usize, j: usize| db.radiation_damping.iter().map(|b| b[(i, j)].abs()).fold(0.0, f64::max);
        let mut entries = Vec::new();
        for i in 0..6 {
            for j in 0..6 {
                let scale = (largest(i, i) * largest(j, j)).sqrt();
                if scale == 0.0 || largest(i, j) < SIGNIFICANT * scale {
                    continue;
                }
                let data: Vec<(f64, Complex<f64>)> = db
                    .omega
                    .iter()
                    .zip(db.added_mass.iter().zip(&db.radiation_damping))
                    .map(|(&w, (a, b))| (w, Complex::new(b[(i, j)], w * (a[(i, j)] - a_inf[(i, j)]))))
                    .collect();
                let entry = [2, 4, 6]
                    .into_iter()
                    .filter_map(|n| {
                        fit_entry(&data, n).map(|(a, c, e)| MemoryEntry { force: i, motion: j, a, c, fit_error: e })
                    })
                    .find(|e| e.fit_error <= FIT_TOLERANCE)
                    .ok_or_else(|| {
                        format!(
                            "no stable state-space model of order 2, 4 or 6 fits the radiation entry ({}, {})",
                            i + 1,
                            j + 1
                        )
                    })?;
                entries.push(entry);
            }
        }
        Ok(RadiationMemory { entries })
    }

    /// Its number of states.
    pub fn state_len(&self) -> usize {
        self.entries.iter().map(MemoryEntry::order).sum()
    }

    /// The memory's force on η at states `z` \[N, N m\].
    pub fn forces(&self, z: &[f64]) -> nalgebra::Vector6<f64> {
        let mut f = nalgebra::Vector6::zeros();
        let mut at = 0;
        for e in &self.entries {
            let n = e.order();
            f[e.force] -= e.c.iter().zip(&z[at..at + n]).map(|(c, z)| c * z).sum::<f64>();
            at += n;
        }
        f
    }

    /// The states' rates at states `z` under the platform's velocities `eta_dot`.
    pub fn rates(&self, z: &[f64], eta_dot: &nalgebra::Vector6<f64>, dz: &mut [f64]) {
        let mut at = 0;
        for e in &self.entries {
            let n = e.order();
            for r in 0..n {
                dz[at + r] = (0..n).map(|k| e.a[(r, k)] * z[at + k]).sum::<f64>();
            }
            dz[at + n - 1] += eta_dot[e.motion];
            at += n;
        }
    }
}

/// The fit of order `n` of K(iω) to `data` (ω, K): the realisation (A, c) and its
/// largest relative difference; `None` when unstable or singular.
fn fit_entry(data: &[(f64, Complex<f64>)], n: usize) -> Option<(DMatrix<f64>, DVector<f64>, f64)> {
    // Frequencies scaled by their middle one, for the conditioning of the powers.
    let scale = data[data.len() / 2].0;
    let peak = data.iter().map(|(_, k)| k.norm()).fold(0.0, f64::max);
    if peak == 0.0 {
        return None;
    }
    // Unknowns: q_0..q_{n-1} (Q = s^n + Σ q_m s^m) and p_1..p_{n-1} (P = Σ p_m s^m).
    let unknowns = n + (n - 1);
    let mut q_prev: Option<DVector<f64>> = None;
    let mut solution = DVector::zeros(unknowns);
    for _ in 0..20 {
        let mut rows = DMatrix::zeros(2 * data.len(), unknowns);
        let mut rhs = DVector::zeros(2 * data.len());
        for (k, &(w, kv)) in data.iter().enumerate() {
            let s = Complex::new(0.0, w / scale);
            let power = |m: usize| s.powu(m as u32);
            let weight = match &q_prev {
                None => 1.0,
                Some(q) => 1.0 / (power(n) + (0..n).map(|m| power(m) * q[m]).sum::<Complex<f64>>()).norm(),
            } / peak;
            let mut row = vec![Complex::new(0.0, 0.0); unknowns];
            for (m, r) in row.iter_mut().take(n).enumerate() {
                *r = kv * power(m);
            }
            for m in 1..n {
                row[n + m - 1] = -power(m);
            }
            let target = -kv * power(n);
            for (c, v) in row.iter().enumerate() {
                rows[(2 * k, c)] = v.re * weight;
                rows[(2 * k + 1, c)] = v.im * weight;
            }
            rhs[2 * k] = target.re * weight;
            rhs[2 * k + 1] = target.im * weight;
        }
        solution = rows.svd(true, true).solve(&rhs, 1e-14).ok()?;
        q_prev = Some(solution.rows(0, n).into_owned());
    }
    // Controllable canonical form in the scaled variable, then back to time in seconds.
    let mut a = DMatrix::zeros(n, n);
    for r in 0..n - 1 {
        a[(r, r + 1)] = 1.0;
    }
    for m in 0..n {
        a[(n - 1, m)] = -solution[m];
    }
    let mut c = DVector::zeros(n);
    for m in 1..n {
        c[m] = solution[n + m - 1];
    }
    if a.complex_eigenvalues().iter().any(|e| e.re >= 0.0) {
        return None;
    }
    // K(s) = K'(s/scale): A = scale A', b = scale b' (b' = e_n), c = c'; b folded into c.
    let a = a * scale;
    let c = c * scale;
    let entry = MemoryEntry { force: 0, motion: 0, a: a.clone(), c: c.clone(), fit_error: 0.0 };
    let error = data.iter().map(|&(w, kv)| (entry.response(w) - kv).norm()).fold(0.0, f64::max) / peak;
    error.is_finite().then_some((a, c, error))
}
