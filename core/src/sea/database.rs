//! A vessel's hydrodynamic database: added mass A(ω) and radiation damping B(ω) (6×6
//! over frequency), the added mass at infinite frequency, and the first-order wave
//! excitation per metre of wave amplitude over frequency and heading, all about the
//! platform origin in the platform's axes (surge, sway, heave, roll, pitch, yaw). The
//! format is knuckle's JSON (`docs/vessels.md`); `tools/capytaine/box_barge.py` writes
//! it from Capytaine, and any other BEM code's results can be written in it.
//!
//! Phase convention: with the wave elevation at the origin ζ(t) = a cos(ωt), the force
//! of degree of freedom j is F_j(t) = a |X_j| cos(ωt + φ_j).

use nalgebra::Matrix6;
/// A complex amplitude.
pub type Complex64 = nalgebra::Complex<f64>;
use serde::Deserialize;

/// The database's format name, its first field.
pub const FORMAT: &str = "knuckle hydrodynamic database 1";

#[derive(Deserialize)]
struct FileDatabase {
    format: String,
    source: String,
    water_density_kg_m3: f64,
    gravity_m_s2: f64,
    omega_rad_s: Vec<f64>,
    added_mass: Vec<[[f64; 6]; 6]>,
    added_mass_infinite_frequency: [[f64; 6]; 6],
    radiation_damping: Vec<[[f64; 6]; 6]>,
    excitation: Vec<FileHeading>,
}

#[derive(Deserialize)]
struct FileHeading {
    heading_deg: f64,
    per_omega: Vec<FileExcitation>,
}

#[derive(Deserialize)]
struct FileExcitation {
    amplitude: [f64; 6],
    phase_rad: [f64; 6],
}

/// A hydrodynamic database, read and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct HydroDatabase {
    /// What computed it (the `source` field).
    pub source: String,
    /// The water density it was computed for \[kg/m³\].
    pub water_density: f64,
    /// The gravity it was computed for \[m/s²\].
    pub gravity: f64,
    /// Its frequencies, increasing \[rad/s\].
    pub omega: Vec<f64>,
    /// A(ω) at each frequency \[kg, kg m, kg m²\].
    pub added_mass: Vec<Matrix6<f64>>,
    /// A(∞).
    pub added_mass_infinite: Matrix6<f64>,
    /// B(ω) at each frequency \[kg/s, kg m/s, kg m²/s\].
    pub radiation_damping: Vec<Matrix6<f64>>,
    /// Its headings, increasing \[rad\].
    pub headings: Vec<f64>,
    /// X(ω, β) per metre of wave amplitude, by heading then frequency \[N/m, N m/m\].
    pub excitation: Vec<Vec<[Complex64; 6]>>,
}

impl HydroDatabase {
    /// Parses database `text`; the error says what is wrong (the caller names the file).
    pub fn parse(text: &str) -> Result<HydroDatabase, String> {
        let raw: FileDatabase = serde_json::from_str(text).map_err(|e| format!("line {}: {e}", e.line()))?;
        if raw.format != FORMAT {
            return Err(format!("format is `{}`, not `{FORMAT}`", raw.format));
        }
        let n = raw.omega_rad_s.len();
        if n < 2 {
            return Err("it needs at least two frequencies".into());
        }
        if raw.omega_rad_s.windows(2).any(|w| w[1] <= w[0]) || raw.omega_rad_s[0] <= 0.0 {
            return Err("omega_rad_s must be positive and increasing".into());
        }
        for (what, len) in [("added_mass", raw.added_mass.len()), ("radiation_damping", raw.radiation_damping.len())] {
            if len != n {
                return Err(format!("{what} has {len} matrices for {n} frequencies"));
            }
        }
        if raw.excitation.is_empty() {
            return Err("excitation has no heading".into());
        }
        let headings: Vec<f64> = raw.excitation.iter().map(|h| h.heading_deg.to_radians()).collect();
        if headings.windows(2).any(|w| w[1] <= w[0]) {
            return Err("the excitation's headings must increase".into());
        }
        let mut excitation = Vec::with_capacity(headings.len());
        for h in &raw.excitation {
            if h.per_omega.len() != n {
                return Err(format!(
                    "excitation at heading {} deg has {} entries for {n} frequencies",
                    h.heading_deg,
                    h.per_omega.len()
                ));
            }
            excitation.push(
                h.per_omega
                    .iter()
                    .map(|e| std::array::from_fn(|j| Complex64::from_polar(e.amplitude[j], e.phase_rad[j])))
                    .collect(),
            );
        }
        let matrix = |m: &[[f64; 6]; 6]| Matrix6::from_fn(|i, j| m[i][j]);
        let all = raw.added_mass.iter().chain(&raw.radiation_damping).chain([&raw.added_mass_infinite_frequency]);
        if all.flatten().flatten().any(|v| !v.is_finite()) {
            return Err("a matrix entry is not a finite number".into());
        }
        Ok(HydroDatabase {
            source: raw.source,
            water_density: raw.water_density_kg_m3,
            gravity: raw.gravity_m_s2,
            added_mass: raw.added_mass.iter().map(matrix).collect(),
            added_mass_infinite: matrix(&raw.added_mass_infinite_frequency),
            radiation_damping: raw.radiation_damping.iter().map(matrix).collect(),
            omega: raw.omega_rad_s,
            headings,
            excitation,
        })
    }

    /// The frequency range it covers \[rad/s\].
    pub fn omega_range(&self) -> [f64; 2] {
        [self.omega[0], *self.omega.last().expect("two frequencies")]
    }

    /// The heading range it covers \[rad\].
    pub fn heading_range(&self) -> [f64; 2] {
        [self.headings[0], *self.headings.last().expect("one heading")]
    }

    /// The interval of `grid` that holds `x` and the weight of its upper end (`None`
    /// outside the grid); a one-point grid holds only its point.
    fn bracket(grid: &[f64], x: f64) -> Option<(usize, f64)> {
        if grid.len() == 1 {
            return (x == grid[0]).then_some((0, 0.0));
        }
        if !(grid[0]..=grid[grid.len() - 1]).contains(&x) {
            return None;
        }
        let i = grid.partition_point(|&g| g <= x).clamp(1, grid.len() - 1) - 1;
        Some((i, (x - grid[i]) / (grid[i + 1] - grid[i])))
    }

    /// A(ω) and B(ω), linear between the database's frequencies; `None` outside them.
    pub fn radiation_at(&self, omega: f64) -> Option<(Matrix6<f64>, Matrix6<f64>)> {
        let (i, w) = Self::bracket(&self.omega, omega)?;
        let mix = |m: &[Matrix6<f64>]| m[i] * (1.0 - w) + m[(i + 1).min(m.len() - 1)] * w;
        Some((mix(&self.added_mass), mix(&self.radiation_damping)))
    }

    /// X(ω, β) per metre of wave amplitude, linear in its real and imaginary parts
    /// between the database's frequencies and headings; `None` outside them.
    pub fn excitation_at(&self, omega: f64, heading: f64) -> Option<[Complex64; 6]> {
        let (i, wi) = Self::bracket(&self.omega, omega)?;
        let (h, wh) = Self::bracket(&self.headings, heading)?;
        let at = |h: usize, i: usize| self.excitation[h.min(self.headings.len() - 1)][i.min(self.omega.len() - 1)];
        Some(std::array::from_fn(|j| {
            let low = at(h, i)[j] * (1.0 - wi) + at(h, i + 1)[j] * wi;
            let high = at(h + 1, i)[j] * (1.0 - wi) + at(h + 1, i + 1)[j] * wi;
            low * (1.0 - wh) + high * wh
        }))
    }
}
