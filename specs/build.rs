//! Compiles every spec in `kinematics-spec/` (at the workspace root) into Rust in
//! `OUT_DIR` (see knuckle-codegen), and registers each with the run time
//! (`knuckle_kinematics::registry`). Symbolica runs here, on this thread only.

use std::path::Path;
use std::time::Instant;

fn main() {
    let out_dir = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    // Read from the workspace root, and named from there in errors and generated headers.
    let root = Path::new("..");
    let spec_dir = root.join("kinematics-spec");
    println!("cargo:rerun-if-changed={}", spec_dir.display());
    println!("cargo:rerun-if-changed=build.rs");
    // The generator is a build-dependency, so cargo rebuilds and reruns this script when
    // it changes; named here as well so that the dependency is explicit.
    println!("cargo:rerun-if-changed=../codegen/src");
    let mut specs: Vec<_> = std::fs::read_dir(&spec_dir)
        .expect("kinematics-spec/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    // Symbolica orders a sum's terms by when their symbols were first made in the
    // process, so a spec's code depends on the specs generated before it: the specs that
    // extend another come after the others, so that adding one leaves the others' code
    // as it was. Within each group, by name.
    let extends = |p: &std::path::PathBuf| {
        std::fs::read_to_string(p).is_ok_and(|t| t.lines().any(|l| l.trim_start().starts_with("extends")))
    };
    specs.sort_by_key(|p| (extends(p), p.clone()));
    let mut modules = String::new();
    let mut names = Vec::new();
    let mut report = String::new();
    for path in &specs {
        println!("cargo:rerun-if-changed={}", path.display());
        let display = path.strip_prefix(root).unwrap_or(path).display().to_string();
        let start = Instant::now();
        match knuckle_codegen::generate_file(path, &display, Path::new(&out_dir)) {
            Ok((model, summaries)) => {
                let name = model.name.clone();
                let ms = start.elapsed().as_secs_f64() * 1e3;
                report.push_str(&format!("{display}: derived and emitted in {ms:.0} ms\n"));
                for s in &summaries {
                    report.push_str(&format!(
                        "  {}: derive {:.2} s, optimise and emit {:.2} s; {} operations, {} of {} outputs exactly zero\n",
                        s.module,
                        s.derive_seconds,
                        s.optimize_seconds,
                        s.ops.additions + s.ops.multiplications + s.ops.inversions + s.ops.function_calls,
                        s.zero_outputs,
                        s.outputs
                    ));
                }
                for s in &summaries {
                    if let Some(m) = &s.mass_matrix_ops {
                        report.push_str(&format!(
                            "  {}: mass_matrix_and_derivatives {} operations\n",
                            s.module,
                            m.additions + m.multiplications + m.inversions + m.function_calls
                        ));
                    }
                }
                for s in &summaries {
                    report.push_str(&format!("  {} derivation profile [s, cumulative]: {:?}\n", s.module, s.profile));
                }
                // The spec's text as its SHA-256 is taken (with `extends`, the extended
                // file's, a newline and its own) and each coordinate's unit.
                let file = |p: &Path| format!("spec_file!({:?})", p.file_name().unwrap().to_string_lossy());
                let source = match &model.extends {
                    Some(base) => format!("concat!({}, \"\\n\", {})", file(Path::new(base)), file(path)),
                    None => file(path),
                };
                let units: Vec<&str> = model
                    .coordinates
                    .iter()
                    .map(|c| match c.kind {
                        knuckle_codegen::model::CoordinateKind::Rotation => "rad",
                        knuckle_codegen::model::CoordinateKind::Translation => "m",
                    })
                    .collect();
                names.push((name.clone(), format!("{source}, &{units:?}")));
                modules.push_str(&format!(
                    "#[doc = \"Generated from `{display}`.\"]\npub mod {name} {{\n    include!(concat!(env!(\"OUT_DIR\"), \"/{name}.rs\"));\n}}\n"
                ));
            }
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        }
    }
    let registrations: String = names
        .iter()
        .map(|(n, source)| {
            format!(
                "#[::knuckle_kinematics::registry::linkme::distributed_slice(::knuckle_kinematics::registry::SPECS)]\n\
                 #[linkme(crate = ::knuckle_kinematics::registry::linkme)]\n\
                 static REGISTERED_{}: ::knuckle_kinematics::registry::SpecEntry = spec_entry!({n}, {source});\n",
                n.to_uppercase()
            )
        })
        .collect();
    let sources: String = names
        .iter()
        .map(|(n, _)| format!("    (\"{n}.rs\", include_str!(concat!(env!(\"OUT_DIR\"), \"/{n}.rs\"))),\n"))
        .collect();
    let names: Vec<&String> = names.iter().map(|(n, _)| n).collect();
    modules.push_str(&format!(
        "/// Names of the generated specs.\npub const NAMES: &[&str] = &{names:?};\n\
         /// The generated file of each spec (name, text), as the snapshot test compares them.\n\
         pub const SOURCES: &[(&str, &str)] = &[\n{sources}];\n{registrations}"
    ));
    write_atomically(&Path::new(&out_dir).join("codegen-report.txt"), &report);
    write_atomically(&Path::new(&out_dir).join("specs.rs"), &modules);
}

/// Writes `text` to a temporary file beside `path`, then renames it into place.
fn write_atomically(path: &Path, text: &str) {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).unwrap_or_else(|e| panic!("write {}: {e}", tmp.display()));
    std::fs::rename(&tmp, path).unwrap_or_else(|e| panic!("rename {}: {e}", path.display()));
}
