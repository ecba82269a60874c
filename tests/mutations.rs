//! Property test: mutated built-in scenario and study files and mutated shards
//! (through the `knuckle` command) and mutated spec files (through the generator's
//! parser and validator) never panic. A scenario run or a sweep ends with status 0 or
//! 2, and on 2 with a `file:line:` message and nothing written (on 0 a sweep's figure
//! is a whole SVG); a merge of mutated shards is refused or gives the very CSV of the
//! unmutated sweep; a spec is compiled or rejected with a `file:line:` message.
//! The mutations come from a fixed-seed generator, so a failure repeats.

use std::process::Command;

/// xorshift64*: small, fixed-seed, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

const VALUES: &[&str] = &[
    "",
    "-1",
    "0",
    "1e300",
    "-1e300",
    "nan",
    "inf",
    "\"x\"",
    "[",
    "]",
    "{",
    "1.5",
    "-0.0",
    "\"lower-upper-stop\"",
    "\"track\"",
    "\"joystick\"",
    "true",
    "[1, 2]",
    "1e-300",
    "360.5",
    "\"../x\"",
    "\"\"",
];

/// One mutation of `text`: a value replaced, a line deleted, duplicated or swapped, a
/// key renamed, or junk inserted.
fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let i = rng.below(lines.len());
    match rng.below(6) {
        0 => {
            if let Some((key, _)) = lines[i].split_once('=') {
                lines[i] = format!("{key}= {}", VALUES[rng.below(VALUES.len())]);
            }
        }
        1 => {
            lines.remove(i);
        }
        2 => {
            let l = lines[i].clone();
            lines.insert(i, l);
        }
        3 => {
            let j = rng.below(lines.len());
            lines.swap(i, j);
        }
        4 => {
            if let Some((key, value)) = lines[i].split_once('=') {
                lines[i] = format!("{}x ={value}", key.trim_end());
            }
        }
        _ => lines.insert(i, VALUES[rng.below(VALUES.len())].to_string()),
    }
    lines.join("\n") + "\n"
}

/// Case `case`: `text` mutated once or twice, written to `dir/case-N.toml`.
fn mutated_case(dir: &std::path::Path, text: &str, rng: &mut Rng, case: usize) -> (std::path::PathBuf, String) {
    let mut mutated = mutate(text, rng);
    if rng.below(3) == 0 {
        mutated = mutate(&mutated, rng);
    }
    let path = dir.join(format!("case-{case}.toml"));
    std::fs::write(&path, &mutated).unwrap();
    (path, mutated)
}

/// Whether `err` is `error: PATH:LINE: ...` with a line of at least 1 (asserted when it
/// names the path at all).
fn located_at_a_line(err: &str, path: &std::path::Path, case: usize) -> bool {
    let prefix = format!("error: {}:", path.display());
    let Some(rest) = err.strip_prefix(&prefix) else { return false };
    let line: Option<usize> = rest.split(':').next().and_then(|l| l.parse().ok());
    assert!(line.is_some_and(|l| l >= 1), "case {case}: no line in {err}");
    true
}

#[test]
fn mutated_scenario_files_end_in_0_or_a_located_error() {
    let tmp = tempfile::Builder::new().prefix("knuckle-mutations").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut ok, mut rejected) = (0, 0);
    for case in 0..120 {
        let (file, text) = knuckle::scenario::BUILT_IN[case % knuckle::scenario::BUILT_IN.len()];
        let (path, mutated) = mutated_case(&dir, text, &mut rng, case);
        let out = dir.join(format!("out-{case}"));
        let o = Command::new(env!("CARGO_BIN_EXE_knuckle"))
            .args(["simulate", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--output-interval", "0.05"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "case {case} ({file}) panicked:\n{mutated}\n{err}");
        match o.status.code() {
            Some(0) => ok += 1,
            Some(2) => {
                rejected += 1;
                let located = located_at_a_line(&err, &path, case);
                let argument = err.starts_with("error: command line:");
                assert!(
                    located || argument || err.contains("stalled") || err.contains("diverged"),
                    "case {case}: {err}\n{mutated}"
                );
                assert!(
                    !out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(),
                    "case {case}: wrote {out:?}"
                );
            }
            other => panic!("case {case} ({file}): status {other:?}\n{err}\n{mutated}"),
        }
    }
    eprintln!("mutated scenarios: {ok} ran, {rejected} rejected");
    assert!(ok > 10 && rejected > 10, "both outcomes occur: {ok} ran, {rejected} rejected");
}

#[test]
fn mutated_spec_files_compile_or_are_rejected_at_a_line() {
    let file = "kinematics-spec/knuckle_boom.toml";
    let text = std::fs::read_to_string(format!("{}/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let mut rng = Rng(0xD1B5_4A32_D192_ED03);
    let (mut ok, mut rejected) = (0, 0);
    for case in 0..300 {
        let mutated = mutate(&text, &mut rng);
        // Phases 1-2 only (parse, resolve, validate): no Symbolica here.
        // The error text, or None if it compiled.
        let compiled =
            std::panic::catch_unwind(|| knuckle_codegen::compile(file, &mutated).err().map(|e| e.to_string()));
        match compiled {
            Err(_) => panic!("case {case} panicked:\n{mutated}"),
            Ok(None) => ok += 1,
            Ok(Some(text)) => {
                rejected += 1;
                assert!(text.starts_with(&format!("{file}:")), "case {case}: {text}");
            }
        }
    }
    eprintln!("mutated specs: {ok} compiled, {rejected} rejected");
    assert!(rejected > 50, "{rejected} rejected");
}

#[test]
fn mutated_study_files_end_in_0_or_a_located_error() {
    let tmp = tempfile::Builder::new().prefix("knuckle-study-mutations").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = Rng(0x2545_F491_4F6C_DD1D);
    let (mut ok, mut rejected) = (0, 0);
    for case in 0..100 {
        let (file, text) = knuckle::study::BUILT_IN[case % knuckle::study::BUILT_IN.len()];
        let (path, mutated) = mutated_case(&dir, text, &mut rng, case);
        let out = dir.join(format!("out-{case}"));
        // A bound on the points keeps each case short; its refusal is a located error too.
        let o = Command::new(env!("CARGO_BIN_EXE_knuckle"))
            .args(["sweep", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--max-points", "50000"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "case {case} ({file}) panicked:\n{mutated}\n{err}");
        match o.status.code() {
            Some(0) => {
                ok += 1;
                for e in std::fs::read_dir(&out).unwrap() {
                    let p = e.unwrap().path();
                    if p.extension().is_some_and(|x| x == "svg") {
                        let svg = std::fs::read_to_string(&p).unwrap();
                        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "case {case}: {p:?}");
                        assert!(
                            !svg.contains("NaN") && !svg.contains("inf"),
                            "case {case}: a non-finite coordinate in {p:?}"
                        );
                    }
                }
            }
            Some(2) => {
                rejected += 1;
                assert!(located_at_a_line(&err, &path, case), "case {case}: {err}\n{mutated}");
                assert!(!out.exists(), "case {case}: wrote {out:?}");
            }
            other => panic!("case {case} ({file}): status {other:?}\n{err}\n{mutated}"),
        }
    }
    eprintln!("mutated studies: {ok} ran, {rejected} rejected");
    assert!(ok > 10 && rejected > 10, "both outcomes occur: {ok} ran, {rejected} rejected");
}

#[test]
fn mutated_shards_are_refused_or_merge_to_the_unmutated_csv() {
    let knuckle = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_knuckle")).args(args).output().unwrap();
    let tmp = tempfile::Builder::new().prefix("knuckle-merge-mutations").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let (good, single) = (dir.join("good"), dir.join("single"));
    for k in 1..=3 {
        let o =
            knuckle(&["sweep", "fig-5.28", "--shard", &format!("{k}/3"), "--out", good.to_str().unwrap(), "--quiet"]);
        assert!(o.status.success());
    }
    assert!(knuckle(&["sweep", "fig-5.28", "--out", single.to_str().unwrap(), "--quiet"]).status.success());
    let expected = std::fs::read(single.join("fig-5.28.csv")).unwrap();
    let mut files: Vec<_> = std::fs::read_dir(&good).unwrap().map(|e| e.unwrap().file_name()).collect();
    files.sort();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ 0xFFFF);
    let (mut merged, mut rejected) = (0, 0);
    for case in 0..60 {
        let shards = dir.join(format!("case-{case}"));
        std::fs::create_dir_all(&shards).unwrap();
        for f in &files {
            std::fs::copy(good.join(f), shards.join(f)).unwrap();
        }
        let victim = shards.join(&files[rng.below(files.len())]);
        let text = std::fs::read_to_string(&victim).unwrap();
        let damaged = match rng.below(3) {
            0 => String::from_utf8_lossy(&text.as_bytes()[..rng.below(text.len())]).into_owned(),
            1 => mutate(&text, &mut rng),
            _ => {
                let mut bytes = text.into_bytes();
                let i = rng.below(bytes.len());
                bytes[i] = b",0.5x\n\"{"[rng.below(7)];
                String::from_utf8_lossy(&bytes).into_owned()
            }
        };
        std::fs::write(&victim, &damaged).unwrap();
        let out = dir.join(format!("out-{case}"));
        let o = knuckle(&["sweep", "merge", out.to_str().unwrap(), shards.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "case {case} panicked: {err}");
        match o.status.code() {
            Some(0) => {
                merged += 1;
                assert_eq!(std::fs::read(out.join("fig-5.28.csv")).unwrap(), expected, "case {case}: {victim:?}");
            }
            Some(2) => {
                rejected += 1;
                assert!(err.starts_with("error: ") && !out.exists(), "case {case}: {err}");
            }
            other => panic!("case {case}: status {other:?}: {err}"),
        }
    }
    eprintln!("mutated shards: {merged} merged, {rejected} refused");
    assert!(rejected > 40, "{rejected} refused");
}
