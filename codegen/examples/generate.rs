//! Generates one spec file outside the build: `cargo run --release -p knuckle-codegen
//! --example generate -- SPEC.toml OUT_DIR`, writing `OUT_DIR/<stem>.rs` and printing
//! each variant's derivation and emission times and operation counts. With
//! `KNUCKLE_CODEGEN_TRACE=1` each derivation step is printed as it ends. Symbolica runs
//! here, on this thread only: never beside a build of knuckle.

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [spec, out] = args.as_slice() else {
        eprintln!("usage: generate SPEC.toml OUT_DIR");
        std::process::exit(2);
    };
    let start = std::time::Instant::now();
    match knuckle_codegen::generate_file(std::path::Path::new(spec), spec, std::path::Path::new(out)) {
        Ok((model, summaries)) => {
            println!("{spec}: {} generated in {:.1} s", model.name, start.elapsed().as_secs_f64());
            for s in &summaries {
                let ops = s.ops.additions + s.ops.multiplications + s.ops.inversions + s.ops.function_calls;
                println!(
                    "  {}: derive {:.2} s, optimise and emit {:.2} s; {ops} operations, {} of {} outputs exactly zero",
                    s.module, s.derive_seconds, s.optimize_seconds, s.zero_outputs, s.outputs
                );
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
