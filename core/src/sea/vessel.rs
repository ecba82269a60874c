//! A vessel file (`vessels/lab-barge.toml`): the platform's hull, its mass, where the
//! crane stands, the water, the hydrodynamic database and the mooring, read and checked
//! (every error at its file and line), and the hull's hydrostatics from its dimensions.
//!
//! ```toml
//! description = "..."
//! [hull]
//! shape = "box"                 # the one shape so far: a rectangular box
//! length_m = 3.2                # L, along x
//! beam_m = 0.72                 # B, along y
//! depth_m = 0.30                # D, keel to deck
//! draft_m = 0.24                # T, keel to waterline at rest
//! [mass]
//! kg_m = 0.26                   # KG above the keel of hull, crane and load together
//! hull_gyration_radii_m = [0.225, 0.928, 0.947]  # the hull's alone, about its centre of gravity
//! [crane]
//! mount_m = [0.8, 0.0, 0.06]    # the crane's base in the platform frame
//! [water]
//! density_kg_m3 = 1000.0
//! [hydrodynamics]
//! database = "lab-barge.hydro.json"   # beside this file
//! frequency_rad_s = 4.4         # A(ω), B(ω) taken here; absent: A(∞) and no damping
//! # radiation = "memory"        # instead: A(∞) and the radiation's memory (Cummins' equation)
//! viscous_damping = [0, 0, 0, 88, 0, 0]  # linear damping beside the radiation's (bilge, eddies), by coordinate
//! [mooring]                     # linear springs and dampers in surge, sway and yaw
//! stiffness = [60.0, 60.0, 50.0]      # N/m, N/m, N m/rad
//! damping = [40.0, 40.0, 30.0]        # N s/m, N s/m, N m s/rad
//! ```
//!
//! The platform frame has its origin on the waterline at rest, midships on the
//! centreline, x forward, y to port, z up. The displacement ρ∇ is the mass of hull,
//! crane and load together: the hull's own mass, and its centre of gravity, are what
//! is left when the crane's are taken away (`crate::sea::platform`).

use std::path::Path;

use nalgebra::Matrix6;
use serde::Deserialize;
use toml::Spanned;

use crate::naming::{line_of, number};
use crate::sea::database::HydroDatabase;

/// The built-in vessel files, by path under `vessels/`.
pub const BUILT_IN: &[(&str, &str)] = &[
    ("lab-barge.toml", include_str!("../../../vessels/lab-barge.toml")),
    ("lab-barge.hydro.json", include_str!("../../../vessels/lab-barge.hydro.json")),
];

/// The vessel a scenario's `[vessel]` table takes by default.
pub const DEFAULT_FILE: &str = "vessels/lab-barge.toml";

/// Reads the database file a vessel file names: its text, or its path and why not.
pub type ReadDatabase<'a> = dyn Fn(&str) -> Result<String, (String, std::io::Error)> + 'a;

/// Why a vessel file was refused: the file, the line (1 when not at one) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct VesselError {
    /// The file.
    pub file: String,
    /// Its line (1-based).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileVessel {
    description: String,
    hull: FileHull,
    mass: FileMass,
    crane: FileCrane,
    water: FileWater,
    hydrodynamics: FileHydrodynamics,
    mooring: Option<FileMooring>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileHull {
    shape: Spanned<String>,
    length_m: Spanned<f64>,
    beam_m: Spanned<f64>,
    depth_m: Spanned<f64>,
    draft_m: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileMass {
    kg_m: Spanned<f64>,
    hull_gyration_radii_m: Spanned<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileCrane {
    mount_m: Spanned<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileWater {
    density_kg_m3: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileHydrodynamics {
    database: Spanned<String>,
    frequency_rad_s: Option<Spanned<f64>>,
    radiation: Option<Spanned<String>>,
    viscous_damping: Option<Spanned<[f64; 6]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileMooring {
    stiffness: Spanned<[f64; 3]>,
    damping: Spanned<[f64; 3]>,
}

/// A box hull \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxHull {
    /// L, along x.
    pub length: f64,
    /// B, along y.
    pub beam: f64,
    /// D, keel to deck.
    pub depth: f64,
    /// T, keel to waterline at rest.
    pub draft: f64,
}

/// A vessel, read and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Vessel {
    /// Its file (`vessels/lab-barge.toml` for the built-in one).
    pub file: String,
    /// The SHA-256 of its text, in hex.
    pub sha256: String,
    /// Its database's file, as the vessel file names it, and the SHA-256 of its text.
    pub database_file: (String, String),
    /// What it is.
    pub description: String,
    /// The hull.
    pub hull: BoxHull,
    /// KG above the keel of hull, crane and load together \[m\].
    pub kg: f64,
    /// The hull's radii of gyration about its centre of gravity, x, y, z \[m\].
    pub hull_gyration_radii: [f64; 3],
    /// The crane's base in the platform frame \[m\].
    pub crane_mount: [f64; 3],
    /// ρ \[kg/m³\].
    pub water_density: f64,
    /// The hydrodynamic database.
    pub database: HydroDatabase,
    /// Where A(ω) and B(ω) are taken \[rad/s\]; `None`: A(∞) and no radiation damping,
    /// or the memory.
    pub frequency: Option<f64>,
    /// The radiation's memory fitted to the database ([`crate::sea::radiation`]), in
    /// place of a constant A and B (`radiation = "memory"`).
    pub memory: Option<crate::sea::radiation::RadiationMemory>,
    /// Linear damping beside the radiation's (bilge keels, eddies), by coordinate
    /// \[N s/m for surge, sway, heave; N m s/rad for roll, pitch, yaw\].
    pub viscous_damping: [f64; 6],
    /// Mooring stiffness in surge, sway \[N/m\] and yaw \[N m/rad\].
    pub mooring_stiffness: [f64; 3],
    /// Mooring damping in surge, sway \[N s/m\] and yaw \[N m s/rad\].
    pub mooring_damping: [f64; 3],
}

impl Vessel {
    /// Reads vessel file `path` (a built-in one by its `vessels/...` path when there
    /// is no such file), its database beside it.
    pub fn read(path: &Path) -> Result<Vessel, VesselError> {
        let file = path.display().to_string();
        let built_in = |p: &Path| {
            let name = p.strip_prefix("vessels").ok()?.to_str()?;
            BUILT_IN.iter().find(|(f, _)| *f == name).map(|(_, text)| text.to_string())
        };
        let text = match std::fs::read_to_string(path) {
            Ok(text) => text,
            Err(e) => built_in(path).ok_or_else(|| VesselError {
                file: file.clone(),
                line: 1,
                message: format!("cannot read: {e}"),
            })?,
        };
        let dir = path.parent().unwrap_or(Path::new("."));
        Vessel::parse(&text, &file, &|name| {
            let p = dir.join(name);
            std::fs::read_to_string(&p).or_else(|e| built_in(&p).ok_or(e)).map_err(|e| (p.display().to_string(), e))
        })
    }

    /// The built-in lab barge, `vessels/lab-barge.toml`.
    pub fn lab_barge() -> Vessel {
        Vessel::read(Path::new(DEFAULT_FILE)).unwrap_or_else(|e| panic!("built-in vessel: {e}"))
    }

    /// Parses vessel `text` (named `file` in errors); `database` reads the database
    /// file the text names (its path, or the path and the reason it cannot).
    pub fn parse(text: &str, file: &str, database: &ReadDatabase) -> Result<Vessel, VesselError> {
        let at = |span: std::ops::Range<usize>, message: String| VesselError {
            file: file.into(),
            line: line_of(text, span.start),
            message,
        };
        let raw: FileVessel = toml::from_str(text).map_err(|e| VesselError {
            file: file.into(),
            line: e.span().map_or(1, |s| line_of(text, s.start)),
            message: e.message().trim().to_string(),
        })?;
        let hull = hull_of(&raw.hull, &at)?;
        let (kg, radii, mount) = mass_of(&raw, &at)?;
        let water_density = positive(&raw.water.density_kg_m3, "density_kg_m3", &at)?;
        let hydro = hydrodynamics_of(&raw.hydrodynamics, water_density, database, &at)?;
        let (mooring_stiffness, mooring_damping) = match &raw.mooring {
            None => ([0.0; 3], [0.0; 3]),
            Some(m) => {
                for v in [&m.stiffness, &m.damping] {
                    if v.get_ref().iter().any(|x| !x.is_finite() || *x < 0.0) {
                        return Err(at(v.span(), "mooring values must be finite and not negative".into()));
                    }
                }
                (*m.stiffness.get_ref(), *m.damping.get_ref())
            }
        };
        let vessel = Vessel {
            file: file.into(),
            sha256: crate::io::sha256_hex(text.as_bytes()),
            database_file: (raw.hydrodynamics.database.get_ref().clone(), hydro.sha256),
            description: raw.description,
            hull,
            kg,
            hull_gyration_radii: radii,
            crane_mount: mount,
            water_density,
            database: hydro.database,
            frequency: hydro.frequency,
            memory: hydro.memory,
            viscous_damping: hydro.viscous_damping,
            mooring_stiffness,
            mooring_damping,
        };
        vessel.check_stability().map_err(|m| at(raw.mass.kg_m.span(), m))?;
        vessel.check_added_mass().map_err(|m| at(raw.hydrodynamics.database.span(), m))?;
        Ok(vessel)
    }

    /// Refuses a vessel whose GM_T or GM_L is not positive.
    fn check_stability(&self) -> Result<(), String> {
        for (i, gm) in [self.gm_transverse(), self.gm_longitudinal()].into_iter().enumerate() {
            if gm <= 0.0 {
                return Err(format!(
                    "kg_m = {}: the {} metacentric height GM = KB + BM - KG = {} m is not positive: the vessel is unstable",
                    number(self.kg),
                    ["transverse", "longitudinal"][i],
                    number((gm * 1e9).round() / 1e9)
                ));
            }
        }
        Ok(())
    }

    /// Refuses a database whose added mass, where the vessel takes it and before it is
    /// symmetrised, is not symmetric (entries differing by over 2 % of its largest) or
    /// indefinite.
    fn check_added_mass(&self) -> Result<(), String> {
        let a = match self.frequency {
            Some(w) => self.database.radiation_at(w).expect("inside the database").0,
            None => self.database.added_mass_infinite,
        };
        let asymmetry = (a - a.transpose()).abs().max();
        if asymmetry > 0.02 * a.abs().max() {
            return Err(format!("the added mass is not symmetric: entries differ by up to {} kg", number(asymmetry)));
        }
        if (a + a.transpose()).symmetric_eigenvalues().min() < -1e-9 * a.abs().max() {
            return Err("the added mass matrix is indefinite".into());
        }
        Ok(())
    }

    /// The displaced volume ∇ = L B T \[m³\].
    pub fn displaced_volume(&self) -> f64 {
        self.hull.length * self.hull.beam * self.hull.draft
    }

    /// The displacement ρ∇: the mass of hull, crane and load \[kg\].
    pub fn displacement(&self) -> f64 {
        self.water_density * self.displaced_volume()
    }

    /// KB, the centre of buoyancy above the keel: T/2 \[m\].
    pub fn kb(&self) -> f64 {
        self.hull.draft / 2.0
    }

    /// BM_T = I_T/∇ = B²/(12 T) \[m\].
    pub fn bm_transverse(&self) -> f64 {
        self.hull.beam.powi(2) / (12.0 * self.hull.draft)
    }

    /// BM_L = I_L/∇ = L²/(12 T) \[m\].
    pub fn bm_longitudinal(&self) -> f64 {
        self.hull.length.powi(2) / (12.0 * self.hull.draft)
    }

    /// GM_T = KB + BM_T − KG \[m\].
    pub fn gm_transverse(&self) -> f64 {
        self.kb() + self.bm_transverse() - self.kg
    }

    /// GM_L = KB + BM_L − KG \[m\].
    pub fn gm_longitudinal(&self) -> f64 {
        self.kb() + self.bm_longitudinal() - self.kg
    }

    /// The hydrostatic restoring of the whole, about the platform origin at rest
    /// (buoyancy and weight): C33 = ρgLB, C44 = ρg∇GM_T, C55 = ρg∇GM_L (the box is
    /// symmetric fore and aft about midships, so C35 = 0).
    pub fn hydrostatic_stiffness(&self, g: f64) -> Matrix6<f64> {
        let mut c = Matrix6::zeros();
        let rho_g = self.water_density * g;
        c[(2, 2)] = rho_g * self.hull.length * self.hull.beam;
        c[(3, 3)] = rho_g * self.displaced_volume() * self.gm_transverse();
        c[(4, 4)] = rho_g * self.displaced_volume() * self.gm_longitudinal();
        c
    }

    /// The buoyancy's part of [`Vessel::hydrostatic_stiffness`]: the restoring less the
    /// weight's (which the generated gravity gives the simulator exactly):
    /// C_b33 = ρgLB, C_b44 = ρg(I_T + ∇ z_B), C_b55 = ρg(I_L + ∇ z_B), z_B = −T/2 the
    /// centre of buoyancy above the origin.
    pub fn buoyancy_stiffness(&self, g: f64) -> Matrix6<f64> {
        let mut c = Matrix6::zeros();
        let rho_g = self.water_density * g;
        let volume = self.displaced_volume();
        let z_b = -self.hull.draft / 2.0;
        c[(2, 2)] = rho_g * self.hull.length * self.hull.beam;
        c[(3, 3)] = rho_g * volume * (self.bm_transverse() + z_b);
        c[(4, 4)] = rho_g * volume * (self.bm_longitudinal() + z_b);
        c
    }

    /// The added mass and radiation damping the platform uses: at
    /// [`Vessel::frequency`], or A(∞) and none (the memory, when there is one, adds the
    /// rest), symmetrised.
    pub fn radiation(&self) -> (Matrix6<f64>, Matrix6<f64>) {
        match self.frequency {
            Some(w) => self.radiation_at(w).expect("checked to be inside the database"),
            None => (symmetric(&self.database.added_mass_infinite), Matrix6::zeros()),
        }
    }

    /// The database's added mass and radiation damping at `omega` \[rad/s\],
    /// symmetrised (BEM's are symmetric to its discretisation); `None` outside it.
    pub fn radiation_at(&self, omega: f64) -> Option<(Matrix6<f64>, Matrix6<f64>)> {
        let (a, b) = self.database.radiation_at(omega)?;
        Some((symmetric(&a), symmetric(&b)))
    }

    /// The damping beside the radiation's: viscous and mooring, as a 6×6 matrix.
    pub fn other_damping(&self) -> Matrix6<f64> {
        Matrix6::from_diagonal(&self.viscous_damping.into()) + self.mooring_damping_matrix()
    }

    /// The mooring's stiffness as a 6×6 matrix (surge, sway, yaw).
    pub fn mooring_stiffness_matrix(&self) -> Matrix6<f64> {
        Self::diagonal_surge_sway_yaw(self.mooring_stiffness)
    }

    /// The mooring's damping as a 6×6 matrix (surge, sway, yaw).
    pub fn mooring_damping_matrix(&self) -> Matrix6<f64> {
        Self::diagonal_surge_sway_yaw(self.mooring_damping)
    }

    fn diagonal_surge_sway_yaw(v: [f64; 3]) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        (m[(0, 0)], m[(1, 1)], m[(5, 5)]) = (v[0], v[1], v[2]);
        m
    }
}

/// Where a vessel file's error is: its span and the message.
type At<'a> = dyn Fn(std::ops::Range<usize>, String) -> VesselError + 'a;

/// `v`, refused unless a positive number.
fn positive(v: &Spanned<f64>, what: &str, at: &At) -> Result<f64, VesselError> {
    let x = *v.get_ref();
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(at(v.span(), format!("{what} = {}: it must be a positive number", number(x))))
    }
}

/// The `[hull]` table: a box with a draft below its deck.
fn hull_of(h: &FileHull, at: &At) -> Result<BoxHull, VesselError> {
    if h.shape.get_ref() != "box" {
        return Err(at(h.shape.span(), format!("hull shape `{}`: the one shape known is \"box\"", h.shape.get_ref())));
    }
    let hull = BoxHull {
        length: positive(&h.length_m, "length_m", at)?,
        beam: positive(&h.beam_m, "beam_m", at)?,
        depth: positive(&h.depth_m, "depth_m", at)?,
        draft: positive(&h.draft_m, "draft_m", at)?,
    };
    if hull.draft >= hull.depth {
        return Err(at(
            h.draft_m.span(),
            format!(
                "draft_m = {}: the deck would be under water (depth_m = {})",
                number(hull.draft),
                number(hull.depth)
            ),
        ));
    }
    Ok(hull)
}

/// The `[mass]` and `[crane]` tables: KG, the hull's radii of gyration, the mount.
fn mass_of(raw: &FileVessel, at: &At) -> Result<(f64, [f64; 3], [f64; 3]), VesselError> {
    let kg = *raw.mass.kg_m.get_ref();
    if !kg.is_finite() || kg <= 0.0 {
        return Err(at(raw.mass.kg_m.span(), format!("kg_m = {}: KG must be above the keel", number(kg))));
    }
    let radii = *raw.mass.hull_gyration_radii_m.get_ref();
    if radii.iter().any(|r| !r.is_finite() || *r <= 0.0) {
        return Err(at(raw.mass.hull_gyration_radii_m.span(), "the radii of gyration must be positive".into()));
    }
    let mount = *raw.crane.mount_m.get_ref();
    if mount.iter().any(|v| !v.is_finite()) {
        return Err(at(raw.crane.mount_m.span(), "mount_m must be three finite numbers".into()));
    }
    Ok((kg, radii, mount))
}

/// What the `[hydrodynamics]` table gives.
struct Hydrodynamics {
    database: HydroDatabase,
    sha256: String,
    frequency: Option<f64>,
    memory: Option<crate::sea::radiation::RadiationMemory>,
    viscous_damping: [f64; 6],
}

/// The `[hydrodynamics]` table: the database (read by `database`, for water of
/// `water_density`), where its A and B are taken or the memory, the viscous damping.
fn hydrodynamics_of(
    d: &FileHydrodynamics,
    water_density: f64,
    database: &ReadDatabase,
    at: &At,
) -> Result<Hydrodynamics, VesselError> {
    let name = d.database.get_ref();
    let text = database(name).map_err(|(p, e)| at(d.database.span(), format!("cannot read {p}: {e}")))?;
    let db = HydroDatabase::parse(&text).map_err(|m| at(d.database.span(), format!("database {name}: {m}")))?;
    if (db.water_density - water_density).abs() > 1e-9 * water_density {
        return Err(at(
            d.database.span(),
            format!(
                "database {name} is for water of {} kg/m^3, the vessel's is {} kg/m^3",
                number(db.water_density),
                number(water_density)
            ),
        ));
    }
    let frequency = match &d.frequency_rad_s {
        None => None,
        Some(f) => {
            let w = positive(f, "frequency_rad_s", at)?;
            let [lo, hi] = db.omega_range();
            if !(lo..=hi).contains(&w) {
                return Err(at(
                    f.span(),
                    format!(
                        "frequency_rad_s = {}: outside the database's {}-{} rad/s",
                        number(w),
                        number(lo),
                        number(hi)
                    ),
                ));
            }
            Some(w)
        }
    };
    let memory = match &d.radiation {
        None => None,
        Some(r) if r.get_ref() == "constant" => None,
        Some(r) if r.get_ref() == "memory" => {
            if let Some(f) = &d.frequency_rad_s {
                return Err(at(
                    f.span(),
                    "frequency_rad_s does not apply to radiation = \"memory\" (it takes A(∞) and the memory of every frequency)"
                        .into(),
                ));
            }
            Some(crate::sea::radiation::RadiationMemory::fit_database(&db).map_err(|m| at(r.span(), m))?)
        }
        Some(r) => {
            return Err(at(
                r.span(),
                format!(
                    "radiation = \"{}\": known are \"constant\" (A and B at frequency_rad_s) and \"memory\"",
                    r.get_ref()
                ),
            ))
        }
    };
    let viscous_damping = match &d.viscous_damping {
        None => [0.0; 6],
        Some(v) if v.get_ref().iter().any(|x| !x.is_finite() || *x < 0.0) => {
            return Err(at(v.span(), "viscous_damping must be six finite numbers, none negative".into()));
        }
        Some(v) => *v.get_ref(),
    };
    Ok(Hydrodynamics {
        database: db,
        sha256: crate::io::sha256_hex(text.as_bytes()),
        frequency,
        memory,
        viscous_damping,
    })
}

/// (m + mᵀ)/2.
fn symmetric(m: &Matrix6<f64>) -> Matrix6<f64> {
    (m + m.transpose()) / 2.0
}
