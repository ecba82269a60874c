//! The generator runs Symbolica, which without a licence key allows one thread: this
//! test has no harness (`harness = false`) and runs on the process's main thread.

fn main() {
    generation_is_deterministic_and_folds_exact_zeros();
    println!("test generation_is_deterministic_and_folds_exact_zeros ... ok");
}

fn generation_is_deterministic_and_folds_exact_zeros() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../kinematics-spec");
    for spec in ["knuckle_boom.toml", "stiff_boom.toml"] {
        let src = std::fs::read_to_string(root.join(spec)).unwrap();
        let file = format!("kinematics-spec/{spec}");
        let (a, summaries) = knuckle_codegen::generate(&file, &src).unwrap();
        let (b, _) = knuckle_codegen::generate(&file, &src).unwrap();
        assert!(a == b, "{spec}: two generations differ");
        syn::parse_file(&a).expect("generated code parses");
        // ∂B/∂θ1 vanishes exactly (B does not depend on the slew angle), and so do
        // the slew column of the link gradients: all must be folded away.
        for s in &summaries {
            let n = if spec.starts_with("knuckle") { 3 } else { 2 };
            assert!(s.zero_outputs >= n * (n + 1) / 2, "{spec} {}: only {} zero outputs", s.module, s.zero_outputs);
            assert!(s.ops.additions + s.ops.multiplications > 0);
        }
        // A changed value changes the output, and the header names the new hash.
        let changed = src.replacen("g = 9.81", "g = 9.82", 1);
        let (c, _) = knuckle_codegen::generate(&file, &changed).unwrap();
        assert_ne!(a.lines().next(), c.lines().next(), "{spec}: header must carry the spec hash");
    }
}
