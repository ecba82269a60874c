//! The crane spec the simulator runs, `knuckle_boom`, as the registry gives it
//! ([`crate::kinematics::registry`]): its metadata, its parametric functions, and the
//! indices of the parameters, coordinates, links and points the simulator names. The
//! simulator compiles apart from the generated code and finds the spec here at run
//! time, once; a program links the generated code by depending on `knuckle` (or on
//! `knuckle-specs`).
//!
//! The simulator's state is laid out for the crane's shape, so the spec must declare
//! the coordinates `theta1`, `theta2`, `theta3`, the links `lower_actuator`,
//! `upper_actuator` and the point `tip` in the order of the constants below; the
//! parameters are looked up by name. [`crane`] checks all of it and names what is
//! missing.

#![allow(non_upper_case_globals)]

use std::sync::LazyLock;

use crate::kinematics::registry::{self, CraneFunctions, CRANE_COORDINATES, CRANE_LINKS, CRANE_POINTS};
use crate::kinematics::{ConfigurationInfo, SpecInfo};

/// The name of the crane spec, its file `kinematics-spec/knuckle_boom.toml`.
pub const SPEC_NAME: &str = "knuckle_boom";

/// The crane's coordinates, by index into q.
pub mod coordinate {
    /// Slew angle θ1.
    pub const theta1: usize = 0;
    /// Lower arm angle θ2.
    pub const theta2: usize = 1;
    /// Upper arm angle θ3.
    pub const theta3: usize = 2;
}

/// The crane's links, by index into the link arrays.
pub mod link {
    /// The lower actuator(s), between the base and the lower arm.
    pub const lower_actuator: usize = 0;
    /// The upper actuator, between the lower and the upper arm.
    pub const upper_actuator: usize = 1;
}

/// The crane's tip, by index into the point arrays.
pub const TIP: usize = 4;

macro_rules! parameters {
    ($($name:ident),* $(,)?) => {
        /// The index in the spec's parameters ([`SpecInfo::parameters`]) of each
        /// parameter the simulator takes by name.
        #[allow(non_snake_case, missing_docs)]
        #[derive(Debug, Clone, Copy)]
        pub struct Parameters {
            $(pub $name: usize,)*
        }

        impl Parameters {
            fn of(info: &SpecInfo) -> Result<Parameters, String> {
                Ok(Parameters {
                    $($name: info.parameter_index(stringify!($name)).ok_or_else(|| {
                        format!("it has no parameter `{}`, which the simulator takes", stringify!($name))
                    })?,)*
                })
            }
        }
    };
}

parameters!(g, m0, n_lower, LAGR, UAGR, BGR, SRSGT, SRLGT, TSL, A1Min, A1Max, A2Min, A2Max);

/// A configuration of the crane spec (`long`, `short`): a named set of values of its
/// parameters, with the coordinates' ranges and the links' strokes.
#[derive(Debug, Clone, Copy)]
pub struct Configuration(&'static ConfigurationInfo);

impl Configuration {
    /// The crane spec's configuration named `name`.
    pub fn from_name(name: &str) -> Option<Configuration> {
        crane().configuration(name).map(Configuration)
    }

    /// Every configuration of the crane spec, in spec order.
    pub fn all() -> impl Iterator<Item = Configuration> {
        crane().info.configurations.iter().map(Configuration)
    }

    /// Its name in the spec.
    pub fn name(self) -> &'static str {
        self.0.name
    }

    /// What the spec declares of it: values, ranges and strokes.
    pub fn info(self) -> &'static ConfigurationInfo {
        self.0
    }
}

impl PartialEq for Configuration {
    fn eq(&self, other: &Configuration) -> bool {
        self.0.name == other.0.name
    }
}

impl Eq for Configuration {}

impl std::hash::Hash for Configuration {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.0.name.hash(state);
    }
}

/// The crane spec as the simulator takes it.
#[derive(Debug)]
pub struct CraneSpec {
    /// Its metadata.
    pub info: &'static SpecInfo,
    /// Its parametric functions.
    pub functions: CraneFunctions,
    /// The indices of the parameters the simulator names.
    pub param: Parameters,
    /// The spec file's text the code was generated from.
    pub source: &'static str,
}

impl CraneSpec {
    /// The number of its parameters.
    pub fn parameter_count(&self) -> usize {
        self.info.parameters.len()
    }

    /// Its configuration named `name`.
    pub fn configuration(&self, name: &str) -> Option<&'static ConfigurationInfo> {
        self.info.configuration(name)
    }
}

static CRANE: LazyLock<Result<CraneSpec, String>> = LazyLock::new(|| {
    let entry = registry::spec(SPEC_NAME).ok_or_else(|| {
        format!(
            "the crane spec `{SPEC_NAME}` is not linked into this program (linked: {}); \
             depend on the `knuckle` crate, or on `knuckle-specs` with `use knuckle_specs as _;`",
            match registry::names().join(", ") {
                n if n.is_empty() => "none".to_string(),
                n => n,
            }
        )
    })?;
    let info = entry.info;
    let bad = |why: String| format!("{}: not the crane the simulator runs: {why}", info.file);
    let functions = entry.crane.ok_or_else(|| {
        bad(format!(
            "it does not have the crane's shape ({CRANE_COORDINATES} coordinates, {CRANE_LINKS} links, {CRANE_POINTS} points)"
        ))
    })?;
    let expect = |what: &str, names: &[&str], at: &[(usize, &str)]| {
        for &(i, name) in at {
            if names.get(i) != Some(&name) {
                return Err(bad(format!("its {what} {} must be `{name}`, it is {:?}", i + 1, names.get(i))));
            }
        }
        Ok(())
    };
    use coordinate::*;
    expect("coordinate", info.coordinates, &[(theta1, "theta1"), (theta2, "theta2"), (theta3, "theta3")])?;
    expect("link", info.links, &[(link::lower_actuator, "lower_actuator"), (link::upper_actuator, "upper_actuator")])?;
    expect("point", info.points, &[(TIP, "tip")])?;
    Ok(CraneSpec { info, functions, param: Parameters::of(info).map_err(bad)?, source: entry.source })
});

/// The crane spec, found and checked on the first call.
///
/// # Panics
///
/// If the program does not link the generated code, or the spec is not of the crane's
/// shape; the message says which.
pub fn crane() -> &'static CraneSpec {
    match &*CRANE {
        Ok(spec) => spec,
        Err(message) => panic!("{message}"),
    }
}

/// The indices of the parameters the simulator names ([`crane`]'s).
pub fn param() -> &'static Parameters {
    &crane().param
}

/// The name of the crane-at-sea spec, its file `kinematics-spec/knuckle_boom_at_sea.toml`:
/// the crane spec extended by the platform's six coordinates.
pub const SEA_SPEC_NAME: &str = "knuckle_boom_at_sea";

/// The platform's coordinates in the crane-at-sea spec, by index into its q; the
/// crane's follow at [`PLATFORM_DOF`] + [`coordinate`]'s index.
pub mod platform_coordinate {
    /// The platform origin's earth-fixed position \[m\].
    pub const surge: usize = 0;
    /// See [`surge`].
    pub const sway: usize = 1;
    /// See [`surge`].
    pub const heave: usize = 2;
    /// The z-y-x Euler angles, R = Rz(yaw) Ry(pitch) Rx(roll) \[rad\].
    pub const roll: usize = 3;
    /// See [`roll`].
    pub const pitch: usize = 4;
    /// See [`roll`].
    pub const yaw: usize = 5;
}

/// The platform's degrees of freedom, ahead of the crane's in the crane-at-sea spec.
pub const PLATFORM_DOF: usize = 6;

/// The platform's own parameters of the crane-at-sea spec, by index.
#[allow(non_snake_case, missing_docs)]
#[derive(Debug, Clone, Copy)]
pub struct PlatformParameters {
    pub m_platform: usize,
    pub xg_platform: usize,
    pub yg_platform: usize,
    pub zg_platform: usize,
    pub Ixx_platform: usize,
    pub Iyy_platform: usize,
    pub Izz_platform: usize,
    pub x_mount: usize,
    pub y_mount: usize,
    pub z_mount: usize,
}

/// The crane-at-sea spec as the simulator takes it.
#[derive(Debug)]
pub struct SeaSpec {
    /// Its metadata.
    pub info: &'static SpecInfo,
    /// Its parametric functions.
    pub functions: registry::PlatformFunctions,
    /// For each parameter of the crane spec ([`crane`]), its index here.
    pub crane_parameters: Vec<usize>,
    /// The platform's parameters.
    pub platform: PlatformParameters,
}

static SEA: LazyLock<Result<SeaSpec, String>> = LazyLock::new(|| {
    let entry = registry::spec(SEA_SPEC_NAME)
        .ok_or_else(|| format!("the crane-at-sea spec `{SEA_SPEC_NAME}` is not linked into this program"))?;
    let info = entry.info;
    let bad = |why: String| format!("{}: not the crane at sea the simulator runs: {why}", info.file);
    let functions = entry.platform.ok_or_else(|| bad("it does not have the platform crane's shape".into()))?;
    let names = ["surge", "sway", "heave", "roll", "pitch", "yaw", "theta1", "theta2", "theta3"];
    if info.coordinates != names {
        return Err(bad(format!("its coordinates must be {names:?}, they are {:?}", info.coordinates)));
    }
    let index = |name: &str| info.parameter_index(name).ok_or_else(|| bad(format!("it has no parameter `{name}`")));
    let crane_parameters = crane().info.parameters.iter().map(|p| index(p.name)).collect::<Result<_, _>>()?;
    let platform = PlatformParameters {
        m_platform: index("m_platform")?,
        xg_platform: index("xg_platform")?,
        yg_platform: index("yg_platform")?,
        zg_platform: index("zg_platform")?,
        Ixx_platform: index("Ixx_platform")?,
        Iyy_platform: index("Iyy_platform")?,
        Izz_platform: index("Izz_platform")?,
        x_mount: index("x_mount")?,
        y_mount: index("y_mount")?,
        z_mount: index("z_mount")?,
    };
    Ok(SeaSpec { info, functions, crane_parameters, platform })
});

/// The crane-at-sea spec, found and checked on the first call.
///
/// # Panics
///
/// If the program does not link it or it is not of the platform crane's shape.
pub fn at_sea() -> &'static SeaSpec {
    match &*SEA {
        Ok(spec) => spec,
        Err(message) => panic!("{message}"),
    }
}
