//! The surfaces a hostile user found (issue 27), one test per point: the Slurm script
//! carries no injected command, no output path is anything but a regular file or a new
//! path, study sizes are checked and bounded, `sweep merge` refuses damaged or foreign
//! shards, a run's output is budgeted, every number takes one validation path, a tiny
//! duration does not panic, a full standard error still exits 2, messages name what
//! they mean, a signal does not split a run's files, and a failed `--emit-sbatch`
//! leaves nothing behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn knuckle() -> Command {
    Command::new(env!("CARGO_BIN_EXE_knuckle"))
}

fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("knuckle-{tag}-")).tempdir().unwrap()
}

fn run(args: &[&str]) -> Output {
    knuckle().args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts exit status 2, no panic, and a message containing every one of `parts`.
fn refused(o: &Output, parts: &[&str]) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "expected a refusal: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for p in parts {
        assert!(err.contains(p), "expected `{p}` in: {err}");
    }
    err
}

fn built_in_text(dir: &str, name: &str) -> String {
    std::fs::read_to_string(format!("{}/{dir}/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

// 1 and 11: the Slurm script.

/// A stand-in `sbatch` (first on PATH) that records its arguments, one per line, and
/// for `--wrap` writes the command into `wrap.sh` next to its log.
fn stand_in_sbatch(dir: &Path) -> PathBuf {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let log = dir.join("sbatch.log");
    let script = format!(
        "#!/bin/bash\nfor a in \"$@\"; do printf '%s\\n' \"$a\" >> '{}'; done\n\
         while [ $# -gt 0 ]; do if [ \"$1\" = --wrap ]; then printf '%s\\n' \"$2\" > '{}'; fi; shift; done\necho 4242\n",
        log.display(),
        dir.join("wrap.sh").display()
    );
    let path = bin.join("sbatch");
    std::fs::write(&path, script).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
    bin
}

#[test]
fn the_slurm_script_carries_no_injected_command_and_runs_under_a_stand_in_sbatch() {
    let tmp = temp_dir("sbatch");
    let dir = tmp.path().to_path_buf();
    let base = built_in_text("studies", "fig-5.28");
    // A name that would run `touch` if it reached the shell unquoted: refused, and the
    // refusal leaves no OUT/slurm behind.
    let hostile = dir.join("hostile.toml");
    std::fs::write(&hostile, base.replace("name = \"fig-5.28\"", "name = \"x$(touch PWNED)\"")).unwrap();
    let out = dir.join("out-hostile");
    let o = run(&["sweep", s(&hostile), "--emit-sbatch", s(&dir.join("h.sbatch")), "--out", s(&out)]);
    refused(&o, &["the study's name", "#SBATCH"]);
    assert!(!out.exists(), "a failed --emit-sbatch leaves no {out:?}");
    assert!(!dir.join("h.sbatch").exists());
    // A study file in a folder whose name is a command substitution, a quote and a
    // space: every shell word of the script is quoted, so the jobs read that file.
    let odd = dir.join("a $(touch PWNED) 'b");
    std::fs::create_dir_all(&odd).unwrap();
    let study = odd.join("study.toml");
    std::fs::write(&study, base.replace("name = \"fig-5.28\"", "name = \"odd\"")).unwrap();
    let out = dir.join("out");
    let script = dir.join("odd $(touch PWNED).sbatch");
    let o =
        // --name reaches every task: the shards and their merge carry it.
        run(&[
            "sweep", s(&study), "--emit-sbatch", s(&script), "--shards", "3", "--out", s(&out), "--set", "h=0.45", "--name",
            "odd",
        ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.lines().all(|l| l.len() < 400), "short lines whatever the shard count:\n{text}");
    let bin = stand_in_sbatch(&dir);
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    for task in 1..=3 {
        let o = Command::new("bash")
            .arg(&script)
            .env("PATH", &path)
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_ARRAY_JOB_ID", "77")
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "task {task}: {}", stderr(&o));
    }
    let submitted = std::fs::read_to_string(dir.join("sbatch.log")).unwrap();
    assert!(submitted.contains("--dependency=afterok:77"), "{submitted}");
    assert_eq!(std::fs::read_to_string(out.join("slurm/merge.jobid")).unwrap().trim(), "4242");
    // The merge job's command, as sbatch --wrap hands it to sh.
    let o = Command::new("sh").arg(dir.join("wrap.sh")).current_dir(&dir).output().unwrap();
    assert!(o.status.success(), "merge: {}", stderr(&o));
    let single = dir.join("single");
    let o = run(&["sweep", s(&study), "--out", s(&single), "--set", "h=0.45", "--name", "odd", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("odd.csv")).unwrap(), std::fs::read(single.join("odd.csv")).unwrap());
    // Nothing ran that the names carried, here or in the study's folder.
    for d in [&dir, &odd, &out] {
        assert!(!d.join("PWNED").exists(), "an injected command ran in {d:?}");
    }
    // A newline in a path would start a line of its own: refused.
    let o = run(&["sweep", "fig-5.28", "--emit-sbatch", s(&dir.join("new\nline.sbatch")), "--out", s(&dir.join("o2"))]);
    refused(&o, &["control character"]);
    assert!(!dir.join("o2").exists());
    // More shards than points: refused, not a script whose merge cannot be submitted.
    let o =
        run(&["sweep", "fig-5.28", "--emit-sbatch", s(&dir.join("x.sbatch")), "--shards", "5000", "--out", s(&out)]);
    refused(&o, &["--shards 5000", "624 points"]);
    // 5000 shards of a study of 22 022 points: the merge job's command names one
    // directory, whatever the count (it named every shard's before, past the kernel's
    // limit on an argument list).
    let big = dir.join("big.sbatch");
    let out = dir.join("big");
    let o = run(&["sweep", "workspace", "--emit-sbatch", s(&big), "--shards", "5000", "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&big).unwrap();
    assert!(text.len() < 2000 && text.contains("#SBATCH --array=1-5000"), "{text}");
    let o = Command::new("bash")
        .arg(&big)
        .env("PATH", &path)
        .env("SLURM_ARRAY_TASK_ID", "5000")
        .env("SLURM_ARRAY_JOB_ID", "78")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("shards/workspace.shard-5000-of-5000.csv").is_file());
    assert!(out.join("shards/workspace.shard-5000-of-5000.json").is_file());
}

// 2: output paths.

fn is_fifo(p: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_fifo())
}

#[test]
fn only_regular_files_and_new_paths_are_written() {
    let tmp = temp_dir("paths");
    let dir = tmp.path().to_path_buf();
    let fifo = dir.join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let o = run(&["fmu", "--out", s(&fifo)]);
    refused(&o, &["is a FIFO", "regular files"]);
    assert!(is_fifo(&fifo), "the FIFO is still there");
    let o = run(&["sweep", "fig-5.28", "--emit-sbatch", s(&fifo), "--out", s(&dir.join("o"))]);
    refused(&o, &["is a FIFO"]);
    assert!(is_fifo(&fifo) && !dir.join("o").exists());
    // A character device (made as root, as CI runs; elsewhere the FIFO stands in).
    let device = dir.join("fakenull");
    let root = Command::new("mknod").arg(&device).args(["c", "1", "3"]).status().is_ok_and(|s| s.success());
    if root {
        let o = run(&["fmu", "--out", s(&device)]);
        refused(&o, &["is a character device"]);
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(&device).unwrap().file_type().is_char_device());
    }
    // A symbolic link loop, and a link out of the output directory: refused, untouched.
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink("lab-test-1.csv", out.join("lab-test-1.csv")).unwrap();
    let o = run(&["simulate", "lab-test-1", "--out", s(&out)]);
    refused(&o, &["lab-test-1.csv", "is a symbolic link"]);
    let elsewhere = dir.join("precious.txt");
    std::fs::write(&elsewhere, "keep me").unwrap();
    std::fs::remove_file(out.join("lab-test-1.csv")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("lab-test-1.svg")).unwrap();
    let o = run(&["simulate", "lab-test-1", "--out", s(&out)]);
    refused(&o, &["lab-test-1.svg", "is a symbolic link"]);
    assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "keep me");
    assert!(std::fs::symlink_metadata(out.join("lab-test-1.svg")).unwrap().file_type().is_symlink());
    assert!(!out.join("lab-test-1.csv").exists(), "nothing written beside the refused path");
    // The sweep's and the merge's outputs take the same check.
    std::os::unix::fs::symlink(&elsewhere, out.join("fig-5.28.csv")).unwrap();
    let o = run(&["sweep", "fig-5.28", "--out", s(&out), "--quiet"]);
    refused(&o, &["fig-5.28.csv", "is a symbolic link"]);
    let shards = dir.join("shards");
    for k in 1..=2 {
        let o = run(&["sweep", "fig-5.28", "--shard", &format!("{k}/2"), "--out", s(&shards), "--quiet"]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = run(&["sweep", "merge", s(&out), s(&shards)]);
    refused(&o, &["fig-5.28.csv", "is a symbolic link"]);
    assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "keep me");
    // A regular file is replaced, as before.
    std::fs::remove_file(out.join("fig-5.28.csv")).unwrap();
    std::fs::write(out.join("fig-5.28.csv"), "old").unwrap();
    let o = run(&["sweep", "merge", s(&out), s(&shards)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(out.join("fig-5.28.csv")).unwrap().starts_with("point,"));
}

// 3: study sizes.

fn study_with(dir: &Path, name: &str, base: &str, extra: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, format!("{base}\n{extra}")).unwrap();
    path
}

fn vary_tables(parameters: &[&str], count: u64) -> String {
    parameters
        .iter()
        .map(|p| format!("[[vary]]\nparameter = \"{p}\"\nfrom = 0.5\nstep = 1e-7\ncount = {count}\n"))
        .collect()
}

#[test]
fn study_sizes_are_counted_without_overflow_and_bounded() {
    let tmp = temp_dir("size");
    let dir = tmp.path().to_path_buf();
    let static_base = built_in_text("studies", "fig-5.28");
    // Four tables of 65 536 values: 2^64 grid points, which wrapped to 0.
    let four = vary_tables(&["h", "w", "L1", "L2"], 65_536);
    let path = study_with(&dir, "wrap", &static_base, &four);
    let o = run(&["sweep", s(&path), "--out", s(&dir.join("o")), "--quiet"]);
    refused(&o, &["more than 2^64", "--max-points"]);
    assert!(!dir.join("o").exists(), "no header-only CSV");
    // The same in a scenario study (a division by zero before).
    let scenario_base = built_in_text("studies", "drive-sizing").split("[[vary]]").next().unwrap().to_string();
    let path = study_with(&dir, "wrap-scenario", &scenario_base, &vary_tables(&["LAGR", "C_Limit", "K", "Ti"], 65_536));
    refused(&run(&["sweep", s(&path), "--out", s(&dir.join("o")), "--quiet"]), &["more than 2^64"]);
    // 10^9 points: refused at once, before anything is allocated.
    let path = study_with(&dir, "billion", &static_base, &vary_tables(&["h", "w", "L1"], 1000));
    let start = std::time::Instant::now();
    let o = run(&["sweep", s(&path), "--out", s(&dir.join("o")), "--quiet"]);
    let err = refused(&o, &["624000000000 points", "limit of 1000000"]);
    assert!(start.elapsed().as_secs() < 30, "refused before the grid is made: {err}");
    // The limit is the user's: lowered, it refuses a built-in study too.
    refused(
        &run(&["sweep", "fig-5.28", "--max-points", "100", "--out", s(&dir.join("o"))]),
        &["624 points", "--max-points 100"],
    );
    // Shard counts past the points, or past usize: refused, no panic.
    for shard in ["1/1000000000", "1/18446744073709551615", "18446744073709551615/18446744073709551615"] {
        refused(&run(&["sweep", "fig-5.28", "--shard", shard, "--out", s(&dir.join("o"))]), &["--shard"]);
    }
    for shards in ["1e9", "18446744073709551616"] {
        let o = run(&["sweep", "fig-5.28", "--emit-sbatch", s(&dir.join("x.sbatch")), "--shards", shards]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
    assert!(!dir.join("o").exists());
}

// 4: merges.

/// The shards of fig-5.28 (four, with `sets`) in `dir`, named `fig-5.28` whatever the
/// sets (`--name`), as a foreign shard would be that was given the same name.
fn make_shards(dir: &Path, sets: &[&str]) {
    for k in 1..=4 {
        let shard = format!("{k}/4");
        let mut args = vec!["sweep", "fig-5.28", "--shard", &shard, "--name", "fig-5.28", "--out", s(dir), "--quiet"];
        args.extend(sets.iter().flat_map(|v| ["--set", v]));
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
}

/// Rewrites shard `k`'s CSV with `edit` and its manifest's SHA-256 to match, as a
/// consistent but damaged shard would be.
fn damage(dir: &Path, k: usize, edit: impl Fn(&str) -> String) {
    let csv = dir.join(format!("fig-5.28.shard-{k}-of-4.csv"));
    let text = edit(&std::fs::read_to_string(&csv).unwrap());
    std::fs::write(&csv, &text).unwrap();
    let json = csv.with_extension("json");
    let mut manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    manifest["csv_sha256"] = knuckle::io::sha256_hex(text.as_bytes()).into();
    std::fs::write(&json, manifest.to_string()).unwrap();
}

fn fresh(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

#[test]
fn merge_refuses_damaged_and_foreign_shards() {
    let tmp = temp_dir("merge");
    let dir = tmp.path().to_path_buf();
    let good = dir.join("good");
    make_shards(&good, &[]);
    let single = dir.join("single");
    assert!(run(&["sweep", "fig-5.28", "--out", s(&single), "--quiet"]).status.success());
    let out = dir.join("out");
    let o = run(&["sweep", "merge", s(&out), s(&good)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("fig-5.28.csv")).unwrap(), std::fs::read(single.join("fig-5.28.csv")).unwrap());
    let bad = dir.join("bad");
    let merged = |what: &str, parts: &[&str]| {
        std::fs::remove_dir_all(&out).unwrap();
        let o = run(&["sweep", "merge", s(&out), s(&bad)]);
        let err = refused(&o, parts);
        assert!(!out.exists(), "{what}: nothing written ({err})");
    };
    // Cut to its header: its SHA-256 no longer matches; with a matching one, its rows
    // are fewer than its points.
    std::fs::create_dir_all(&out).unwrap();
    fresh(&good, &bad);
    let cut = bad.join("fig-5.28.shard-2-of-4.csv");
    let header = std::fs::read_to_string(&cut).unwrap().lines().next().unwrap().to_string();
    std::fs::write(&cut, format!("{header}\n")).unwrap();
    merged("cut", &["shard-2-of-4.csv", "SHA-256"]);
    std::fs::create_dir_all(&out).unwrap();
    fresh(&good, &bad);
    damage(&bad, 2, |t| t.lines().next().unwrap().to_string() + "\n");
    merged("cut, consistent", &["shard-2-of-4.csv", "rows"]);
    // A row of garbage, and a row with a field too many.
    for (what, edit, part) in [
        ("garbage", (|t: &str| t.replacen("\n", "\ngarbage,1,2\n", 1)) as fn(&str) -> String, "fields"),
        ("extra field", |t: &str| t.replacen("\"ok\"\n", "\"ok\",1\n", 1), "fields"),
        (
            "not a number",
            |t: &str| {
                let mut lines: Vec<String> = t.lines().map(String::from).collect();
                let fields: Vec<&str> = lines[1].split(',').collect();
                let mut f: Vec<String> = fields.iter().map(|x| x.to_string()).collect();
                f[5] = "12abc".into();
                lines[1] = f.join(",");
                lines.join("\n") + "\n"
            },
            "is not a number",
        ),
    ] {
        std::fs::create_dir_all(&out).unwrap();
        fresh(&good, &bad);
        damage(&bad, 3, edit);
        merged(what, &["shard-3-of-4.csv", part]);
    }
    // A shard of the same study made with another --set.
    std::fs::create_dir_all(&out).unwrap();
    let other = dir.join("other");
    make_shards(&other, &["h=0.45"]);
    fresh(&good, &bad);
    std::fs::copy(other.join("fig-5.28.shard-4-of-4.csv"), bad.join("fig-5.28.shard-4-of-4.csv")).unwrap();
    std::fs::copy(other.join("fig-5.28.shard-4-of-4.json"), bad.join("fig-5.28.shard-4-of-4.json")).unwrap();
    merged("other --set", &["shards of different sweeps", "the options"]);
    // A shard computed with another spec (its manifest's spec SHA-256 differs).
    std::fs::create_dir_all(&out).unwrap();
    fresh(&good, &bad);
    let json = bad.join("fig-5.28.shard-3-of-4.json");
    let mut manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(manifest["spec"]["sha256"], knuckle::specs::knuckle_boom::SPEC.sha256, "the spec it was computed with");
    manifest["spec"]["sha256"] = "0".repeat(64).into();
    std::fs::write(&json, manifest.to_string()).unwrap();
    merged("other spec", &["shards of different sweeps", "the kinematics spec"]);
    // A shard without its manifest.
    std::fs::create_dir_all(&out).unwrap();
    fresh(&good, &bad);
    std::fs::remove_file(bad.join("fig-5.28.shard-1-of-4.json")).unwrap();
    merged("no manifest", &["shard-1-of-4.csv", "manifest"]);
}

// 5: output volume.

#[test]
fn output_is_budgeted_and_an_interval_of_too_many_rows_refused() {
    let tmp = temp_dir("budget");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    // Lab test 1 lasts 15 s: every µs is 15 million rows.
    let o = run(&["simulate", "lab-test-1", "--output-interval", "1e-6", "--out", s(&out)]);
    refused(&o, &["--output-interval 1e-6", "rows", "--max-rows 2000000"]);
    assert!(!out.exists());
    let o = run(&["simulate", "lab-test-1", "--output-interval", "1e-9", "--out", s(&out)]);
    refused(&o, &["--output-interval 1e-9", "makes 1.5000000001e10 rows"]);
    let scenario = dir.join("tiny-interval.toml");
    std::fs::write(
        &scenario,
        built_in_text("scenarios", "lab-test-1").replace("duration_s", "output_interval_s = 1e-12\nduration_s"),
    )
    .unwrap();
    refused(
        &run(&["simulate", s(&scenario), "--out", s(&out)]),
        &["output_interval_s 1e-12", "rows, more than --max-rows"],
    );
    // Rows at every solver step: the budget stops the run, and nothing is published.
    let o = run(&["simulate", "lab-test-1", "--max-rows", "50", "--out", s(&out)]);
    refused(&o, &["output budget of 50 rows", "--output-interval"]);
    assert!(!out.exists(), "no partial CSV");
    let o = run(&["simulate", "lab-test-1", "--max-output-mb", "0", "--out", s(&out)]);
    refused(&o, &["output budget of 0 MB"]);
    // Raised, the same run goes through.
    let o = run(&["simulate", "lab-test-1", "--max-rows", "1000000", "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
}

// 6: one validation path.

fn scenario_file(dir: &Path, name: &str, base: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = base.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{from} in the base");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn line_of(path: &Path, needle: &str) -> usize {
    std::fs::read_to_string(path).unwrap().lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn every_number_takes_one_validation_path() {
    let tmp = temp_dir("validation");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    let base = built_in_text("scenarios", "pendulum-release");
    // wire_length_m takes wire_init's range, as --set wire_init does.
    let set = run(&["simulate", "pendulum-release", "--set", "wire_init=1e9", "--out", s(&out)]);
    refused(&set, &["wire_init"]);
    let p = scenario_file(&dir, "long-wire", &base, &[("wire_length_m = 1.0", "wire_length_m = 1e9")]);
    refused(
        &run(&["simulate", s(&p), "--out", s(&out)]),
        &[&format!("{}:{}:", p.display(), line_of(&p, "wire_length_m")), "wire_init", "1e9"],
    );
    // A load displaced down stretches the wire: refused; four numbers: refused.
    let p =
        scenario_file(&dir, "down", &base, &[("initial_offset_m = [0.1, 0.0, 0.0]", "initial_offset_m = [0, 0, -10]")]);
    refused(
        &run(&["simulate", s(&p), "--out", s(&out)]),
        &[&format!(":{}:", line_of(&p, "initial_offset_m")), "stretches"],
    );
    let p = scenario_file(
        &dir,
        "four",
        &base,
        &[("initial_offset_m = [0.1, 0.0, 0.0]", "initial_offset_m = [0.1, 0, 0, 5]")],
    );
    refused(
        &run(&["simulate", s(&p), "--out", s(&out)]),
        &[&format!(":{}:", line_of(&p, "initial_offset_m")), "not 4 numbers"],
    );
    // Every grid point of a scenario study is checked, not only its corners.
    let study = built_in_text("studies", "drive-sizing")
        .replace("values = [14.0, 17.0, 20.0, 23.0, 26.0, 30.0, 35.0, 43.0]", "values = [20.0, -5.0, 30.0]");
    let p = dir.join("inner.toml");
    std::fs::write(&p, &study).unwrap();
    refused(
        &run(&["sweep", s(&p), "--out", s(&out), "--quiet"]),
        &[&format!(
            "{}:{}: point 4 (LAGR = -5, C_Limit = 5): parameter `LAGR` = -5",
            p.display(),
            line_of(&p, "parameter = \"LAGR\"") - 1
        )],
    );
    assert!(!out.exists());
    // sweep --set: m0 sets the load (honoured), a drive parameter enters a scenario
    // study and is refused by a static one, a varied parameter is refused.
    let light = dir.join("light");
    let heavy = dir.join("heavy");
    assert!(run(&["sweep", "fig-5.28", "--out", s(&light), "--quiet"]).status.success());
    let o = run(&["sweep", "fig-5.28", "--set", "m0=100", "--name", "fig-5.28", "--out", s(&heavy), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let force = |d: &Path| -> f64 {
        let text = std::fs::read_to_string(d.join("fig-5.28.csv")).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let c = header.iter().position(|h| *h == "upper_actuator_force_N").unwrap();
        text.lines().nth(1).unwrap().split(',').nth(c).unwrap().parse().unwrap()
    };
    // The upper actuator holds the load's moment: 100 kg instead of 16 kg pulls harder.
    assert!(force(&heavy).abs() > 3.0 * force(&light).abs(), "{} vs {}", force(&heavy), force(&light));
    refused(&run(&["sweep", "fig-5.28", "--set", "K=80", "--out", s(&out)]), &["K", "drive parameter", "static"]);
    refused(&run(&["sweep", "drive-sizing", "--set", "LAGR=20", "--out", s(&out)]), &["LAGR", "varies it"]);
    let o =
        run(&["sweep", "drive-sizing", "--set", "K=80", "--out", s(&out), "--emit-sbatch", s(&dir.join("k.sbatch"))]);
    assert!(o.status.success(), "a drive parameter of a scenario study: {}", stderr(&o));
}

// 7, 8, 9: a panic, a full stderr, messages.

#[test]
fn a_tiny_duration_a_full_stderr_and_unclear_messages() {
    let tmp = temp_dir("messages");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    let base = built_in_text("scenarios", "lab-test-1");
    let duration_line = base.lines().find(|l| l.starts_with("duration_s")).unwrap();
    let p = scenario_file(&dir, "tiny", &base, &[(duration_line, "duration_s = 5e-324")]);
    refused(&run(&["simulate", s(&p), "--out", s(&out)]), &["duration_s = 5e-324", "at least 1e-6"]);
    // The shortest admitted run draws its figure.
    let p = scenario_file(&dir, "short", &base, &[(duration_line, "duration_s = 1e-6")]);
    let o = run(&["simulate", s(&p), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(out.join("lab-test-1.svg")).unwrap().contains("</svg>"));
    // A full standard error: still status 2.
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let o = knuckle().args(["sweep", "fig-9.9"]).stderr(full).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    // A number is echoed as a number, not in 300 digits.
    let theta = base.lines().find(|l| l.starts_with("theta1_deg")).unwrap();
    let p = scenario_file(&dir, "huge", &base, &[(theta, "theta1_deg = 1e300")]);
    let err = refused(&run(&["simulate", s(&p), "--out", s(&out)]), &["theta1_deg = 1e300"]);
    assert!(err.len() < 300, "{err}");
    // A load out of its range points at load_kg, not at the configuration.
    let load = base.lines().find(|l| l.starts_with("load_kg")).unwrap();
    let p = scenario_file(&dir, "load", &base, &[(load, "load_kg = 1e9")]);
    refused(
        &run(&["simulate", s(&p), "--out", s(&out)]),
        &[&format!("{}:{}: load_kg", p.display(), line_of(&p, "load_kg"))],
    );
    // A file named like a built-in: the built-in runs; `./NAME` reads the file and
    // says so.
    let here = dir.join("cwd");
    std::fs::create_dir_all(&here).unwrap();
    std::fs::write(here.join("lab-test-1"), base.replace(duration_line, "duration_s = 0.5")).unwrap();
    let o = knuckle().args(["simulate", "lab-test-1", "--out", "o"]).current_dir(&here).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && !text.contains("read "), "{text}");
    let o = knuckle().args(["simulate", "./lab-test-1", "--out", "o"]).current_dir(&here).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && text.starts_with("read ./lab-test-1\n"), "{text}{}", stderr(&o));
    // A run that fails names the parameters that were changed: a winch current limit
    // of 1 mA (in its range) cannot hold the load.
    let o = run(&["simulate", "hoist", "--set", "W_C_Limit=0.001", "--out", s(&out)]);
    refused(
        &o,
        &["the adaptive solver failed", "the parameters changed from their defaults: W_C_Limit = 0.001 (--set)"],
    );
}

// 10: a signal while the files are published.

#[test]
fn a_signal_while_publishing_leaves_both_files_or_neither() {
    let tmp = temp_dir("signal");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let mut child = knuckle()
        .args(["simulate", "lab-test-1", "--out", s(&out)])
        .env("KNUCKLE_TEST_PUBLISH_PAUSE_MS", "1500")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // The CSV is renamed into place first; then the publish pauses before the figure.
    let start = std::time::Instant::now();
    while !out.join("lab-test-1.csv").exists() {
        assert!(start.elapsed().as_secs() < 60, "the run did not publish");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(!out.join("lab-test-1.svg").exists(), "the pause is between the two renames");
    let status = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    // Ended by the signal once the publish is done, or done itself first (its files
    // were all in place then).
    let code = child.wait().unwrap().code();
    assert!(code == Some(130) || code == Some(0), "{code:?}");
    assert!(out.join("lab-test-1.svg").exists(), "the figure was published with its CSV");
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

// 5, the work estimate: a run that will take minutes says so before it starts.

#[test]
fn a_run_on_a_long_wire_is_warned_of_before_it_starts() {
    use std::io::BufRead;
    let tmp = temp_dir("estimate");
    let dir = tmp.path().to_path_buf();
    let mut child = knuckle()
        .args(["simulate", "pendulum-release", "--set", "NWE=200", "--out", s(&dir.join("out"))])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut reader = std::io::BufReader::new(child.stderr.take().unwrap());
    // The warning, then (not a terminal, yet warned of) a progress line every 10 s of
    // wall time; read on a thread, so that a missing line fails within a minute.
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let (mut first, mut progress) = (String::new(), String::new());
        let _ = reader.read_line(&mut first);
        let _ = reader.read_line(&mut progress);
        let _ = send.send((first, progress));
    });
    let (first, progress) = receive.recv_timeout(std::time::Duration::from_secs(60)).unwrap_or_default();
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        first.starts_with("warning: pendulum-release: a wire of 200 elements over 6 s may take about")
            && first.contains("progress follows"),
        "{first}"
    );
    assert!(
        progress.starts_with("pendulum-release: t = ") && progress.trim_end().ends_with(" s of wall time"),
        "{progress}"
    );
    // The 5-element run of the built-in scenario is not warned of.
    let o = run(&["simulate", "pendulum-release", "--out", s(&dir.join("out"))]);
    assert!(o.status.success() && !stderr(&o).contains("warning"), "{}", stderr(&o));
}
