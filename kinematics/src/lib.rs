//! Run-time side of the generated kinematics: the fused output type, the trait
//! every generated variant implements, spec metadata and errors, and the registry of
//! the specs linked into a program ([`registry`]).
//!
//! The generated modules live in the `knuckle-specs` crate (`knuckle::specs`); one per
//! file in `kinematics-spec/`, each with a folded module per configuration and a
//! `parametric` module.

#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod registry;
pub mod trig;

use nalgebra::{SMatrix, SVector, Vector3};

/// Shortest pin-to-pin length \[m\] the generated code accepts before a link counts as
/// degenerate (it divides by the length); [`Kinematics::check_links`] also applies
/// the relative [`MIN_RELATIVE_LINK_LENGTH`].
pub const MIN_LINK_LENGTH: f64 = 1e-9;

/// Shortest pin-to-pin length relative to the size of the machine at the pose (the
/// farthest named point from the origin) before a link counts as degenerate: pins that
/// coincide to rounding give lengths of 1e-8 m on a 4 m crane, and a direction that is
/// rounding noise.
pub const MIN_RELATIVE_LINK_LENGTH: f64 = 1e-6;

/// Why a pose could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// A coordinate is NaN or infinite.
    #[error("a generalized coordinate is not finite")]
    NonFiniteCoordinate,
    /// The two pins of a link coincide, so its direction is undefined.
    #[error("link `{link}` degenerates at this pose: pin-to-pin length {length:.3e} m")]
    DegenerateLink {
        /// The link.
        link: &'static str,
        /// Its length \[m\].
        length: f64,
    },
}

/// Number of operations of a generated function, as counted by Symbolica's
/// optimised evaluator (plus one call per square root).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OperationCount {
    /// Additions and subtractions.
    pub additions: usize,
    /// Multiplications.
    pub multiplications: usize,
    /// Inversions (divisions).
    pub inversions: usize,
    /// Square roots and other calls.
    pub function_calls: usize,
}

impl OperationCount {
    /// All operations.
    pub fn total(&self) -> usize {
        self.additions + self.multiplications + self.inversions + self.function_calls
    }
}

/// A declared parameter.
#[derive(Debug, Clone, Copy)]
pub struct ParameterInfo {
    /// Name as in the thesis's appendix E.1.
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// Description.
    pub description: &'static str,
    /// Admissible values `[min, max]`, inclusive; a min of `f64::MIN_POSITIVE` means
    /// strictly positive (the spec's `range` and `positive`).
    pub range: [f64; 2],
}

/// A parameter value that is not admissible.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{name}` = {}: {reason}", knuckle_naming::number(*.value))]
pub struct ParameterError {
    /// The parameter.
    pub name: &'static str,
    /// The value given.
    pub value: f64,
    /// Why it is rejected.
    pub reason: String,
}

/// A range as text for messages: `[0.5, 1]`, `(0, 1000]` for a strictly positive one,
/// `∞` where unbounded; numbers in their shortest form.
pub fn range_text([lo, hi]: [f64; 2]) -> String {
    let n = knuckle_naming::number;
    let open = if lo == f64::MIN_POSITIVE {
        "(0".to_string()
    } else if lo == f64::NEG_INFINITY {
        "(-∞".to_string()
    } else {
        format!("[{}", n(lo))
    };
    let close = if hi == f64::INFINITY { "∞)".to_string() } else { format!("{}]", n(hi)) };
    format!("{open}, {close}")
}

/// Checks `value` of a parameter with `range`, `unit` and `description`: finite, and
/// inside its range (a negative mass or inertia says so).
pub fn check_value(
    name: &'static str,
    unit: &str,
    description: &str,
    range: [f64; 2],
    value: f64,
) -> Result<(), ParameterError> {
    let reason = if !value.is_finite() {
        "not a finite number".to_string()
    } else if matches!(unit, "kg" | "kg m^2") && value < 0.0 {
        format!("a {description} cannot be negative")
    } else if !(range[0]..=range[1]).contains(&value) {
        format!("{description} must be in {} {unit}", range_text(range))
    } else {
        return Ok(());
    };
    Err(ParameterError { name, value, reason })
}

/// A named configuration of a spec.
#[derive(Debug, Clone, Copy)]
pub struct ConfigurationInfo {
    /// Name.
    pub name: &'static str,
    /// Description.
    pub description: &'static str,
    /// Parameter values \[SI\], in the spec's parameter order.
    pub values: &'static [f64],
    /// Range `[min, max]` of each coordinate \[rad\].
    pub ranges: &'static [[f64; 2]],
    /// Stroke limits `[min, max]` of each link \[m\], if declared.
    pub strokes: &'static [Option<[f64; 2]>],
}

impl ConfigurationInfo {
    /// Value of a parameter by name.
    pub fn value(&self, spec: &SpecInfo, name: &str) -> Option<f64> {
        spec.parameter_index(name).map(|i| self.values[i])
    }
}

/// What a spec declares, for lookups by name.
#[derive(Debug, Clone, Copy)]
pub struct SpecInfo {
    /// Spec (module) name.
    pub name: &'static str,
    /// Spec file.
    pub file: &'static str,
    /// SHA-256 of the spec file the code was generated from.
    pub sha256: &'static str,
    /// Description.
    pub description: &'static str,
    /// Generalized coordinates, in order.
    pub coordinates: &'static [&'static str],
    /// Links, in order.
    pub links: &'static [&'static str],
    /// Named points, in order.
    pub points: &'static [&'static str],
    /// Parameters, in the parametric variant's input order.
    pub parameters: &'static [ParameterInfo],
    /// Configurations.
    pub configurations: &'static [ConfigurationInfo],
}

impl SpecInfo {
    /// Index of a parameter.
    pub fn parameter_index(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }
    /// Index of a named point.
    pub fn point_index(&self, name: &str) -> Option<usize> {
        self.points.iter().position(|p| *p == name)
    }
    /// Index of a link.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|p| *p == name)
    }
    /// A configuration by name.
    pub fn configuration(&self, name: &str) -> Option<&'static ConfigurationInfo> {
        self.configurations.iter().find(|c| c.name == name)
    }
    /// Checks every parameter value (in [`SpecInfo::parameters`] order) against its
    /// range: the one validation of spec parameters every command runs.
    pub fn check_values(&self, values: &[f64]) -> Result<(), ParameterError> {
        for (p, &v) in self.parameters.iter().zip(values) {
            check_value(p.name, p.unit, p.description, p.range, v)?;
        }
        Ok(())
    }
}

/// What the generated `parametric::statics` computes: the part of [`Kinematics`] a static
/// study needs, and the first mass moment and total mass that give the weight's moment
/// on the base.
#[derive(Debug, Clone, PartialEq)]
pub struct Statics<const N: usize, const L: usize, const P: usize> {
    /// Gravity force τ_g = −∂V/∂q [N, N m].
    pub gravity: SVector<f64, N>,
    /// Link lengths ℓ \[m\].
    pub link_lengths: SVector<f64, L>,
    /// ∂ℓ/∂q [m/rad].
    pub link_length_gradients: SMatrix<f64, L, N>,
    /// World positions of the named points \[m\].
    pub point_positions: [Vector3<f64>; P],
    /// First mass moment Σ m r of the spec's bodies, links and point masses \[kg m\]
    /// (world frame): the centre of mass times [`Statics::total_mass`].
    pub mass_moment: Vector3<f64>,
    /// Their total mass Σ m \[kg\] (drive inertias carry none).
    pub total_mass: f64,
}

impl<const N: usize, const L: usize, const P: usize> Default for Statics<N, L, P> {
    fn default() -> Self {
        Statics {
            gravity: SVector::zeros(),
            link_lengths: SVector::zeros(),
            link_length_gradients: SMatrix::zeros(),
            point_positions: [Vector3::zeros(); P],
            mass_moment: Vector3::zeros(),
            total_mass: 0.0,
        }
    }
}

/// What the generated `parametric::momentum` computes: the momentum matrix of the spec's
/// bodies, links and point masses and its derivatives, the first mass moment and the total
/// mass. With q̇ the rates, the linear momentum is `matrix.fixed_rows::<3>(0) q̇`
/// \[kg m/s\] and the angular momentum about the world origin `matrix.fixed_rows::<3>(3) q̇`
/// \[kg m²/s\], both in the world frame; their rates are `matrix q̈ + Σₖ derivatives[k] q̇ₖ
/// q̇` ([`Momentum::rate`]). The drive inertias (motor rotors, screws) carry neither.
#[derive(Debug, Clone, PartialEq)]
pub struct Momentum<const N: usize> {
    /// A(q): rows 0-2 ∂(Σ m r)/∂q \[kg m\], rows 3-5 the angular momentum per unit rate
    /// \[kg m²\].
    pub matrix: SMatrix<f64, 6, N>,
    /// ∂A/∂qₖ.
    pub derivatives: [SMatrix<f64, 6, N>; N],
    /// First mass moment Σ m r \[kg m\] (world frame).
    pub mass_moment: Vector3<f64>,
    /// Total mass Σ m \[kg\].
    pub total_mass: f64,
}

impl<const N: usize> Default for Momentum<N> {
    fn default() -> Self {
        Momentum {
            matrix: SMatrix::zeros(),
            derivatives: [SMatrix::zeros(); N],
            mass_moment: Vector3::zeros(),
            total_mass: 0.0,
        }
    }
}

impl<const N: usize> Momentum<N> {
    /// Linear and angular momentum (6) at rates `q_dot`.
    pub fn momentum(&self, q_dot: &SVector<f64, N>) -> SVector<f64, 6> {
        self.matrix * q_dot
    }

    /// Their rates (6) at rates `q_dot` and accelerations `q_ddot`: A q̈ + (dA/dt) q̇.
    pub fn rate(&self, q_dot: &SVector<f64, N>, q_ddot: &SVector<f64, N>) -> SVector<f64, 6> {
        let mut r = self.matrix * q_ddot;
        for k in 0..N {
            r += self.derivatives[k] * q_dot * q_dot[k];
        }
        r
    }
}

/// Everything one fused evaluation yields at a pose q, for N coordinates, L links
/// and P named points. SI units, radians.
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics<const N: usize, const L: usize, const P: usize> {
    /// Mass matrix B(q) [kg m², kg m, kg by entry], symmetric positive definite.
    pub mass_matrix: SMatrix<f64, N, N>,
    /// ∂B/∂qₖ, indexed `[k][(i, j)]`.
    pub dmass_dq: [SMatrix<f64, N, N>; N],
    /// Generalized gravity force τ_g = −∂V/∂q of the spec's own masses [N m].
    pub gravity: SVector<f64, N>,
    /// Pin-to-pin length of each link \[m\].
    pub link_lengths: SVector<f64, L>,
    /// ∂ℓⱼ/∂qₖ, row j per link [m/rad].
    pub link_length_gradients: SMatrix<f64, L, N>,
    /// World position of each named point \[m\].
    pub point_positions: [Vector3<f64>; P],
    /// ∂(point position)/∂q of each named point [m/rad].
    pub point_jacobians: [SMatrix<f64, 3, N>; P],
    /// Potential energy V = g Σ m z of the spec's own masses \[J\], zero at z = 0 of `world`.
    pub potential_energy: f64,
    /// ∂²ℓⱼ/∂q² of each link [m/rad²]: ℓ̈ⱼ = (∂ℓⱼ/∂q) q̈ + q̇ᵀ (∂²ℓⱼ/∂q²) q̇.
    pub link_length_hessians: [SMatrix<f64, N, N>; L],
}

impl<const N: usize, const L: usize, const P: usize> Default for Kinematics<N, L, P> {
    fn default() -> Self {
        Kinematics {
            mass_matrix: SMatrix::zeros(),
            dmass_dq: [SMatrix::zeros(); N],
            gravity: SVector::zeros(),
            link_lengths: SVector::zeros(),
            link_length_gradients: SMatrix::zeros(),
            point_positions: [Vector3::zeros(); P],
            point_jacobians: [SMatrix::zeros(); P],
            potential_energy: 0.0,
            link_length_hessians: [SMatrix::zeros(); L],
        }
    }
}

impl<const N: usize, const L: usize, const P: usize> Kinematics<N, L, P> {
    /// Checks every link against [`MIN_RELATIVE_LINK_LENGTH`] of the machine's size at
    /// this pose (the farthest named point from the origin); `links` names them.
    pub fn check_links(&self, links: &[&'static str]) -> Result<(), KinematicsError> {
        check_link_lengths(&self.point_positions, self.link_lengths.as_slice(), links)
    }

    /// B(q).
    pub fn mass_matrix(&self) -> &SMatrix<f64, N, N> {
        &self.mass_matrix
    }
    /// ∂B/∂qₖ.
    pub fn dmass_dq(&self, k: usize) -> &SMatrix<f64, N, N> {
        &self.dmass_dq[k]
    }
    /// τ_g.
    pub fn gravity(&self) -> &SVector<f64, N> {
        &self.gravity
    }
    /// Length of link `j` \[m\].
    pub fn link_length(&self, j: usize) -> f64 {
        self.link_lengths[j]
    }
    /// ∂ℓⱼ/∂q as a row.
    pub fn link_length_gradient(&self, j: usize) -> SMatrix<f64, 1, N> {
        self.link_length_gradients.row(j).into_owned()
    }
    /// Position of point `p` \[m\].
    pub fn point_position(&self, p: usize) -> &Vector3<f64> {
        &self.point_positions[p]
    }
    /// Jacobian of point `p` [m/rad].
    pub fn point_jacobian(&self, p: usize) -> &SMatrix<f64, 3, N> {
        &self.point_jacobians[p]
    }
}

/// Checks each link's length `lengths[j]` (named `links[j]`) against
/// [`MIN_RELATIVE_LINK_LENGTH`] of the machine's size at the pose: the farthest of
/// `points` from the origin.
pub(crate) fn check_link_lengths(
    points: &[Vector3<f64>],
    lengths: &[f64],
    links: &[&'static str],
) -> Result<(), KinematicsError> {
    let size = points.iter().map(|p| p.norm()).fold(0.0, f64::max);
    for (j, &length) in lengths.iter().enumerate() {
        // NaN lengths are degenerate too.
        if length.is_nan() || length <= MIN_RELATIVE_LINK_LENGTH * size {
            return Err(KinematicsError::DegenerateLink { link: links[j], length });
        }
    }
    Ok(())
}

/// A generated kinematics variant (folded or parametric).
pub trait KinematicModel<const N: usize, const L: usize, const P: usize> {
    /// Evaluates everything at `q` \[rad\] into `out`, without allocating.
    fn evaluate(&self, q: &SVector<f64, N>, out: &mut Kinematics<N, L, P>) -> Result<(), KinematicsError>;

    /// Allocating convenience around [`KinematicModel::evaluate`].
    fn kinematics(&self, q: &SVector<f64, N>) -> Result<Kinematics<N, L, P>, KinematicsError> {
        let mut out = Kinematics::default();
        self.evaluate(q, &mut out)?;
        Ok(out)
    }
}
