//! The specs linked into a program. `knuckle-specs` registers every generated spec
//! here (a distributed slice, [`linkme`]), and the simulator finds its crane by name at
//! run time: so the simulator (`knuckle-core`) compiles apart from the generated code,
//! and a spec edit rebuilds only `knuckle-specs` and the crates that link it
//! (`docs/performance.md`, "Build"). A spec is reached through its [`SpecEntry`]: its
//! metadata, an evaluation of any shape for reports, and, for a spec of the crane's
//! shape, the functions the simulator calls on every step.

use nalgebra::{DMatrix, DVector, SVector, Vector3};

pub use linkme;

use crate::{Kinematics, KinematicsError, Momentum, SpecInfo, Statics};

/// Coordinates of a crane spec: θ1 (slew), θ2 (lower arm), θ3 (upper arm).
pub const CRANE_COORDINATES: usize = 3;
/// Links of a crane spec: the lower and the upper actuator.
pub const CRANE_LINKS: usize = 2;
/// Named points of a crane spec: both actuators' pins and the tip.
pub const CRANE_POINTS: usize = 5;

/// Coordinates of a platform crane spec: the platform's six (surge, sway, heave in
/// metres; roll, pitch, yaw in radians, the z-y-x Euler sequence) and the crane's three.
pub const PLATFORM_COORDINATES: usize = 9;

/// The fused kinematics of a platform crane spec.
pub type PlatformKinematics = Kinematics<PLATFORM_COORDINATES, CRANE_LINKS, CRANE_POINTS>;

/// A pose of a platform crane spec \[m, rad\].
pub type PlatformPose = SVector<f64, PLATFORM_COORDINATES>;

/// The parametric functions of a spec of the platform crane's shape (the crane spec
/// extended by a floating base, `kinematics-spec/knuckle_boom_at_sea.toml`), parameter
/// values in [`SpecInfo::parameters`] order \[SI\].
#[derive(Debug, Clone, Copy)]
pub struct PlatformFunctions {
    /// The fused evaluation at q \[m, rad\].
    pub evaluate: fn(&PlatformPose, &[f64], &mut PlatformKinematics) -> Result<(), KinematicsError>,
}

/// The fused kinematics of a crane spec.
pub type CraneKinematics = Kinematics<CRANE_COORDINATES, CRANE_LINKS, CRANE_POINTS>;
/// What statics need of a crane spec.
pub type CraneStatics = Statics<CRANE_COORDINATES, CRANE_LINKS, CRANE_POINTS>;

/// A pose of a crane spec \[rad\].
pub type CranePose = SVector<f64, CRANE_COORDINATES>;
/// A parametric function of a crane spec: pose, parameter values, output.
pub type CraneFn<Out> = fn(&CranePose, &[f64], &mut Out) -> Result<(), KinematicsError>;
/// The result of [`SpecEntry::evaluate_any`].
pub type AnyEvaluation = Option<Result<AnyKinematics, KinematicsError>>;

/// The parametric functions of a spec of the crane's shape, parameter values given in
/// [`SpecInfo::parameters`] order \[SI\] (a slice of another length panics).
#[derive(Debug, Clone, Copy)]
pub struct CraneFunctions {
    /// The fused evaluation at q \[rad\].
    pub evaluate: CraneFn<CraneKinematics>,
    /// What statics need at q (see the generated `parametric::statics`).
    pub statics: CraneFn<CraneStatics>,
    /// The momentum matrix and its derivatives at q (see the generated `parametric::momentum`).
    pub momentum: CraneFn<Momentum<CRANE_COORDINATES>>,
    /// The drive inertia reflected onto each link's length rate \[kg\].
    pub link_drive_inertias: fn(&[f64]) -> [f64; CRANE_LINKS],
}

/// Which variant of a spec evaluates a pose.
#[derive(Debug, Clone, Copy)]
pub enum Variant<'a> {
    /// The folded code of the configuration named so.
    Folded(&'a str),
    /// The parametric code, with these parameter values \[SI\] in [`SpecInfo::parameters`] order.
    Parametric(&'a [f64]),
}

/// One registered spec.
#[derive(Debug)]
pub struct SpecEntry {
    /// Its metadata: name, coordinates, links, points, parameters, configurations.
    pub info: &'static SpecInfo,
    /// Evaluates pose q \[rad\] (one value per coordinate) with `variant`; `None` if the
    /// pose has the wrong length or the configuration is not the spec's.
    pub evaluate_any: fn(Variant, &[f64]) -> AnyEvaluation,
    /// The simulator's functions, for a spec of the crane's shape.
    pub crane: Option<CraneFunctions>,
    /// The simulator's functions, for a spec of the platform crane's shape.
    pub platform: Option<PlatformFunctions>,
    /// The spec file's text, as it was when the code was generated (its SHA-256 is
    /// [`SpecInfo::sha256`]): the frames and points the replay viewer draws. For a spec
    /// that extends another, the other's text, a newline and its own.
    pub source: &'static str,
    /// Each coordinate's SI unit: `rad` for a rotation, `m` for a translation.
    pub coordinate_units: &'static [&'static str],
}

/// Every spec linked into the program, in no particular order.
#[linkme::distributed_slice]
pub static SPECS: [SpecEntry];

/// The linked spec named `name`.
pub fn spec(name: &str) -> Option<&'static SpecEntry> {
    SPECS.iter().find(|s| s.info.name == name)
}

/// The names of the linked specs, sorted.
pub fn names() -> Vec<&'static str> {
    let mut names: Vec<_> = SPECS.iter().map(|s| s.info.name).collect();
    names.sort_unstable();
    names
}

/// [`Kinematics`] of any shape, for reports: the same fields in dynamically sized
/// matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct AnyKinematics {
    /// B(q).
    pub mass_matrix: DMatrix<f64>,
    /// ∂B/∂qₖ, by k.
    pub dmass_dq: Vec<DMatrix<f64>>,
    /// τ_g \[N m\].
    pub gravity: DVector<f64>,
    /// Each link's pin-to-pin length \[m\].
    pub link_lengths: DVector<f64>,
    /// ∂ℓⱼ/∂q, a row per link [m/rad].
    pub link_length_gradients: DMatrix<f64>,
    /// ∂²ℓⱼ/∂q², by link.
    pub link_length_hessians: Vec<DMatrix<f64>>,
    /// Each named point's position \[m\].
    pub point_positions: Vec<Vector3<f64>>,
    /// Each named point's Jacobian [m/rad].
    pub point_jacobians: Vec<DMatrix<f64>>,
    /// V \[J\].
    pub potential_energy: f64,
}

impl AnyKinematics {
    /// As [`Kinematics::check_links`].
    pub fn check_links(&self, links: &[&'static str]) -> Result<(), KinematicsError> {
        crate::check_link_lengths(&self.point_positions, self.link_lengths.as_slice(), links)
    }
}

impl<const N: usize, const L: usize, const P: usize> From<&Kinematics<N, L, P>> for AnyKinematics {
    fn from(k: &Kinematics<N, L, P>) -> AnyKinematics {
        AnyKinematics {
            mass_matrix: DMatrix::from_column_slice(N, N, k.mass_matrix.as_slice()),
            dmass_dq: k.dmass_dq.iter().map(|m| DMatrix::from_column_slice(N, N, m.as_slice())).collect(),
            gravity: DVector::from_column_slice(k.gravity.as_slice()),
            link_lengths: DVector::from_column_slice(k.link_lengths.as_slice()),
            link_length_gradients: DMatrix::from_column_slice(L, N, k.link_length_gradients.as_slice()),
            link_length_hessians: k
                .link_length_hessians
                .iter()
                .map(|m| DMatrix::from_column_slice(N, N, m.as_slice()))
                .collect(),
            point_positions: k.point_positions.to_vec(),
            point_jacobians: k.point_jacobians.iter().map(|m| DMatrix::from_column_slice(3, N, m.as_slice())).collect(),
            potential_energy: k.potential_energy,
        }
    }
}
