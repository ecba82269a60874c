//! knuckle as an FMI 2.0 co-simulation FMU: the variable table ([`variables`]), the
//! `modelDescription.xml` and documentation written from it ([`description`]), one
//! instance's state machine in safe Rust ([`instance`]), saved and serialized states
//! ([`state`]) and the `.fmu` archive ([`archive`]). The C functions live in the
//! `knuckle-fmu` crate (`fmu/`), a thin layer over [`instance::Instance`].

use crate::spec::{crane, Configuration};
pub mod archive;
pub mod description;
pub mod instance;
pub mod state;
pub mod variables;

/// The FMU's model identifier: the name of its shared library in the archive
/// (`binaries/linux64/knuckle.so`) and of its model.
pub const MODEL_IDENTIFIER: &str = "knuckle";

/// 64-bit FNV-1a of `bytes`.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// The FMU's GUID for a description whose parameters start at `configuration`'s
/// values: a hash of knuckle's version, the spec's SHA-256, the configuration and every
/// variable's name, value reference, type and causality, so that a description and a
/// binary with different variables never match. The library finds the configuration
/// of its description from the GUID it is instantiated with.
pub fn guid(configuration: Configuration) -> String {
    let mut text = format!("knuckle {} {} {}", env!("CARGO_PKG_VERSION"), crane().info.sha256, configuration.name());
    for v in variables::variables() {
        text.push_str(&format!("|{}:{}:{:?}:{:?}", v.name, v.value_reference, v.kind, v.causality));
    }
    let a = fnv1a(text.as_bytes());
    let b = fnv1a(format!("{text}#").as_bytes());
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// The configuration whose description has GUID `guid`.
pub fn configuration_of(guid_text: &str) -> Option<Configuration> {
    Configuration::all().find(|&c| guid(c) == guid_text)
}
