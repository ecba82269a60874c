//! What a run writes: the one table of [`outputs`] (name, unit, description, how each is
//! computed from a sample) that drives the [`csv`] file, the [`figure`] and the
//! [`summary`] line, and the run's [`manifest`]; the wire's nodes in their own
//! [`wire_table`]; the [`parameter_file`]s of `calibrate` and `simulate --params`; files
//! are written through [`atomic`] renames.

pub mod atomic;
pub mod compare;
pub mod csv;
pub mod figure;
pub mod manifest;
pub mod outputs;
pub mod parameter_file;
pub mod progress;
pub mod summary;
pub mod wire_table;

/// The SHA-256 of `bytes` in lower-case hexadecimal (the sha2 crate).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// `s` as XML text or attribute value: `&`, `<`, `>` and `"` escaped (the FMU's
/// modelDescription.xml).
pub fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
