//! The `.fmu` archive: a zip of `modelDescription.xml`, the shared library as
//! `binaries/linux64/<modelIdentifier>.so` and `documentation/`, written atomically.
//! The entries are stored uncompressed, with a fixed date, in a fixed order: the same
//! inputs give the same bytes.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::fmi::description::{documentation, model_description};
use crate::fmi::MODEL_IDENTIFIER;
use crate::io::atomic::{write_atomically, WriteError};
use crate::spec::Configuration;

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

/// A zip archive of stored (uncompressed) entries, in memory, by the zip crate: in the
/// given order, each dated 1 January 2026, 00:00, with the permissions of a regular file
/// (`rw-r--r--`), so that the same entries give the same bytes.
pub fn zip(entries: &[(&str, &[u8])]) -> std::io::Result<Vec<u8>> {
    use zip::write::SimpleFileOptions;
    let date = zip::DateTime::from_date_and_time(2026, 1, 1, 0, 0, 0).expect("a valid date");
    let options = SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .last_modified_time(date)
        .unix_permissions(0o644);
    let mut archive = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, data) in entries {
        archive.start_file(*name, options).map_err(std::io::Error::other)?;
        archive.write_all(data)?;
    }
    Ok(archive.finish().map_err(std::io::Error::other)?.into_inner())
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
    ])
    .map_err(|source| WriteError { path: out.into(), source })?;
    write_atomically(out, |w: &mut dyn Write| w.write_all(&bytes))?;
    Ok(bytes.len())
}
