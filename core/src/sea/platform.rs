//! The floating platform as a part: its hull's mass properties (what the displacement
//! and KG leave when the crane's are taken away), the crane-at-sea spec's parameter
//! values, and the linear hydrodynamic forces at its port, the generalized forces on
//! the six platform coordinates η = (surge, sway, heave, roll, pitch, yaw) at a state:
//!
//! Q(t, η, η̇) = ρg∇ e₃ − C_b η − (B_rad + B_v + D_m) η̇ − K_m η + Σᵢ Re(Xᵢ e^{iωᵢt})
//!
//! with C_b the buoyancy's restoring ([`Vessel::buoyancy_stiffness`]: the weight's is
//! in the generated gravity, exactly), B_rad the radiation damping and the added mass A
//! (in the mass matrix: [`PlatformModel::added_mass`]) at the vessel's stated
//! frequency, B_v the viscous damping beside it, K_m and D_m the mooring, and Xᵢ the excitation of wave component i
//! (amplitude, phase and the database's X(ωᵢ, β)). Linear seakeeping: the matrices are
//! about the platform origin in its axes, used in the earth-fixed η for small angles.

use nalgebra::{Matrix6, Vector3, Vector6};

use crate::kinematics::registry::{PlatformKinematics, PlatformPose};
use crate::sea::database::Complex64;
use crate::sea::motion::WaveResponse;
use crate::sea::rao::motion_rao;
use crate::sea::vessel::Vessel;
use crate::sea::waves::{elevation, WaveComponent, Waves};
use crate::spec::{at_sea, param, PLATFORM_DOF};

/// The hull's own mass properties, in the platform frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HullMass {
    /// Its mass \[kg\].
    pub mass: f64,
    /// Its centre of gravity \[m\].
    pub centre_of_gravity: [f64; 3],
    /// Its inertias about its centre of gravity \[kg m²\].
    pub inertia: [f64; 3],
}

/// The platform, constant: the vessel, the hull, the spec's values and the sea.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformModel {
    /// The vessel file's contents.
    pub vessel: Vessel,
    /// The hull's mass properties.
    pub hull: HullMass,
    /// The crane-at-sea spec's parameter values \[SI\].
    pub parameters: Vec<f64>,
    /// The same with a massless hull: the crane's (and its load's) alone.
    pub crane_parameters: Vec<f64>,
    /// The added mass in the mass matrix (A(∞) with the radiation's memory).
    pub added_mass: Matrix6<f64>,
    /// Radiation and mooring damping.
    pub damping: Matrix6<f64>,
    /// Buoyancy and mooring restoring.
    pub stiffness: Matrix6<f64>,
    /// ρg∇, the buoyancy at rest \[N\].
    pub buoyancy: f64,
    /// The sea state.
    pub waves: Waves,
    /// Its components.
    pub components: Vec<WaveComponent>,
    /// Each component's excitation, amplitude and phase included \[N, N m\].
    pub excitation: Vec<[Complex64; 6]>,
}

impl PlatformModel {
    /// The platform of `vessel` under the crane of spec values `crane_values` (the
    /// crane spec's, by index, `m0` the load wherever it hangs) plus `hanging` kg hung
    /// at the tip (the wire's), the crane at pose `theta` \[rad\] when the whole floats
    /// at rest at its draft with its centre of gravity over the centre of buoyancy, in
    /// the sea `waves`. Refused (the reason) where the hull would be left without mass,
    /// a `floating` one with its centre of gravity outside it, or the waves leave the
    /// database.
    pub fn new(
        vessel: &Vessel,
        crane_values: &[f64],
        hanging: f64,
        theta: Vector3<f64>,
        waves: Waves,
        floating: bool,
    ) -> Result<PlatformModel, String> {
        let sea = at_sea();
        let g = crane_values[param().g];
        let mut values = sea.info.configurations[0].values.to_vec();
        for (i, &j) in sea.crane_parameters.iter().enumerate() {
            values[j] = crane_values[i];
        }
        values[sea.crane_parameters[param().m0]] = crane_values[param().m0] + hanging;
        let p = sea.platform;
        [values[p.x_mount], values[p.y_mount], values[p.z_mount]] = vessel.crane_mount;
        let (mass, cg) = ballast(vessel, &mut values, theta, floating)?;
        let r = vessel.hull_gyration_radii;
        let hull = HullMass { mass, centre_of_gravity: cg, inertia: r.map(|r| mass * r * r) };
        values[p.m_platform] = mass;
        [values[p.xg_platform], values[p.yg_platform], values[p.zg_platform]] = cg;
        [values[p.Ixx_platform], values[p.Iyy_platform], values[p.Izz_platform]] = hull.inertia;
        // What hangs from the tip is the hoist's to simulate, not the mechanics'.
        values[sea.crane_parameters[param().m0]] = crane_values[param().m0];
        sea.info.check_values(&values).map_err(|e| format!("{}: {}", e.name, e.reason))?;
        let mut crane_parameters = values.clone();
        for i in [p.m_platform, p.Ixx_platform, p.Iyy_platform, p.Izz_platform] {
            crane_parameters[i] = 0.0;
        }
        let (added_mass, radiation) = vessel.radiation();
        let components = waves.components();
        let excitation = excitation_of(vessel, &components, waves.heading())?;
        Ok(PlatformModel {
            hull,
            parameters: values,
            crane_parameters,
            added_mass,
            damping: radiation + vessel.other_damping(),
            stiffness: vessel.buoyancy_stiffness(g) + vessel.mooring_stiffness_matrix(),
            buoyancy: vessel.water_density * g * vessel.displaced_volume(),
            vessel: vessel.clone(),
            waves,
            components,
            excitation,
        })
    }

    /// The rigid-body mass matrix of hull, crane and load at rest, the crane at `theta`
    /// \[rad\]: B's platform block at η = 0.
    pub fn rigid_body_matrix(&self, theta: Vector3<f64>) -> Result<Matrix6<f64>, String> {
        let mut k = PlatformKinematics::default();
        let mut q = PlatformPose::zeros();
        q.fixed_rows_mut::<3>(PLATFORM_DOF).copy_from(&theta);
        (at_sea().functions.evaluate)(&q, &self.parameters, &mut k).map_err(|e| e.to_string())?;
        Ok(k.mass_matrix.fixed_view::<6, 6>(0, 0).into())
    }

    /// The platform's steady response to its sea through its motion RAOs, the crane
    /// held at `theta` \[rad\] ([`crate::sea::rao::motion_rao`] at each component).
    pub fn response(&self, theta: Vector3<f64>) -> Result<WaveResponse, String> {
        let m = self.rigid_body_matrix(theta)?;
        let g = self.parameters[at_sea().crane_parameters[param().g]];
        let heading = self.waves.heading();
        let components = self
            .components
            .iter()
            .map(|c| {
                let h = motion_rao(&self.vessel, &m, c.omega, heading, g, None)
                    .ok_or_else(|| format!("no motion RAO at {} rad/s", crate::naming::number(c.omega)))?;
                let a = Complex64::from_polar(c.amplitude, c.phase);
                Ok((c.omega, std::array::from_fn(|j| h[j] * a)))
            })
            .collect::<Result<_, String>>()?;
        Ok(WaveResponse { components })
    }

    /// The wave elevation at the platform origin at `t` \[m\].
    pub fn wave_elevation(&self, t: f64) -> f64 {
        elevation(&self.components, t)
    }

    /// The waves' excitation at `t` \[N, N m\].
    pub fn excitation_at(&self, t: f64) -> Vector6<f64> {
        let mut f = Vector6::zeros();
        for (c, x) in self.components.iter().zip(&self.excitation) {
            let rotation = Complex64::from_polar(1.0, c.omega * t);
            for j in 0..6 {
                f[j] += (x[j] * rotation).re;
            }
        }
        f
    }

    /// The hydrodynamic, hydrostatic and mooring forces on η at `(η, η̇)` with the
    /// waves' excitation `excitation` ([`PlatformModel::excitation_at`]; see the module
    /// documentation).
    pub fn forces(&self, eta: &Vector6<f64>, eta_dot: &Vector6<f64>, excitation: &Vector6<f64>) -> Vector6<f64> {
        let mut f = -(self.stiffness * eta) - self.damping * eta_dot + excitation;
        f[2] += self.buoyancy;
        f
    }
}

/// The hull's mass and centre of gravity in the platform frame that leave hull, crane
/// and load (the crane-at-sea spec's `values`, its hull's entries zeroed here) with the
/// vessel's displacement and its centre of gravity over the centre of buoyancy at KG,
/// the crane at `theta` \[rad\]. The crane's mass and first moments come from B at rest
/// with the hull massless: B_heave,heave = Σm, B_heave,roll = Σm y, B_heave,pitch =
/// −Σm x, B_surge,pitch = Σm z. The hull's centre of gravity may lie below the keel (a
/// ballast keel: the lab crane is heavy and high for this hull), not outside its plan
/// or above its deck (checked for a `floating` hull only: a prescribed base's hull does
/// not enter the crane's equations).
fn ballast(
    vessel: &Vessel,
    values: &mut [f64],
    theta: Vector3<f64>,
    floating: bool,
) -> Result<(f64, [f64; 3]), String> {
    let sea = at_sea();
    let p = sea.platform;
    for i in [p.m_platform, p.Ixx_platform, p.Iyy_platform, p.Izz_platform, p.xg_platform, p.yg_platform, p.zg_platform]
    {
        values[i] = 0.0;
    }
    let mut k = PlatformKinematics::default();
    let mut q = PlatformPose::zeros();
    q.fixed_rows_mut::<3>(PLATFORM_DOF).copy_from(&theta);
    (sea.functions.evaluate)(&q, values, &mut k).map_err(|e| format!("the crane at sea cannot be evaluated: {e}"))?;
    let b = &k.mass_matrix;
    let crane_mass = b[(2, 2)];
    let moments = [-b[(2, 4)], b[(2, 3)], b[(0, 4)]];
    let total = vessel.displacement();
    let mass = total - crane_mass;
    if mass <= 0.0 {
        return Err(format!(
            "the crane and its load ({} kg) weigh as much as the vessel displaces ({} kg) or more",
            crate::naming::number(crane_mass),
            crate::naming::number(total)
        ));
    }
    let whole = [0.0, 0.0, vessel.kg - vessel.hull.draft];
    let cg: [f64; 3] = std::array::from_fn(|i| (total * whole[i] - moments[i]) / mass);
    let h = &vessel.hull;
    if floating && (cg[0].abs() > h.length / 2.0 || cg[1].abs() > h.beam / 2.0 || cg[2] > h.depth - h.draft) {
        return Err(format!(
            "the hull's centre of gravity, what KG = {} m and the crane leave, is at ({}, {}, {}) m, outside the hull",
            crate::naming::number(vessel.kg),
            crate::naming::number(cg[0]),
            crate::naming::number(cg[1]),
            crate::naming::number(cg[2])
        ));
    }
    Ok((mass, cg))
}

/// Each wave component's excitation of `vessel` at `heading` \[rad\], its amplitude and
/// phase included; refused where a component lies outside the database.
fn excitation_of(vessel: &Vessel, components: &[WaveComponent], heading: f64) -> Result<Vec<[Complex64; 6]>, String> {
    let db = &vessel.database;
    components
        .iter()
        .map(|c| {
            let x = db.excitation_at(c.omega, heading).ok_or_else(|| {
                let ([lo, hi], [h0, h1]) = (db.omega_range(), db.heading_range());
                let n = crate::naming::number;
                format!(
                    "a wave component of {} rad/s at heading {} deg is outside the database's {}-{} rad/s, {}-{} deg",
                    n(c.omega),
                    n(heading.to_degrees()),
                    n(lo),
                    n(hi),
                    n(h0.to_degrees()),
                    n(h1.to_degrees())
                )
            })?;
            let a = Complex64::from_polar(c.amplitude, c.phase);
            Ok(x.map(|xj| xj * a))
        })
        .collect()
}
