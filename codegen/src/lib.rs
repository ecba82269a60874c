//! knuckle-codegen: the build-time compiler of knuckle's kinematics specs.
//!
//! A spec (TOML, see docs/generator.md) goes through named phases, like a compiler:
//! 1. **parse** ([`spec`]): TOML to a human-shaped spec with source spans;
//! 2. **resolve and validate** ([`resolve`]): names to indices, expressions parsed,
//!    frames ordered, masses, inertias and configurations checked in every configuration;
//! 3. **derive** ([`derive`](mod@derive)): positions, Jacobians, B(q), ∂B/∂q, gravity, link lengths,
//!    symbolically with Symbolica;
//! 4. **choose** ([`forms`]): the cheapest form of each entry of B, a pure function of
//!    the operation counts;
//! 5. **emit** ([`emit`]): Symbolica's optimised instruction stream to Rust via
//!    `quote`, checked with `syn`, formatted with `prettyplease`, in commented sections.
//!
//! Symbolica without a licence allows one thread per user: call [`generate`] from one
//! thread only.

#![warn(missing_docs)]
// Spec errors carry file, line, entity and a descriptive kind; they occur once per
// failed build, so their size does not matter and boxing would only add noise.
#![allow(clippy::result_large_err)]
// `!(x > 0.0)` is deliberate throughout validation: it rejects NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod derive;
pub mod emit;
pub mod error;
pub mod expr;
pub mod forms;
pub mod model;
pub mod resolve;
pub mod spec;

use std::path::Path;

use sha2::{Digest, Sha256};

pub use emit::{OpCount, VariantSummary};
pub use error::{CodegenError, ErrorKind, SpecError};
pub use model::Model;

/// Phases 1 and 2: parses and validates spec text. `file` names it in errors and
/// its stem names the generated module. A spec that `extends` another is refused here
/// (it needs the other's text: [`compile_with`]).
pub fn compile(file: &str, src: &str) -> Result<Model, SpecError> {
    compile_with(file, src, &|_| Err("`extends` needs the spec's directory: generate it from its file".into()))
}

/// Gives the name (for errors) and the text of the spec named by an `extends` value, or
/// why it cannot.
pub type Loader<'a> = dyn Fn(&str) -> Result<(String, String), String> + 'a;

/// [`compile`], with `load` reading a spec that this one `extends`.
pub fn compile_with(file: &str, src: &str, load: &Loader) -> Result<Model, SpecError> {
    let name = Path::new(file).file_stem().and_then(|s| s.to_str()).unwrap_or("spec").to_string();
    let valid_ident = name.chars().next().is_some_and(|c| c.is_ascii_lowercase())
        && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    if !valid_ident {
        return Err(SpecError {
            file: file.into(),
            line: 0,
            entity: "spec".into(),
            kind: ErrorKind::Invalid(format!(
                "file stem `{name}` must be a lower-case Rust identifier (it names the generated module)"
            )),
        });
    }
    let parsed = spec::parse(file, src)?;
    let model = match &parsed.extends {
        None => {
            let hash = Sha256::digest(src.as_bytes()).iter().map(|b| format!("{b:02x}")).collect::<String>();
            resolve::resolve(&resolve::Source { file, text: src, extension: None }, &name, hash, &parsed)?
        }
        Some(extends) => {
            let lines = spec::Lines::new(src);
            let (base_file, base_src) = load(extends.get_ref()).map_err(|why| SpecError {
                file: file.into(),
                line: lines.line(extends.span().start),
                entity: "spec".into(),
                kind: ErrorKind::Invalid(format!("extends `{}`: {why}", extends.get_ref())),
            })?;
            let base = spec::parse(&base_file, &base_src)?;
            // The extending text parsed again behind as many spaces as the extended
            // text and a newline take, so that every span is one of the joined text.
            let start = base_src.len() + 1;
            let ext = spec::parse(file, &format!("{}{src}", " ".repeat(start)))?;
            let joined = format!("{base_src}\n{src}");
            let merged = spec::merge(file, src, start, base, ext)?;
            let hash = Sha256::digest(joined.as_bytes()).iter().map(|b| format!("{b:02x}")).collect::<String>();
            let source = resolve::Source { file: &base_file, text: &joined, extension: Some((file, start)) };
            resolve::resolve(&source, &name, hash, &merged)?
        }
    };
    for cfg in &model.configurations {
        if syn::parse_str::<syn::Ident>(&cfg.name).is_err() || cfg.name == "parametric" {
            return Err(SpecError {
                file: file.into(),
                line: 0,
                entity: format!("configuration \"{}\"", cfg.name),
                kind: ErrorKind::Invalid("configuration names must be Rust identifiers other than `parametric`".into()),
            });
        }
    }
    Ok(model)
}

/// All phases: spec text to formatted Rust source, with a summary per variant.
pub fn generate(file: &str, src: &str) -> Result<(String, Vec<VariantSummary>), CodegenError> {
    let model = compile(file, src)?;
    emit::generate(&model)
}

/// Compiles the spec at `path` (named `display` in errors and headers) into
/// `out_dir/<stem>.rs`, written to a temporary file and renamed, so no partial
/// output is ever left behind.
pub fn generate_file(path: &Path, display: &str, out_dir: &Path) -> Result<(Model, Vec<VariantSummary>), CodegenError> {
    let io = |p: &Path, e: std::io::Error| CodegenError::Io { path: p.display().to_string(), message: e.to_string() };
    let src = std::fs::read_to_string(path).map_err(|e| io(path, e))?;
    // An extended spec is read beside this one and named as this one is (its directory).
    let load = |other: &str| -> Result<(String, String), String> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let text =
            std::fs::read_to_string(dir.join(other)).map_err(|e| format!("{}: {e}", dir.join(other).display()))?;
        let shown =
            Path::new(display).parent().map_or_else(|| other.to_string(), |d| d.join(other).display().to_string());
        Ok((shown, text))
    };
    let model = compile_with(display, &src, &load)?;
    let (code, summaries) = emit::generate(&model)?;
    let target = out_dir.join(format!("{}.rs", model.name));
    let tmp = out_dir.join(format!(".{}.rs.tmp", model.name));
    std::fs::write(&tmp, &code).map_err(|e| io(&tmp, e))?;
    std::fs::rename(&tmp, &target).map_err(|e| io(&target, e))?;
    Ok((model, summaries))
}
