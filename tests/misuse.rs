//! Misuse that must end in a clear message, not a panic (issue "Hardened and quick to
//! start", the classes done so far): a closed or full standard output, scenario names
//! that would escape the output directory, a directory named like a built-in scenario,
//! and the summary of a run whose stop trips before any travel.

use std::process::{Command, Stdio};

fn knuckle() -> Command {
    Command::new(env!("CARGO_BIN_EXE_knuckle"))
}

fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("knuckle-{tag}-")).tempdir().unwrap()
}

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_disk_is_one_line() {
    for args in [&["kinematics", "--config", "long", "--q-deg", "0,45,-57", "--json"][..], &["parameters"][..]] {
        // The reader is gone before the program starts, so its first write fails
        // (closing the read end after spawning raced with a program that wrote its whole
        // output into the pipe's buffer first).
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = knuckle().args(args).stdout(writer).stderr(Stdio::piped()).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(141), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: quiet, but printed {err}");
    }
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let out = knuckle().arg("parameters").stdout(full).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("cannot write to standard output") && err.contains("No space left"), "{err}");
}

#[test]
fn scenario_names_are_file_stems() {
    let tmp = temp_dir("names");
    let dir = tmp.path().to_path_buf();
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/lab-test-1.toml")).unwrap();
    let line = base.lines().position(|l| l.starts_with("name =")).unwrap() + 1;
    let out = dir.join("out");
    for (i, name) in ["../x", "/tmp/abs", "", "a/b", ".hidden", "a\\\\b"].into_iter().enumerate() {
        let path = dir.join(format!("bad-{i}.toml"));
        std::fs::write(&path, base.replace("name = \"lab-test-1\"", &format!("name = \"{name}\""))).unwrap();
        let o = knuckle().args(["simulate", path.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name:?}: {err}");
        assert!(err.contains(&format!("{}:{line}: name", path.display())), "{name:?}: {err}");
        assert!(!out.exists() && !dir.join("x.csv").exists(), "{name:?}: nothing written");
    }
}

#[test]
fn a_directory_named_like_a_built_in_does_not_shadow_it() {
    let tmp = temp_dir("shadow");
    let dir = tmp.path().to_path_buf();
    for _ in 0..2 {
        let o = knuckle().args(["simulate", "lab-test-1", "--out", "lab-test-1"]).current_dir(&dir).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert!(dir.join("lab-test-1").join("lab-test-1.csv").is_file());
}

#[test]
fn a_stop_that_trips_at_once_is_reported_as_such() {
    // Lab test 1 starts 0.2 mm below A1Min: its lower stop has tripped at t = 0.
    let tmp = temp_dir("stop");
    let dir = tmp.path().to_path_buf();
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/lab-test-1.toml")).unwrap();
    let path = dir.join("at-stop.toml");
    std::fs::write(&path, base.replace("stop_at = \"lower-upper-stop\"", "stop_at = \"lower-lower-stop\"")).unwrap();
    let o = knuckle().args(["simulate", path.to_str().unwrap(), "--out", dir.to_str().unwrap()]).output().unwrap();
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(summary.contains("lower-lower-stop tripped at 0.000 s after 0.00 mm of travel"), "{summary}");
    assert!(!summary.contains("not reached"), "{summary}");
}

fn stderr_of(args: &[&str]) -> String {
    let out = knuckle().args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.is_empty(), "{args:?}: no output on failure");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn one_validation_for_every_command() {
    let tmp = temp_dir("validation");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    let pose = ["--config", "short", "--q-deg", "0,45,-57"];
    // Refused by both commands, naming the parameter.
    for (set, says) in [
        ("m0=-16", "cannot be negative"),
        ("m1=-67", "cannot be negative"),
        ("I_2x=-1", "cannot be negative"),
        ("TSL=0", "must be in (0, 0.1] m"),
        ("LAGR=0", "must be in (0, 10000] 1"),
        ("SRSGT=0", "must be in [1, 10000] 1"),
        ("n_lower=0", "must be in [1, 2] 1"),
        ("L1=1e160", "must be in (0, 20] m"),
    ] {
        let name = set.split('=').next().unwrap();
        let mut args: Vec<&str> = vec!["kinematics"];
        args.extend(pose);
        args.extend(["--set", set]);
        let err = stderr_of(&args);
        assert!(err.contains(&format!("parameter `{name}`")) && err.contains(says), "kinematics {set}: {err}");
        let err = stderr_of(&["simulate", "lab-test-1", "--set", set, "--out", out.to_str().unwrap()]);
        assert!(err.contains(&format!("parameter `{name}`")) && err.contains(says), "simulate {set}: {err}");
        // The argument is named, not a line of the scenario file.
        assert!(err.starts_with(&format!("error: command line: --set {set}")), "{err}");
        assert!(!out.exists());
    }
    // Coincident pins (the upper actuator's, to 1e-7 m on a 4 m crane) are degenerate
    // relative to the crane's size, not only below an absolute 1e-9 m.
    let err =
        stderr_of(&["kinematics", "--config", "long", "--q-deg", "0,45,0", "--set", "w=3.144", "--set", "r=0.118"]);
    assert!(err.contains("upper_actuator") && err.contains("degenerates"), "{err}");
    // Drive parameters that would make the solver crawl are outside their ranges.
    for set in ["K=1e9", "RE50TC=1e6", "CL_Incline=1e12", "TS_s=1e12", "SR_s=1e12", "LAGE=1.5"] {
        let err = stderr_of(&["simulate", "lab-test-1", "--set", set, "--out", out.to_str().unwrap()]);
        assert!(err.contains("must be in") && !err.contains("0000000000"), "{set}: ranges print compactly: {err}");
    }
}

#[test]
fn scenario_numbers_outside_what_means_something_are_refused_at_their_line() {
    let tmp = temp_dir("numbers");
    let dir = tmp.path().to_path_buf();
    let base =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/wave-follow-upper.toml")).unwrap();
    let cases = [
        ("theta1_deg = 0.0", "theta1_deg = 1e300", "within ±360 deg"),
        ("period_s = 2.8", "period_s = 1e-9", "period_s = 1e-9: must be in [0.1, 10000]"),
        ("period_s = 2.8", "period_s = 2.8\nn = 1e9", "n = 1e9: must be in (0, 100]"),
        ("period_s = 2.8", "period_s = 2.8\ngain_per_m = 1e9", "must be in (0, 10000]"),
    ];
    for (i, (from, to, says)) in cases.into_iter().enumerate() {
        assert!(base.contains(from));
        let text = base.replacen(from, to, 1);
        let line = text.lines().position(|l| l.starts_with(to.lines().last().unwrap())).unwrap() + 1;
        let path = dir.join(format!("case-{i}.toml"));
        std::fs::write(&path, &text).unwrap();
        let err = stderr_of(&["simulate", path.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
        assert!(err.contains(&format!("{}:{line}:", path.display())) && err.contains(says), "{to}: {err}");
    }
}

/// A scenario file: `base` (a file of `scenarios/`) with `edits` applied, in `dir`.
fn scenario(dir: &std::path::Path, base: &str, name: &str, edits: &[(&str, &str)]) -> std::path::PathBuf {
    let mut text = std::fs::read_to_string(format!("{}/scenarios/{base}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{base} has `{from}`");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Files in `dir` (not recursive).
fn listing(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|d| d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect())
        .unwrap_or_default();
    names.sort();
    names
}

/// Checks a published CSV: a header, rows of its length, time not decreasing.
fn well_formed_csv(path: &std::path::Path) -> usize {
    let csv = std::fs::read_to_string(path).unwrap();
    let mut lines = csv.lines();
    let width = lines.next().unwrap().split(',').count();
    let mut last = f64::NEG_INFINITY;
    let mut rows = 0;
    for l in lines {
        let values: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(values.len(), width, "row {rows} of {}", path.display());
        assert!(values[0] >= last, "time goes back in {}", path.display());
        last = values[0];
        rows += 1;
    }
    rows
}

#[test]
fn two_runs_into_one_directory_publish_whole_files() {
    let tmp = temp_dir("concurrent");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    let children: Vec<_> = (0..2)
        .map(|i| {
            // Two runs under one name (`--name`: other overrides get names of their own).
            let mut c = knuckle();
            c.args(["simulate", "lab-test-1", "--name", "lab-test-1", "--out", out.to_str().unwrap()]);
            if i == 1 {
                c.args(["--set", "LAGR=30"]);
            }
            c.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(listing(&out), ["lab-test-1.csv", "lab-test-1.json", "lab-test-1.svg"], "no temporaries left");
    assert!(well_formed_csv(&out.join("lab-test-1.csv")) > 100);
    assert!(std::fs::read_to_string(out.join("lab-test-1.svg")).unwrap().ends_with("</svg>\n"));
}

#[test]
fn a_long_run_streams_its_csv_in_flat_memory_and_a_kill_leaves_no_debris() {
    let tmp = temp_dir("stream");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    let path = scenario(
        &dir,
        "wave-follow-upper",
        "long-wave",
        &[("name = \"wave-follow-upper\"", "name = \"long-wave\""), ("duration_s = 9.4", "duration_s = 600.0")],
    );
    // SIGTERM while it runs: the temporaries go, nothing is published, status 130.
    let child = knuckle().args(["simulate", path.to_str().unwrap(), "--out", out.to_str().unwrap()]).spawn().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(400));
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "ended by its SIGTERM handler");
    assert!(listing(&out).is_empty(), "debris: {:?}", listing(&out));
    // The whole run: peak resident memory from /proc while it runs.
    let mut child = knuckle()
        .args(["simulate", path.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let mut peak_kb = 0u64;
    loop {
        if let Ok(text) = std::fs::read_to_string(&status) {
            if let Some(kb) = text.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)) {
                peak_kb = peak_kb.max(kb.parse().unwrap());
            }
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(child.wait().unwrap().success());
    let rows = well_formed_csv(&out.join("long-wave.csv"));
    eprintln!("600 s wave run: {rows} rows, peak resident memory {} MB", peak_kb / 1024);
    assert!(rows > 100_000, "every step is a row: {rows}");
    assert!(peak_kb > 0 && peak_kb < 100 * 1024, "peak resident memory {peak_kb} kB");
}

#[test]
fn a_killed_run_leaves_only_its_temporaries_which_the_next_run_removes() {
    let tmp = temp_dir("sigkill");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    let long = scenario(
        &dir,
        "wave-follow-upper",
        "killed",
        &[("name = \"wave-follow-upper\"", "name = \"killed\""), ("duration_s = 9.4", "duration_s = 600.0")],
    );
    // SIGKILL (no handler runs) while it streams its CSV: nothing under a final name.
    let mut child = knuckle()
        .args(["simulate", long.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(400));
    child.kill().unwrap();
    assert!(!child.wait().unwrap().success());
    let left = listing(&out);
    assert!(!left.is_empty(), "the killed run was writing");
    for name in &left {
        assert!(name.starts_with(".killed.") && name.ends_with(".tmp"), "{name} under a final name");
    }
    // The next run of the same name publishes whole files and removes the dead run's
    // temporaries (its process is gone), so nothing stale is left to mistake.
    let short = scenario(
        &dir,
        "wave-follow-upper",
        "killed",
        &[("name = \"wave-follow-upper\"", "name = \"killed\""), ("duration_s = 9.4", "duration_s = 1.5")],
    );
    let o = knuckle().args(["simulate", short.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(listing(&out), ["killed.csv", "killed.json", "killed.svg"]);
    well_formed_csv(&out.join("killed.csv"));
}

#[test]
fn a_long_run_shows_progress_on_a_terminal_only() {
    let tmp = temp_dir("progress");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    let long = scenario(
        &dir,
        "wave-follow-upper",
        "progress",
        &[("name = \"wave-follow-upper\"", "name = \"progress\""), ("duration_s = 9.4", "duration_s = 30000.0")],
    );
    let command = format!("{} simulate {} --out {}", env!("CARGO_BIN_EXE_knuckle"), long.display(), out.display());
    // On a terminal (a pty from util-linux's `script`): progress lines after 2 s.
    let mut child = Command::new("script")
        .args(["-qfec", &command, "/dev/null"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("util-linux script");
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = Vec::new();
        let _ = std::io::Read::read_to_end(&mut stdout, &mut text);
        String::from_utf8_lossy(&text).into_owned()
    });
    std::thread::sleep(std::time::Duration::from_millis(3500));
    let _ = Command::new("pkill").args(["-TERM", "-f", "--", &format!("--out {}", out.display())]).status();
    let _ = child.wait();
    let text = reader.join().unwrap();
    assert!(text.contains("progress: t = ") && text.contains("x real time)"), "no progress on a terminal: {text:?}");
    // Not a terminal: no progress, whatever the length.
    let o = knuckle()
        .args(["simulate", long.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(2600));
    let _ = Command::new("kill").args(["-TERM", &o.id().to_string()]).status();
    let o = o.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("real time"), "progress on a pipe: {err}");
    assert!(listing(&out).is_empty(), "{:?}", listing(&out));
}

#[test]
fn a_stalled_run_stops_naming_time_step_and_the_stiffest_state() {
    // Inside every range, but together the current loop becomes femtoseconds fast.
    let start = std::time::Instant::now();
    let sets = ["RE50TI=1e-6", "K=1000", "Ti=0.0001", "N=100", "Td=0.0001"];
    let tmp = temp_dir("stall");
    let mut child = knuckle();
    child.args(["simulate", "lab-test-1", "--out", tmp.path().join("out").to_str().unwrap()]);
    for s in sets {
        child.args(["--set", s]);
    }
    let o = child.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the run stalled at t = 0.99"), "{err}");
    assert!(
        err.contains("s long on average") && err.contains("the stiffest state there is lower drive.motor_current"),
        "{err}"
    );
    assert!(start.elapsed().as_secs_f64() < 10.0, "stopped within seconds, not minutes");
}

#[test]
fn output_interval_samples_the_csv_and_keeps_the_events() {
    let tmp = temp_dir("interval");
    let dir = tmp.path().to_path_buf();
    let out = dir.join("out");
    let o = knuckle()
        .args([
            "simulate",
            "lab-test-1",
            "--output-interval",
            "0.01",
            "--name",
            "lab-test-1",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("lab-test-1.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let stop = header.iter().position(|c| *c == "lower_stop_high_1").unwrap();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    let low = header.iter().position(|c| *c == "lower_stop_low_1").unwrap();
    let on_grid = |t: f64| ((t / 0.01).round() * 0.01 - t).abs() < 1e-9;
    // 0, 0.01, ..., 7.81 and two events: the lower stop releasing (the run starts 0.2 mm
    // below A1Min) and the upper stop tripping at 7.8155 s.
    assert_eq!(rows.len(), 782 + 2, "rows at {:?} ...", rows.iter().take(3).map(|r| r[0]).collect::<Vec<_>>());
    for (i, r) in rows.iter().enumerate().skip(1) {
        let switched = r[stop] != rows[i - 1][stop] || r[low] != rows[i - 1][low];
        assert_eq!(!on_grid(r[0]), switched, "row {i} at {} s: off the grid exactly when a stop switches", r[0]);
    }
    assert_eq!(rows.last().unwrap()[stop], 1.0, "the last row is the upper stop's event");
    // Bad intervals are errors.
    let err = stderr_of(&["simulate", "lab-test-1", "--output-interval", "0", "--out", out.to_str().unwrap()]);
    assert!(err.contains("--output-interval 0: must be a positive number of seconds"), "{err}");
}

#[test]
fn output_directories_that_cannot_be_say_why() {
    let tmp = temp_dir("outdirs");
    let dir = tmp.path().to_path_buf();
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    std::os::unix::fs::symlink(dir.join("loop-b"), dir.join("loop-a")).unwrap();
    std::os::unix::fs::symlink(dir.join("loop-a"), dir.join("loop-b")).unwrap();
    for (out, says) in [
        ("/dev/null", "exists and is not a directory"),
        (file.to_str().unwrap(), "exists and is not a directory"),
        (dir.join("loop-a").to_str().unwrap(), "symbolic links"),
    ] {
        let err = stderr_of(&["simulate", "lab-test-1", "--out", out]);
        assert!(err.contains(&format!("--out {out}: ")) && err.contains(says), "{out}: {err}");
        assert!(!err.contains("File exists"), "{err}");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

#[test]
fn a_joystick_recording_with_a_byte_order_mark_is_read() {
    let tmp = temp_dir("bom");
    let dir = tmp.path().to_path_buf();
    let mut csv = String::from("\u{feff}time_s,A1_counts,A2_counts,B1_counts\n");
    for i in 0..=20 {
        csv.push_str(&format!("{:.1},5000,17180,17200\n", i as f64 * 0.1));
    }
    std::fs::write(dir.join("session.csv"), csv).unwrap();
    let path = scenario(
        &dir,
        "lab-test-1",
        "bom",
        &[
            ("name = \"lab-test-1\"", "name = \"bom\"\njoystick_file = \"session.csv\""),
            ("kind = \"step\"", "kind = \"joystick\""),
        ],
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with("value") && !l.starts_with("start_s"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&path, text).unwrap();
    let o = knuckle()
        .args(["simulate", path.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
