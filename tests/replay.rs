//! Issue 30: the 3-D replay in a real headless Chromium (Debian's
//! `chromium-headless-shell`, which `.ci/run` installs; WebGL through ANGLE and
//! SwiftShader). For lab-test-3 (the slew), pendulum-follow and pendulum-release (the load
//! on the wire), at several row instants: the tip and the actuator lengths the page
//! rendered, through its own forward kinematics from the angles, equal the CSV's within
//! 2e-6 m, the load where the CSV has it; a screenshot shows the load at the pixel the page
//! projects it to, and two instants give different pictures; a negative control (the page
//! of the same run with the upper arm 1 cm longer) fails the check. The wire's nodes
//! (from the run's wire table) within 1e-5 m and its slack elements as drawn. The CLI's
//! refusals (no manifest, another spec) at exit 2 with nothing written.

use std::path::Path;
use std::process::{Command, Output};

mod browser;
use browser::{browse, Cdp};

fn knuckle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_knuckle")).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The attribute `name` of the page's `<output id="replay-state">` in `dom`.
fn state(dom: &str, name: &str) -> String {
    let start = dom.find("<output id=\"replay-state\"").unwrap_or_else(|| panic!("no replay-state in {dom:.300}"));
    let tag = &dom[start..start + dom[start..].find('>').unwrap()];
    let key = format!("{name}=\"");
    let at = tag.find(&key).unwrap_or_else(|| panic!("no {name} in {tag}")) + key.len();
    tag[at..at + tag[at..].find('"').unwrap()].to_string()
}

fn numbers(text: &str) -> Vec<f64> {
    text.split(',').map(|v| v.parse().unwrap()).collect()
}

/// The page's data (its inlined JSON).
fn page_data(page: &Path) -> serde_json::Value {
    let html = std::fs::read_to_string(page).unwrap();
    let start = html.find("id=\"replay-data\">").unwrap() + "id=\"replay-data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end].replace("<\\/", "</")).unwrap()
}

/// A CSV as columns by name (a text field as NaN).
fn columns(csv: &Path) -> std::collections::HashMap<String, Vec<f64>> {
    let mut reader = csv::Reader::from_path(csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_string).collect();
    let mut out: std::collections::HashMap<String, Vec<f64>> = header.iter().map(|h| (h.clone(), Vec::new())).collect();
    for r in reader.records() {
        for (h, v) in header.iter().zip(r.unwrap().iter()) {
            out.get_mut(h).unwrap().push(v.parse().unwrap_or(f64::NAN));
        }
    }
    out
}

type Columns = std::collections::HashMap<String, Vec<f64>>;

/// Checks the page at `t` against the CSV's row at `t`: tip and links within 2e-6 m, the
/// load within 1e-6 m, and with the run's wire table `wire` each node within 1e-5 m and
/// each element's slack as drawn; returns the DOM's load pixel.
fn check(
    page: &Path,
    t: f64,
    csv: &Columns,
    wire: Option<&Columns>,
    profile: &Path,
) -> Result<Option<[f64; 2]>, String> {
    let dom = browse(page, t, None, profile);
    if state(&dom, "data-ready") != "1" {
        return Err("not ready".into());
    }
    let shown_t: f64 = state(&dom, "data-t").parse().unwrap();
    let row = csv["time_s"].iter().position(|&x| (x - t).abs() <= 1e-9 * (1.0 + t.abs())).expect("a row at t");
    if (shown_t - csv["time_s"][row]).abs() > 1e-9 {
        return Err(format!("page at {shown_t} s, row at {}", csv["time_s"][row]));
    }
    let want = |c: &str| csv[c][row];
    let tip = numbers(&state(&dom, "data-tip-rendered"));
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let d = (tip[k] - want(&format!("tip_{axis}_m"))).abs();
        if d > 2e-6 {
            return Err(format!(
                "t = {t}: tip {axis} rendered {} vs CSV {} ({d:.2e} m)",
                tip[k],
                want(&format!("tip_{axis}_m"))
            ));
        }
    }
    let links = numbers(&state(&dom, "data-links-rendered"));
    for (k, link) in ["lower", "upper"].iter().enumerate() {
        let d = (links[k] - want(&format!("{link}_actuator_length_m"))).abs();
        if d > 2e-6 {
            return Err(format!("t = {t}: {link} actuator rendered {} vs CSV ({d:.2e} m)", links[k]));
        }
    }
    assert!(state(&dom, "data-webgl").contains("SwiftShader"), "{}", state(&dom, "data-webgl"));
    if want("load_x_m").is_nan() {
        return Ok(None);
    }
    let load = numbers(&state(&dom, "data-load-rendered"));
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let d = (load[k] - want(&format!("load_{axis}_m"))).abs();
        if d > 1e-6 {
            return Err(format!("t = {t}: load {axis} rendered {} vs CSV ({d:.2e} m)", load[k]));
        }
    }
    if let Some(wire) = wire {
        check_wire(&dom, t, wire, row)?;
    }
    let px = numbers(&state(&dom, "data-load-px"));
    Ok(Some([px[0], px[1]]))
}

/// The wire the page drew (`data-wire-rendered`, `data-wire-slack-rendered`) against the
/// wire table's row `row`: each node within 1e-5 m, each element's slack flag.
fn check_wire(dom: &str, t: f64, wire: &Columns, row: usize) -> Result<(), String> {
    let nodes: Vec<Vec<f64>> = state(dom, "data-wire-rendered").split(';').map(numbers).collect();
    let slack = numbers(&state(dom, "data-wire-slack-rendered"));
    let elements = (wire.len() - 1) / 5;
    if nodes.len() != elements || slack.len() != elements {
        return Err(format!("t = {t}: {} nodes and {} elements drawn of {elements}", nodes.len(), slack.len()));
    }
    for (j, node) in nodes.iter().enumerate() {
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            let want = wire[&format!("node{}_{axis}_m", j + 1)][row];
            if (node[k] - want).abs() > 1e-5 {
                return Err(format!("t = {t}: node {} {axis} rendered {} vs the wire table's {want}", j + 1, node[k]));
            }
        }
        let want = wire[&format!("element{}_slack_1", j + 1)][row];
        if slack[j] != want {
            return Err(format!("t = {t}: element {} drawn slack {} vs the wire table's {want}", j + 1, slack[j]));
        }
    }
    Ok(())
}

/// Whether the screenshot's pixels around `at` (within 3 px) include the load's blue.
fn load_blue_at(png: &Path, at: [f64; 2]) -> bool {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(png).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let (x0, y0) = (at[0].round() as i64, at[1].round() as i64);
    (-3..=3).any(|dy| {
        (-3..=3).any(|dx| {
            let (x, y) = (x0 + dx, y0 + dy);
            if x < 0 || y < 0 || x >= info.width as i64 || y >= info.height as i64 {
                return false;
            }
            let i = (y as usize * info.width as usize + x as usize) * channels;
            let (r, g, b) = (buf[i] as i32, buf[i + 1] as i32, buf[i + 2] as i32);
            b > r + 40 && b > g + 10
        })
    })
}

#[test]
fn replays_render_the_csvs_pose_in_headless_chromium() {
    let tmp = tempfile::Builder::new().prefix("knuckle-replay").tempdir().unwrap();
    let dir = tmp.path();
    let profile = dir.join("profile");
    for name in ["lab-test-3", "pendulum-follow", "pendulum-release"] {
        let o = knuckle(&["simulate", name, "--replay", "--out", s(dir)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let page = dir.join(format!("{name}.html"));
        let csv = columns(&dir.join(format!("{name}.csv")));
        let wire_path = dir.join(format!("{name}.wire.csv"));
        let wire = wire_path.exists().then(|| columns(&wire_path));
        assert_eq!(wire.is_some(), name == "pendulum-release", "{name}: a wire table exactly on the wire");
        let data = page_data(&page);
        let t: Vec<f64> = data["t"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let instants = [t[0], t[t.len() / 3], t[2 * t.len() / 3], t[t.len() - 1]];
        let mut pixels = Vec::new();
        for &at in &instants {
            pixels.push(check(&page, at, &csv, wire.as_ref(), &profile).unwrap_or_else(|e| panic!("{name}: {e}")));
        }
        // Screenshots: the load where the page projects it, and two instants differ.
        let (a, b) = (dir.join(format!("{name}-a.png")), dir.join(format!("{name}-b.png")));
        browse(&page, instants[1], Some(&a), &profile);
        browse(&page, instants[3], Some(&b), &profile);
        assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "{name}: two instants, two pictures");
        if let Some(px) = pixels[1] {
            assert!(load_blue_at(&a, px), "{name}: the load is drawn at {px:?}");
        }
        // The negative control: the same run drawn with the upper arm 1 cm longer.
        let html = std::fs::read_to_string(&page).unwrap();
        let tip =
            data["geometry"]["points"].as_array().unwrap().iter().find(|p| p["name"] == "tip").unwrap()["at"].clone();
        let longer = tip.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>();
        let (from, to) = (
            serde_json::to_string(&tip).unwrap(),
            serde_json::to_string(&[longer[0], longer[1] + 0.01, longer[2]]).unwrap(),
        );
        assert!(html.contains(&format!("\"name\":\"tip\",\"frame\":\"upper_arm\",\"at\":{from}")));
        let wrong = dir.join(format!("{name}-longer.html"));
        std::fs::write(&wrong, html.replace(&format!("\"at\":{from}"), &format!("\"at\":{to}"))).unwrap();
        let e = check(&wrong, instants[1], &csv, None, &profile).expect_err("1 cm more upper arm fails the check");
        assert!(e.contains("tip"), "{name}: {e}");
    }
}

/// A load dropped from 3 cm above its rest: the wire goes slack and taut element by
/// element. At rows where some elements are slack and some taut, the page draws each
/// element as the wire table has it and each node within 1e-5 m; a page whose second
/// node is moved by 0.1 mm fails the check.
#[test]
fn a_replay_draws_the_wires_nodes_and_its_slack_elements() {
    let tmp = tempfile::Builder::new().prefix("knuckle-replay-wire").tempdir().unwrap();
    let dir = tmp.path();
    let profile = dir.join("profile");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/pendulum-release.toml"))
        .unwrap()
        .replace("name = \"pendulum-release\"", "name = \"drop\"")
        .replace("initial_offset_m = [0.1, 0.0, 0.0]", "initial_offset_m = [0.03, 0.0, 0.03]")
        .replace("duration_s = 6.0", "duration_s = 0.4");
    assert!(text.contains("[0.03, 0.0, 0.03]") && text.contains("0.4"));
    std::fs::write(dir.join("drop.toml"), text).unwrap();
    let o = knuckle(&["simulate", s(&dir.join("drop.toml")), "--replay", "--out", s(dir)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = dir.join("drop.html");
    let csv = columns(&dir.join("drop.csv"));
    let wire = columns(&dir.join("drop.wire.csv"));
    let data = page_data(&page);
    let t: Vec<f64> = data["t"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let slack_count = |row: usize| (1..=5).filter(|j| wire[&format!("element{j}_slack_1")][row] == 1.0).count();
    let row_of = |at: f64| csv["time_s"].iter().position(|&x| (x - at).abs() <= 1e-9 * (1.0 + at)).unwrap();
    let mixed: Vec<f64> = t.iter().copied().filter(|&at| (1..5).contains(&slack_count(row_of(at)))).collect();
    let all_slack: Vec<f64> = t.iter().copied().filter(|&at| slack_count(row_of(at)) == 5).collect();
    assert!(mixed.len() >= 2 && !all_slack.is_empty(), "{} mixed rows, {} all slack", mixed.len(), all_slack.len());
    for at in [all_slack[0], mixed[0], mixed[mixed.len() - 1], t[t.len() - 1]] {
        check(&page, at, &csv, Some(&wire), &profile).unwrap_or_else(|e| panic!("drop: {e}"));
    }
    let html = std::fs::read_to_string(&page).unwrap();
    let x = data["wire"]["nodes"][1][0][t.iter().position(|&v| v == mixed[0]).unwrap()].as_f64().unwrap();
    let (from, to) = (serde_json::to_string(&x).unwrap(), serde_json::to_string(&(x + 1e-4)).unwrap());
    assert_eq!(html.matches(&from).count(), 1, "{from} once in the page");
    let moved = dir.join("drop-moved.html");
    std::fs::write(&moved, html.replace(&from, &to)).unwrap();
    let e = check(&moved, mixed[0], &csv, Some(&wire), &profile).expect_err("a node 0.1 mm off fails");
    assert!(e.contains("node 2 x"), "{e}");
    // The wire table is not a run's CSV, and one changed after the run is refused.
    let o = knuckle(&["replay", s(&dir.join("drop.wire.csv")), "--out", s(&dir.join("a"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("a run's wire table, not its CSV"));
    let table = std::fs::read_to_string(dir.join("drop.wire.csv")).unwrap();
    std::fs::write(dir.join("drop.wire.csv"), table.replacen("\n0,", "\n0.0,", 1)).unwrap();
    let o = knuckle(&["replay", s(&dir.join("drop.csv")), "--out", s(&dir.join("b"))]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("drop.wire.csv: does not match its manifest"), "{err}");
    assert!(!dir.join("a").exists() && !dir.join("b").exists(), "nothing written");
}

#[test]
fn a_replay_needs_the_runs_manifest_and_this_builds_spec() {
    let tmp = tempfile::Builder::new().prefix("knuckle-replay-bad").tempdir().unwrap();
    let dir = tmp.path();
    let o = knuckle(&["simulate", "lab-test-3", "--out", s(dir)]);
    assert!(o.status.success());
    let lone = dir.join("lone.csv");
    std::fs::copy(dir.join("lab-test-3.csv"), &lone).unwrap();
    let o = knuckle(&["replay", s(&lone), "--out", s(&dir.join("a"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("lone.json: no manifest"));
    assert!(!dir.join("a").exists());
    let manifest = dir.join("lab-test-3.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["spec"]["sha256"] = "0".repeat(64).into();
    std::fs::write(&manifest, serde_json::to_string(&m).unwrap()).unwrap();
    let o = knuckle(&["replay", s(&dir.join("lab-test-3.csv"))]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the run was made with spec kinematics-spec/knuckle_boom.toml"), "{err}");
    assert!(!dir.join("lab-test-3.html").exists(), "nothing written");
}

#[test]
fn a_600_s_run_replays_in_under_5_mb() {
    let tmp = tempfile::Builder::new().prefix("knuckle-replay-long").tempdir().unwrap();
    let dir = tmp.path();
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/wave-follow-upper.toml"))
        .unwrap()
        .replace("name = \"wave-follow-upper\"", "name = \"long-wave\"")
        .replace("duration_s = 9.4", "duration_s = 600.0");
    assert!(text.contains("600.0"));
    std::fs::write(dir.join("long-wave.toml"), text).unwrap();
    let o = knuckle(&["simulate", s(&dir.join("long-wave.toml")), "--replay", "--out", s(dir)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::metadata(dir.join("long-wave.html")).unwrap().len();
    assert!(bytes < 5_000_000, "{bytes} bytes");
    let data = page_data(&dir.join("long-wave.html"));
    let kept = data["resampled"]["kept"].as_u64().unwrap();
    // At most 25 rows a second over 600 s (a slot the solver stepped over has none), and
    // the rows where a stop flag changes.
    assert!((14_500..15_100).contains(&kept), "{kept} rows kept");
}

/// The glTF binary (`replay --format glb`) parsed and validated by the `gltf` crate: one
/// rotation channel per joint over the replay's rows, and the tip that its node hierarchy
/// puts at each row where the CSV has it (f32 precision: 1e-5 m).
#[test]
fn the_gltf_export_animates_the_joints_to_the_csvs_tip() {
    use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
    let tmp = tempfile::Builder::new().prefix("knuckle-replay-glb").tempdir().unwrap();
    let dir = tmp.path();
    for name in ["lab-test-1", "lab-test-3"] {
        let o = knuckle(&["simulate", name, "--out", s(dir)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = knuckle(&["replay", s(&dir.join(format!("{name}.csv"))), "--format", "both"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(dir.join(format!("{name}.html")).is_file());
        let bytes = std::fs::read(dir.join(format!("{name}.glb"))).unwrap();
        let (document, buffers, _) = gltf::import_slice(&bytes).expect("a valid glTF 2.0 binary");
        let animation = document.animations().next().expect("an animation");
        let channels: Vec<_> = animation.channels().collect();
        assert_eq!(channels.len(), 3, "{name}: a channel per joint");
        let node_name = |n: &gltf::Node| n.name().unwrap_or("").to_string();
        let mut rotations = std::collections::HashMap::new();
        let mut times = Vec::new();
        for c in &channels {
            assert_eq!(c.target().property(), gltf::animation::Property::Rotation);
            let reader = c.reader(|b| Some(&buffers[b.index()]));
            times = reader.read_inputs().unwrap().collect::<Vec<f32>>();
            let gltf::animation::util::ReadOutputs::Rotations(r) = reader.read_outputs().unwrap() else { panic!() };
            rotations.insert(node_name(&c.target().node()), r.into_f32().collect::<Vec<[f32; 4]>>());
        }
        let data = page_data(&dir.join(format!("{name}.html")));
        assert_eq!(times.len(), data["t"].as_array().unwrap().len(), "{name}: the page's rows");
        // The chain root -> base -> lower_arm -> upper_arm -> tip, below the z-up root.
        let nodes: Vec<gltf::Node> = document.nodes().collect();
        let find = |n: &str| nodes.iter().find(|x| node_name(x) == n).unwrap_or_else(|| panic!("no node {n}"));
        let csv = columns(&dir.join(format!("{name}.csv")));
        let mut worst: f64 = 0.0;
        for (i, &t) in times.iter().enumerate() {
            let mut pose = Isometry3::identity();
            for frame in ["base", "lower_arm", "upper_arm"] {
                let (translation, _, _) = find(frame).transform().decomposed();
                let r = rotations[frame][i];
                let q = UnitQuaternion::from_quaternion(Quaternion::new(
                    r[3] as f64,
                    r[0] as f64,
                    r[1] as f64,
                    r[2] as f64,
                ));
                let local = Isometry3::from_parts(
                    Translation3::new(translation[0] as f64, translation[1] as f64, translation[2] as f64),
                    q,
                );
                pose *= local;
            }
            let (tip_at, _, _) = find("tip").transform().decomposed();
            let tip = pose * Point3::new(tip_at[0] as f64, tip_at[1] as f64, tip_at[2] as f64);
            let row = csv["time_s"]
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - t as f64).abs().total_cmp(&(b.1 - t as f64).abs()))
                .unwrap()
                .0;
            for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                worst = worst.max((tip[k] - csv[&format!("tip_{axis}_m")][row]).abs());
            }
        }
        assert!(worst < 1e-5, "{name}: the glTF's tip {worst:.2e} m off the CSV's");
        // The root turns the CSV's z up to glTF's y up.
        let (_, root, _) = nodes[0].transform().decomposed();
        assert!(
            (root[0] + std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6
                && (root[3] - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6
        );
    }
}

/// A static study's page steps through its points with each curve's geometry: the
/// workspace of both arms, at points of each configuration, against the study's CSV.
#[test]
fn a_study_replay_poses_each_point_with_its_curves_geometry() {
    let tmp = tempfile::Builder::new().prefix("knuckle-replay-study").tempdir().unwrap();
    let dir = tmp.path();
    let profile = dir.join("profile");
    let o = knuckle(&["sweep", "workspace", "--replay", "--quiet", "--out", s(dir)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = columns(&dir.join("workspace.csv"));
    let page = dir.join("workspace.html");
    let n = csv["point"].len();
    // Points of the long arm and of the short one (the second half).
    for point in [0, 5000, n / 2 + 777, n - 1] {
        let dom = browse(&page, point as f64, None, &profile);
        assert_eq!(state(&dom, "data-ready"), "1");
        let tip = numbers(&state(&dom, "data-tip-rendered"));
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            let want = csv[&format!("tip_{axis}_m")][point];
            assert!((tip[k] - want).abs() < 2e-6, "point {point}: tip {axis} {} vs {want}", tip[k]);
        }
        let links = numbers(&state(&dom, "data-links-rendered"));
        for (k, link) in ["lower", "upper"].iter().enumerate() {
            let want = csv[&format!("{link}_actuator_length_m")][point];
            assert!((links[k] - want).abs() < 2e-6, "point {point}: {link} actuator {} vs {want}", links[k]);
        }
    }
    // A scenario study has nothing to step through.
    let o = knuckle(&["sweep", "drive-sizing", "--replay", "--quiet", "--out", s(&dir.join("d"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--replay: drive-sizing has nothing to step through"));
}

/// The spec text the replay reads its frames from is the one the kinematics was
/// generated from.
#[test]
fn the_linked_spec_text_is_the_generated_codes() {
    use sha2::Digest;
    for entry in knuckle::kinematics::registry::SPECS.iter() {
        let sha: String = sha2::Sha256::digest(entry.source.as_bytes()).iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(sha, entry.info.sha256, "{}", entry.info.name);
    }
    assert_eq!(knuckle::spec::crane().source, knuckle::kinematics::registry::spec("knuckle_boom").unwrap().source);
}

/// The controls as a user works them, through Chromium's own mouse and key events (the
/// DevTools Protocol): play runs the run's time at the chosen speed (1x, then 4x after
/// two presses of the down arrow on the speed list; each within 35 % of the page's own
/// clock), pause holds it, and a click at a quarter of the time slider shows the instant
/// a quarter through the run and writes it into the address (`#t=`).
#[test]
fn the_replays_controls_play_pause_change_the_speed_and_seek() {
    let tmp = tempfile::Builder::new().prefix("knuckle-replay-controls").tempdir().unwrap();
    let dir = tmp.path();
    let o = knuckle(&["simulate", "wave-follow-upper", "--replay", "--out", s(dir)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = dir.join("wave-follow-upper.html");
    let duration = *columns(&dir.join("wave-follow-upper.csv"))["time_s"].last().unwrap();
    let mut b = Cdp::launch(&dir.join("profile"));
    b.open(&format!("file://{}#t=0", page.display()));
    b.wait_for("document.getElementById('replay-state')?.dataset.ready === '1'", 30.0);
    // The time shown and the page's clock [s].
    let clock = |b: &mut Cdp| {
        let v = b.eval("[Number(document.getElementById('replay-state').dataset.t), performance.now() / 1000]");
        (v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
    };
    // Seconds of run per second of the page's clock, over 1.2 s.
    let rate = |b: &mut Cdp| {
        let (t0, w0) = clock(b);
        std::thread::sleep(std::time::Duration::from_millis(1200));
        let (t1, w1) = clock(b);
        (t1 - t0) / (w1 - w0)
    };
    assert_eq!(clock(&mut b).0, 0.0);
    b.click_element("play");
    b.wait_for("document.getElementById('play').textContent === 'pause'", 5.0);
    let normal = rate(&mut b);
    assert!((normal - 1.0).abs() < 0.35, "1x plays at {normal:.2}x");
    b.eval("document.getElementById('speed').focus()");
    b.key("ArrowDown", 40);
    b.key("ArrowDown", 40);
    assert_eq!(b.eval("document.getElementById('speed').value"), "4");
    let fast = rate(&mut b);
    assert!((fast - 4.0).abs() < 4.0 * 0.35, "4x plays at {fast:.2}x");
    b.click_element("play");
    b.wait_for("document.getElementById('play').textContent === 'play'", 5.0);
    let (held, _) = clock(&mut b);
    std::thread::sleep(std::time::Duration::from_millis(400));
    assert_eq!(clock(&mut b).0, held, "paused");
    // Paused past the middle (1x for a second, 4x for another): the seek goes back.
    assert!(held > 0.5 * duration && held < duration, "{held} s of {duration} s");
    let [x, y, w, h] = b.element_box("time");
    b.click(x + 0.25 * w, y + h / 2.0);
    b.wait_for("location.hash !== '#t=0'", 5.0);
    let (shown, _) = clock(&mut b);
    assert!((shown - 0.25 * duration).abs() < 0.05 * duration, "the slider at 1/4 shows {shown} s of {duration} s");
    assert_eq!(b.eval("location.hash"), format!("#t={shown:.3}").as_str());
}
