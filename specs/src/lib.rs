//! knuckle's generated kinematics: one module per spec file of `kinematics-spec/`,
//! derived symbolically and emitted by `knuckle-codegen` in this crate's build script,
//! each registered with the run time (`knuckle_kinematics::registry`), where the
//! simulator finds it by name. Do not edit the generated code: change the spec and
//! rebuild. A spec edit rebuilds this crate and the crates that link it, not the
//! simulator (`knuckle-core`).

/// Generated kinematics, one module per spec file.
#[allow(
    missing_docs,
    unused_variables,
    unused_parens,
    unused_assignments,
    unused_mut,
    non_snake_case,
    non_upper_case_globals,
    clippy::all,
    clippy::pedantic,
    clippy::excessive_precision,
    clippy::unreadable_literal
)]
pub mod specs {
    /// Everything of the run-time the generated code names, and only through here: a
    /// runtime file can move without changing a generated file.
    pub mod prelude {
        pub use knuckle_kinematics::trig::sin_cos;
        pub use knuckle_kinematics::{
            ConfigurationInfo, KinematicModel, Kinematics, KinematicsError, Momentum, OperationCount, ParameterInfo,
            SpecInfo, Statics, MIN_LINK_LENGTH,
        };
    }

    use knuckle_kinematics::registry::{AnyKinematics, CraneFunctions, PlatformFunctions, SpecEntry, Variant};

    /// The registry entry of spec module `$m` whose text is `$source` (its file's, or
    /// for a spec that extends another the two files' joined by a newline, as its
    /// SHA-256 is taken) and whose coordinates have the units `$units`; `knuckle_boom` is
    /// the crane the simulator runs and `knuckle_boom_at_sea` the crane at sea it runs, so
    /// they also give the simulator's functions.
    macro_rules! spec_entry {
        (knuckle_boom, $source:expr, $units:expr) => {{
            const _: () = assert!(
                knuckle_boom::NQ == knuckle_kinematics::registry::CRANE_COORDINATES
                    && knuckle_boom::NL == knuckle_kinematics::registry::CRANE_LINKS
                    && knuckle_boom::NP == knuckle_kinematics::registry::CRANE_POINTS,
                "kinematics-spec/knuckle_boom.toml is the crane the simulator runs: \
                 it must keep 3 coordinates, 2 links and 5 named points"
            );
            SpecEntry {
                info: &knuckle_boom::SPEC,
                evaluate_any: |variant, q| evaluate_any!(knuckle_boom, variant, q),
                crane: Some(CraneFunctions {
                    evaluate: |q, v, out| knuckle_boom::parametric::evaluate(q, parameters(v), out),
                    statics: |q, v, out| knuckle_boom::parametric::statics(q, parameters(v), out),
                    momentum: |q, v, out| knuckle_boom::parametric::momentum(q, parameters(v), out),
                    link_drive_inertias: |v| knuckle_boom::link_drive_inertias(parameters(v)),
                }),
                platform: None,
                source: $source,
                coordinate_units: $units,
            }
        }};
        (knuckle_boom_at_sea, $source:expr, $units:expr) => {{
            const _: () = assert!(
                knuckle_boom_at_sea::NQ == knuckle_kinematics::registry::PLATFORM_COORDINATES
                    && knuckle_boom_at_sea::NL == knuckle_kinematics::registry::CRANE_LINKS
                    && knuckle_boom_at_sea::NP == knuckle_kinematics::registry::CRANE_POINTS,
                "kinematics-spec/knuckle_boom_at_sea.toml is the crane at sea the simulator runs: \
                 it must keep 9 coordinates, 2 links and 5 named points"
            );
            SpecEntry {
                info: &knuckle_boom_at_sea::SPEC,
                evaluate_any: |variant, q| evaluate_any!(knuckle_boom_at_sea, variant, q),
                crane: None,
                platform: Some(PlatformFunctions {
                    evaluate: |q, v, out| knuckle_boom_at_sea::parametric::evaluate(q, parameters(v), out),
                }),
                source: $source,
                coordinate_units: $units,
            }
        }};
        ($m:ident, $source:expr, $units:expr) => {
            SpecEntry {
                info: &$m::SPEC,
                evaluate_any: |variant, q| evaluate_any!($m, variant, q),
                crane: None,
                platform: None,
                source: $source,
                coordinate_units: $units,
            }
        };
    }

    /// The text of spec file `kinematics-spec/$file`.
    macro_rules! spec_file {
        ($file:literal) => {
            include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../kinematics-spec/", $file))
        };
    }

    /// Spec module `$m`'s evaluation of pose `$q` with `$variant` (see
    /// [`SpecEntry::evaluate_any`]).
    macro_rules! evaluate_any {
        ($m:ident, $variant:expr, $q:expr) => {{
            let q = nalgebra::SVector::<f64, { $m::NQ }>::from_column_slice(($q.len() == $m::NQ).then_some($q)?);
            let mut out = $m::Output::default();
            let result = match $variant {
                Variant::Folded(configuration) => $m::folded(configuration)?(&q, &mut out),
                Variant::Parametric(values) => $m::parametric::evaluate(&q, values.try_into().ok()?, &mut out),
            };
            Some(result.map(|()| AnyKinematics::from(&out)))
        }};
    }

    /// A parameter slice as the array the generated code takes.
    #[inline(always)]
    fn parameters<const N: usize>(values: &[f64]) -> &[f64; N] {
        values.try_into().expect("one value per parameter of the spec")
    }

    include!(concat!(env!("OUT_DIR"), "/specs.rs"));
}

pub use specs::*;
