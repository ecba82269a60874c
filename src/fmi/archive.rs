//! The `.fmu` archive: a zip of `modelDescription.xml`, the shared library as
//! `binaries/linux64/<modelIdentifier>.so` and `documentation/`, written atomically.
//! The entries are stored uncompressed, with a fixed date, in a fixed order: the same
//! inputs give the same bytes.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::fmi::description::{documentation, model_description};
use crate::fmi::MODEL_IDENTIFIER;
use crate::io::atomic::{write_atomically, WriteError};
use crate::specs::knuckle_boom::Configuration;

/// Why an FMU could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ArchiveError {
    /// The shared library is missing or unreadable.
    #[error("cannot read the FMU library {path}: {source}; build it with `cargo build --release -p knuckle-fmu` (or name it with --library)")]
    Library {
        /// Where it was looked for.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The library is not one of knuckle's FMU (it lacks the FMI functions).
    #[error("{0} is not knuckle's FMU library: it does not export fmi2DoStep")]
    NotTheLibrary(PathBuf),
    /// The archive could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// CRC-32 (IEEE, reflected, as zip uses).
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut table = [0u32; 256];
    for (i, entry) in table.iter_mut().enumerate() {
        let mut c = i as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
        *entry = c;
    }
    !bytes.iter().fold(!0u32, |c, &b| table[((c ^ b as u32) & 0xff) as usize] ^ (c >> 8))
}

/// A zip archive of stored entries, in memory.
pub fn zip(entries: &[(&str, &[u8])]) -> Vec<u8> {
    // 1 January 2026, 00:00, MS-DOS format.
    let (time, date): (u16, u16) = (0, ((2026 - 1980) << 9) | (1 << 5) | 1);
    let mut out = Vec::new();
    let mut central = Vec::new();
    for (name, data) in entries {
        let offset = out.len() as u32;
        let crc = crc32(data);
        let size = data.len() as u32;
        let header = |sig: u32, central: bool| {
            let mut h = Vec::new();
            h.extend_from_slice(&sig.to_le_bytes());
            if central {
                h.extend_from_slice(&20u16.to_le_bytes()); // made by
            }
            h.extend_from_slice(&20u16.to_le_bytes()); // needed
            h.extend_from_slice(&0u16.to_le_bytes()); // flags
            h.extend_from_slice(&0u16.to_le_bytes()); // stored
            h.extend_from_slice(&time.to_le_bytes());
            h.extend_from_slice(&date.to_le_bytes());
            h.extend_from_slice(&crc.to_le_bytes());
            h.extend_from_slice(&size.to_le_bytes());
            h.extend_from_slice(&size.to_le_bytes());
            h.extend_from_slice(&(name.len() as u16).to_le_bytes());
            h.extend_from_slice(&0u16.to_le_bytes()); // extra
            if central {
                h.extend_from_slice(&0u16.to_le_bytes()); // comment
                h.extend_from_slice(&0u16.to_le_bytes()); // disk
                h.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
                h.extend_from_slice(&((0o100644u32) << 16).to_le_bytes()); // external: a regular file
                h.extend_from_slice(&offset.to_le_bytes());
            }
            h.extend_from_slice(name.as_bytes());
            h
        };
        out.extend_from_slice(&header(0x0403_4b50, false));
        out.extend_from_slice(data);
        central.extend_from_slice(&header(0x0201_4b50, true));
    }
    let (start, size) = (out.len() as u32, central.len() as u32);
    out.extend_from_slice(&central);
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&[0; 4]); // disks
    out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    out.extend_from_slice(&size.to_le_bytes());
    out.extend_from_slice(&start.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out
}

/// The default place of the FMU library: beside the running `knuckle` executable
/// (`target/release/libknuckle_fmu.so`).
pub fn default_library() -> PathBuf {
    let dir = std::env::current_exe().ok().and_then(|e| e.parent().map(Path::to_path_buf)).unwrap_or_default();
    dir.join("libknuckle_fmu.so")
}

/// Writes the FMU of `configuration` with the shared library at `library` to `out`.
/// Returns the archive's size in bytes.
pub fn write_fmu(configuration: Configuration, library: &Path, out: &Path) -> Result<usize, ArchiveError> {
    let so = std::fs::read(library).map_err(|source| ArchiveError::Library { path: library.into(), source })?;
    if !so.windows(10).any(|w| w == b"fmi2DoStep") {
        return Err(ArchiveError::NotTheLibrary(library.into()));
    }
    let description = model_description(configuration);
    let docs = documentation(configuration);
    let index = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>knuckle FMU</title></head><body>\n<h1>knuckle FMU</h1>\n\
         <p>FMI 2.0 co-simulation of the knuckle-boom crane. The variables, their units and start values are listed \
         in <a href=\"variables.md\">variables.md</a>.</p>\n</body></html>\n"
    );
    let binary = format!("binaries/linux64/{MODEL_IDENTIFIER}.so");
    let bytes = zip(&[
        ("modelDescription.xml", description.as_bytes()),
        (&binary, &so),
        ("documentation/index.html", index.as_bytes()),
        ("documentation/variables.md", docs.as_bytes()),
    ]);
    write_atomically(out, |w: &mut dyn Write| w.write_all(&bytes))?;
    Ok(bytes.len())
}
