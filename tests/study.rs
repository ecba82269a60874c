//! Design studies (`knuckle sweep`) against independent oracles: an independent
//! numeric model of the crane's frames with forces by virtual work (finite differences),
//! closed-form tip geometry, the numbers and trends chapter 5 states, and shards that
//! merge into the single run's file byte for byte.

use nalgebra::{Rotation3, Vector3};

use knuckle::specs::knuckle_boom::{param, NPARAM};
use knuckle::study::statics::StaticModel;
use knuckle::study::sweep::{merge, shard_file, static_points, sweep, write_outputs, SweepOptions};
use knuckle::study::Study;

/// An independent model of `kinematics-spec/knuckle_boom.toml`, written from the spec's
/// frames, bodies, points, links and point masses: the pin positions, the link lengths
/// and the potential energy at a pose.
struct Frames {
    v: [f64; NPARAM],
}

/// The five points, and every mass with its position.
type Placed = ([Vector3<f64>; 5], Vec<(f64, Vector3<f64>)>);

impl Frames {
    fn get(&self, name: &str) -> f64 {
        self.v[knuckle::specs::knuckle_boom::SPEC.parameter_index(name).unwrap()]
    }

    /// (points: lower base, lower top, upper base, upper top, tip; and every mass with
    /// its position).
    fn at(&self, q: &Vector3<f64>) -> Placed {
        let p = |n: &str| self.get(n);
        let r1 = Rotation3::from_axis_angle(&Vector3::z_axis(), q[0]);
        let r2 = r1 * Rotation3::from_axis_angle(&Vector3::x_axis(), q[1]);
        let r3 = r2 * Rotation3::from_axis_angle(&Vector3::x_axis(), q[2]);
        let o2 = r1 * Vector3::new(0.0, 0.0, p("h"));
        let o3 = o2 + r2 * Vector3::new(0.0, p("L1"), 0.0);
        let lower_base = r1 * Vector3::new(0.0, p("a"), 0.0);
        let lower_top = o2 + r2 * Vector3::new(0.0, p("b"), -p("u"));
        let upper_base = o2 + r2 * Vector3::new(0.0, p("w"), -p("r"));
        let upper_top = o3 + r3 * Vector3::new(0.0, p("c"), -p("s"));
        let tip = o3 + r3 * Vector3::new(0.0, p("L2"), 0.0);
        let along = |from: Vector3<f64>, to: Vector3<f64>, d: f64| from + (to - from).normalize() * d;
        let masses = vec![
            (p("m1"), r1 * Vector3::new(p("Xcm1"), p("Ycm1"), 0.0)),
            (p("m2"), o2 + r2 * Vector3::new(0.0, p("k"), 0.0)),
            (p("m3"), o3 + r3 * Vector3::new(0.0, p("n"), 0.0)),
            (p("m4"), along(lower_base, lower_top, p("p"))),
            (p("m5"), along(upper_base, upper_top, p("o"))),
            (p("m0"), tip),
            (p("n_lower") * p("MARN") + p("MassA1top"), lower_top),
            (p("MARN"), upper_top),
        ];
        ([lower_base, lower_top, upper_base, upper_top, tip], masses)
    }

    fn potential(&self, q: &Vector3<f64>) -> f64 {
        self.at(q).1.iter().map(|(m, r)| m * self.get("g") * r.z).sum()
    }

    fn lengths(&self, q: &Vector3<f64>) -> [f64; 2] {
        let ([lb, lt, ub, ut, _], _) = self.at(q);
        [(lt - lb).norm(), (ut - ub).norm()]
    }

    /// Actuator forces by virtual work: τ = −∂V/∂q and G = ∂ℓ/∂q by fourth-order
    /// central differences, then Gᵀ F = −τ in the least-squares sense.
    fn forces(&self, q: &Vector3<f64>) -> [f64; 2] {
        let h = 1e-4;
        let d = |f: &dyn Fn(&Vector3<f64>) -> f64, i: usize| {
            let e = Vector3::ith(i, h);
            (-f(&(q + 2.0 * e)) + 8.0 * f(&(q + e)) - 8.0 * f(&(q - e)) + f(&(q - 2.0 * e))) / (12.0 * h)
        };
        let tau = Vector3::from_fn(|i, _| -d(&|x| self.potential(x), i));
        let g = nalgebra::Matrix2x3::from_fn(|j, i| d(&|x| self.lengths(x)[j], i));
        let f = (g * g.transpose()).cholesky().unwrap().solve(&(g * -tau));
        [f[0] / self.get("n_lower"), f[1]]
    }
}

fn close(a: f64, b: f64, relative: f64) -> bool {
    (a - b).abs() <= relative * a.abs().max(b.abs())
}

#[test]
fn static_forces_agree_with_an_independent_model_by_virtual_work() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    for name in ["fig-5.3", "fig-5.28"] {
        let study = Study::built_in(name).unwrap();
        let models: Vec<StaticModel> =
            (0..study.configurations.len()).map(|c| StaticModel::new(&study, c, &[]).unwrap()).collect();
        for _ in 0..40 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let point = study.point(seed as usize % study.point_count());
            let model = &models[point.configuration];
            let s = model.evaluate(&study, &point).unwrap();
            let frames = Frames { v: model.values_at(&study, &point).try_into().unwrap() };
            let q = point.q();
            let (want, lengths) = (frames.forces(&q), frames.lengths(&q));
            for (j, (f, l)) in want.iter().zip(lengths).enumerate() {
                assert!(close(s.forces[j], *f, 1e-6), "{name} point {}: force {j} {} vs {f}", point.index, s.forces[j]);
                assert!(close(s.lengths[j], l, 1e-12));
            }
            let (points, masses) = frames.at(&q);
            assert!((Vector3::from(s.tip) - points[4]).norm() <= 1e-12);
            // The tilting moment and axial force from the masses placed by hand.
            let g = frames.get("g");
            let moment: Vector3<f64> = masses.iter().map(|(m, r)| *m * r).sum();
            let total: f64 = masses.iter().map(|(m, _)| m).sum();
            assert!(
                close(s.tilting_moment, g * moment.xy().norm(), 1e-9),
                "{} vs {}",
                s.tilting_moment,
                g * moment.xy().norm()
            );
            assert!(close(s.axial_force, g * total, 1e-12));
        }
    }
}

/// The peak of column `f` (lower 0, upper 1) over the points of protocol `label` and
/// configuration `config` whose angle `which` lies in `range`.
fn peak(study: &Study, config: &str, label: &str, which: usize, range: [f64; 2], f: usize) -> f64 {
    let models: Vec<StaticModel> =
        (0..study.configurations.len()).map(|c| StaticModel::new(study, c, &[]).unwrap()).collect();
    (0..study.point_count())
        .map(|i| study.point(i))
        .filter(|p| study.configurations[p.configuration].info().name == config)
        .filter(|p| study.protocols[p.protocol].label == label)
        .filter(|p| (range[0]..=range[1]).contains(&p.degrees[which]))
        .map(|p| models[p.configuration].evaluate(study, &p).unwrap().forces[f])
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn fig_5_28_needs_about_1750_n_per_lower_actuator() {
    let study = Study::built_in("fig-5.28").unwrap();
    let lower = peak(&study, "long", "lower", 1, [10.0, 85.0], 0);
    assert!((lower - 1750.0).abs() <= 175.0, "peak per lower actuator {lower:.0} N, thesis 1750 N");
    // The upper actuator's peak over theta3 in [-90, -10] at theta2 = 45 deg, against the
    // text's 700 N (docs/studies.md explains the difference).
    let upper = peak(&study, "long", "upper", 2, [-90.0, -10.0], 1);
    eprintln!("fig-5.28: peak lower {lower:.0} N (thesis 1750), peak upper {upper:.0} N (thesis 700)");
    assert!(upper > 0.0 && upper < 1390.0, "the upper screw's 1.39 kN capacity holds it: {upper:.0} N");
    // The long arm needs about twice the short arm's lower force (L1819): per actuator
    // the dual pair carries about as much as the short arm's single one.
    let short = peak(&study, "short", "lower", 1, [10.0, 85.0], 0);
    assert!(lower > 0.8 * short && lower < 1.6 * short, "long {lower:.0} N per actuator vs short {short:.0} N");
}

#[test]
fn lift_height_meets_table_3_1_and_differs_from_the_text_by_46_mm() {
    let study = Study::built_in("lift-height").unwrap();
    let model = StaticModel::new(&study, 0, &[]).unwrap();
    let p = study.point(0);
    let s = model.evaluate(&study, &p).unwrap();
    let v = model.values_at(&study, &p);
    let (t2, t3) = (80f64.to_radians(), (80f64 - 40.0).to_radians());
    let z = v[param::h] + v[param::L1] * t2.sin() + v[param::L2] * t3.sin();
    let reach = v[param::L1] * t2.cos() + v[param::L2] * t3.cos();
    assert!((s.tip[2] - z).abs() < 1e-12 && (s.reach - reach).abs() < 1e-12);
    // The text's 4067 mm and 1228 mm (L1560): knuckle's kinematics give 4021 and 1248.
    assert!((s.tip[2] * 1e3 - 4021.0).abs() < 1.0 && (s.reach * 1e3 - 1248.0).abs() < 1.0, "{:?} {}", s.tip, s.reach);
    assert!(s.tip[2] >= 4.0 && s.reach >= 1.0, "table 3.1: 4 m high, 1 m out");
}

/// Peak lower (0) or upper (1) force of each curve of a built-in single-protocol study.
fn peaks_by_curve(name: &str, f: usize) -> Vec<f64> {
    let study = Study::built_in(name).unwrap();
    let r = sweep(&study, &[], SweepOptions::default()).unwrap();
    assert_eq!(r.failed, 0, "{name}");
    r.peaks.iter().map(|(_, p)| p[f]).collect()
}

/// The lower (0) or upper (1) force of each curve of a built-in single-protocol study
/// at the swept joint's angle `angle` [deg].
fn forces_at(name: &str, angle: f64, f: usize) -> Vec<f64> {
    let study = Study::built_in(name).unwrap();
    let model = StaticModel::new(&study, 0, &[]).unwrap();
    let which = if f == 0 { 1 } else { 2 };
    (0..study.point_count())
        .map(|i| study.point(i))
        .filter(|p| p.degrees[which] == angle)
        .map(|p| model.evaluate(&study, &p).unwrap().forces[f])
        .collect()
}

fn decreasing(v: &[f64]) -> bool {
    v.windows(2).all(|w| w[1] < w[0])
}

#[test]
fn the_geometry_sweeps_show_the_trends_the_text_states() {
    // Fig. 5.3: a higher pivot h lowers the peak lower-actuator force.
    let h = peaks_by_curve("fig-5.3", 0);
    assert!(decreasing(&h), "fig. 5.3 peaks {h:?}");
    // Fig. 5.5: a larger offset u lowers the force "considerably", from theta2 = 30°
    // up (below it the force of the largest u rises again, towards theta2 = 5°).
    for angle in [30.0, 45.0, 60.0, 85.0] {
        let u = forces_at("fig-5.5", angle, 0);
        assert!(decreasing(&u), "fig. 5.5 at {angle}°: {u:?}");
    }
    let u = forces_at("fig-5.5", 85.0, 0);
    assert!(u[9] < 0.5 * u[0], "fig. 5.5 at 85°: {u:?}");
    // Fig. 5.6: the upper force grows with w.
    let w = peaks_by_curve("fig-5.6", 1);
    assert!(w.windows(2).all(|x| x[1] > x[0]), "fig. 5.6 peaks {w:?}");
    // Fig. 5.7: a larger r raises the upper force at low theta3 ("much more force").
    let r = peaks_by_curve("fig-5.7", 1);
    assert!(r[9] > r[0], "fig. 5.7 peaks {r:?}");
}

/// The angle of the protocol's swept joint at which the `link`'s length passes
/// `length`, first from below, over the points of one curve (linear interpolation).
fn angle_at_length(study: &Study, series: usize, link: usize, length: f64) -> Option<f64> {
    let model = StaticModel::new(study, 0, &[]).unwrap();
    let which = if study.protocols[0].poses[0][1] != study.protocols[0].poses[1][1] { 1 } else { 2 };
    let samples: Vec<(f64, f64)> = (0..study.point_count())
        .map(|i| study.point(i))
        .filter(|p| p.series == series)
        .map(|p| (p.degrees[which], model.evaluate(study, &p).unwrap().lengths[link]))
        .collect();
    samples.windows(2).find_map(|w| {
        let ((a0, l0), (a1, l1)) = (w[0], w[1]);
        ((l0 - length) * (l1 - length) <= 0.0 && l0 != l1).then(|| a0 + (length - l0) / (l1 - l0) * (a1 - a0))
    })
}

#[test]
fn the_two_claims_the_pin_geometry_contradicts() {
    // L1688: b = 445 mm, other parameters initial (table 5.4), "gives min theta2 ≈ 20°
    // with 700 mm retracted". The geometry reaches 700 mm at 45.3°.
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/studies/fig-5.4.toml")).unwrap();
    let text = text.replace("from = 0.1\nstep = 0.1\ncount = 10", "values = [0.445]");
    let study = Study::parse(&text, "b445.toml").unwrap();
    let angle = angle_at_length(&study, 0, 0, 0.7).unwrap();
    assert!((angle - 45.3).abs() < 0.2, "700 mm at theta2 = {angle:.2} deg, not the text's 20");
    // L1787 (fig. 5.10, short arm): "with 700 mm retracted and theta2 < 40°, b < 500 mm
    // is required". Inverted: a larger b reaches 700 mm at a lower theta2.
    let short = Study::built_in("fig-5.10").unwrap();
    let angles: Vec<f64> = [2, 3, 4].iter().map(|&s| angle_at_length(&short, s, 0, 0.7).unwrap()).collect();
    assert!(decreasing(&angles), "b = 0.3, 0.4, 0.5: 700 mm at {angles:?} deg");
    assert!((angles[2] - 29.8).abs() < 0.3 && (angles[0] - 71.3).abs() < 0.5, "{angles:?}");
}

#[test]
fn shards_merge_into_the_single_runs_file_and_threads_do_not_change_it() {
    let study = Study::built_in("fig-5.28").unwrap();
    let single = sweep(&study, &[], SweepOptions { threads: Some(1), ..Default::default() }).unwrap().csv;
    let two = sweep(&study, &[], SweepOptions { threads: Some(2), ..Default::default() }).unwrap().csv;
    assert_eq!(single, two);
    for n in [1, 3, 4] {
        let tmp = tempfile::Builder::new().prefix("knuckle-shards").tempdir().unwrap();
        let dir = tmp.path().to_path_buf();
        let dirs: Vec<_> = (1..=n).map(|k| dir.join(format!("part{k}"))).collect();
        for (k, d) in dirs.iter().enumerate() {
            std::fs::create_dir_all(d).unwrap();
            let shard = Some((k + 1, n));
            let r = sweep(&study, &[], SweepOptions { shard, ..Default::default() }).unwrap();
            write_outputs(&study, &r, d, shard, (&[], &Default::default()), Default::default()).unwrap();
        }
        let (name, merged) = merge(&dirs).unwrap();
        assert_eq!(name, "fig-5.28");
        assert!(merged == single, "{n} shards merged differ from the single run");
        // A missing shard is named.
        if n > 1 {
            std::fs::remove_file(dirs[1].join(shard_file(&study.name, 2, n))).unwrap();
            assert_eq!(merge(&dirs).unwrap_err(), format!("shard 2 of {n} of fig-5.28 is missing"));
        }
    }
}

#[test]
fn bad_study_files_are_errors_at_their_line() {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/studies/fig-5.3.toml")).unwrap();
    let cases = [
        ("parameter = \"h\"", "parameter = \"hh\"", "parameter = \"hh\"", "unknown parameter `hh`; did you mean `h`"),
        ("from = 0.1\nstep = 0.1\ncount = 10", "values = []", "values = []", "the list is empty"),
        ("count = 10", "count = 0", "count = 0", "count = 0: must be 1"),
        (
            "{ from = 5.0, to = 85.0, step = 0.5 }",
            "{ from = 5.0, to = 85.0, step = -0.5 }",
            "theta2_deg",
            "step -0.5 does not lead from 5 to 85",
        ),
        ("kind = \"static\"", "kind = \"dynamic\"", "kind = ", "unknown study kind `dynamic`"),
        ("L1 = 2.9", "L1 = 2.9\nLl = 3.0", "Ll = 3.0", "unknown parameter `Ll`"),
        // A value inside the list, not only the first or last, outside its range.
        ("from = 0.1\nstep = 0.1\ncount = 10", "values = [0.1, 50.0, 0.3]", "[[vary]]", "parameter `h` = 50"),
        ("L1 = 2.9", "L1 = -2.9", "L1 = -2.9", "parameter `L1` = -2.9"),
    ];
    for (from, to, at, message) in cases {
        let text = base.replacen(from, to, 1);
        let line = text[..text.find(at).unwrap()].matches('\n').count() + 1;
        let e = Study::parse(&text, "bad.toml").unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("bad.toml", line), "{e}");
        assert!(e.message.contains(message), "{e}");
    }
}

#[test]
fn knuckle_sweep_writes_the_csv_and_reports() {
    let tmp = tempfile::Builder::new().prefix("knuckle-sweep-cli").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["sweep", "fig-5.4", "--quiet", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(stdout.starts_with("fig-5.4: 1610 points (0 failed,"), "{stdout}");
    let csv = std::fs::read_to_string(dir.join("fig-5.4.csv")).unwrap();
    // A single pose has nothing to draw: only the CSV.
    let one = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["sweep", "lift-height", "--quiet", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(one.status.success() && dir.join("lift-height.csv").exists() && !dir.join("lift-height.svg").exists());
    assert_eq!(csv.lines().count(), 1611);
    assert!(csv.starts_with("point,configuration,b_m,protocol,theta1_deg,theta2_deg,theta3_deg,"));
    assert!(csv.lines().nth(1).unwrap().starts_with("0,long,0.1,\"\",0,5,-45,"));
    // The figure: force, then length and elongation, one curve per b, light to dark.
    assert!(
        stdout.contains("fig-5.4.csv, ") && stdout.contains("fig-5.4.svg and ") && stdout.contains("fig-5.4.json"),
        "{stdout}"
    );
    // (tests/figures.rs checks the figure's panels and curves one by one.)
    let svg = std::fs::read_to_string(dir.join("fig-5.4.svg")).unwrap();
    assert!(
        svg.contains("(a) lower actuator force holding the crane")
            && svg.contains("b = 0.1 m")
            && svg.contains("b = 1 m")
            && svg.contains("force per actuator [N]")
    );
    let first = svg.find("stroke=\"#9ECAE1\"").unwrap();
    let last = svg.find("stroke=\"#08306B\"").unwrap();
    assert!(first < last, "the smallest b is drawn lightest, first");
    // An unknown study: exit 2, the built-in names, nothing written.
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["sweep", "fig-5.99", "--out"])
        .arg(dir.join("none"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown study `fig-5.99`; built in: fig-5.2"));
    assert!(!dir.join("none").exists());
}

#[test]
fn the_largest_tilting_moment_without_the_load_is_the_texts_821_n_m() {
    let study = Study::built_in("tilting-moment").unwrap();
    let r = sweep(&study, &[], SweepOptions::default()).unwrap();
    let labels: Vec<&str> = r.peaks.iter().map(|(l, _)| l.as_str()).collect();
    assert_eq!(labels, ["m0=0", "m0=16"]);
    let [bare, loaded] = [r.max_tilting[0], r.max_tilting[1]];
    // Section 5.6.1: "821 Nm" for the long arm; E.1's masses give it without the load
    // (the notes' estimate: 0.80-0.84 kN m), the load adds about 0.5 kN m.
    assert!((bare - 821.0).abs() <= 0.05 * 821.0, "without the load {bare:.0} N m");
    assert!(loaded > bare + 400.0 && loaded < bare + 600.0, "with 16 kg {loaded:.0} N m");
    eprintln!("tilting moment inside the strokes: {bare:.0} N m without the load, {loaded:.0} N m with 16 kg");
}

#[test]
fn drive_sizing_runs_lab_test_1_per_point_as_simulate_does() {
    use knuckle::io::summary::Summary;
    use knuckle::scenario::run::run;
    use knuckle::scenario::Scenario;
    let study = Study::built_in("drive-sizing").unwrap();
    let r = sweep(&study, &[], SweepOptions::default()).unwrap();
    assert_eq!((r.points, r.failed), (32, 0));
    let lab = Scenario::built_in("lab-test-1").unwrap();
    let mut stalled = 0;
    for i in 0..study.point_count() {
        let p = study.point(i);
        let (lagr, limit) = (study.vary[0].values[p.values[0]], study.vary[1].values[p.values[1]]);
        // The same run by hand: the scenario's model with the two values set.
        let mut model = lab.model(None, &[]).unwrap();
        model.set("LAGR", lagr).unwrap();
        model.set("C_Limit", limit).unwrap();
        let direct = run(&lab, &model).unwrap();
        let mut summary = Summary::new(&lab);
        direct.samples.iter().for_each(|s| summary.add(s));
        let want = summary.figures();
        let got = r.figures[i].unwrap();
        assert_eq!(got, want, "LAGR = {lagr}, C_Limit = {limit}");
        // A motor too weak to break the stuck, self-locking thread loose at once (a low
        // gear, a low limit) sits at stall, and its current follows the limiter there:
        // with the motor still, the speed error 1 − CL(i) ≈ e^(−a(i − C_Limit)) never
        // vanishes (CL_Gain = 1), and the integral raises the voltage R i as
        // R di/dt = (K/Ti) e^(−a(i − C_Limit)): by time t after the hold,
        // i = C_Limit + ln(1 + a K (t − HoldTime)/(R Ti))/a.
        let v = |name: &str| model.get(name).unwrap();
        let end = direct.samples.last().unwrap().t;
        let (a, k, ti, r) = (v("CL_Incline"), v("K"), v("Ti"), v("RE50TR"));
        let stall = limit + (1.0 + a * k * (end - v("HoldTime")) / (r * ti)).ln() / a;
        let peak = got.peak_currents[0];
        if direct.samples.iter().any(|s| s.observation.link_rates[0].abs() > 1e-6) {
            // The arm moved: the limiter holds the peak near C_Limit (its overshoot), or
            // the stall current reached the thread's break-away before the run's end.
            let bound = (limit * 1.1 + 0.1).max(stall + 0.02);
            assert!(peak < bound, "LAGR = {lagr}: {peak} A at C_Limit {limit} (bound {bound} A)");
        } else {
            // Stuck throughout: the stall law at the run's end.
            stalled += 1;
            assert!(direct.samples.iter().all(|s| s.observation.threads_stuck[0]), "LAGR = {lagr}: the thread slid");
            assert!(
                (peak - stall).abs() < 0.02,
                "LAGR = {lagr}, C_Limit = {limit}: {peak} A at stall, the limiter's law {stall} A"
            );
        }
        if lagr == 26.0 && limit == 7.1 {
            // Lab test 1 itself (the README's and docs/studies.md's 6.740 s travel).
            assert!((got.travel.unwrap() - 6.740).abs() < 1e-3, "{:?}", got.travel);
        }
    }
    assert!(stalled > 0, "some points stall (LAGR = 14 below 8 A)");
    // More current moves the arm faster, at every gear that reaches the stop.
    for g in 0..8 {
        let travel: Vec<f64> = (0..4).filter_map(|c| r.figures[g * 4 + c].unwrap().travel).collect();
        assert!(decreasing(&travel), "LAGR index {g}: {travel:?}");
    }
    // The sweep's CSV carries the same numbers.
    let row = r.csv.lines().nth(1 + 4 * 4 + 2).unwrap();
    assert!(row.starts_with("18,short,26,7.1,"), "{row}");
}

#[test]
fn emit_sbatch_writes_an_array_and_a_merge_and_refuses_unquotable_paths() {
    let tmp = tempfile::Builder::new().prefix("knuckle-sbatch").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let script = dir.join("sweep.sbatch");
    std::fs::create_dir_all(&dir).unwrap();
    let run = |out: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_knuckle"))
            .args(["sweep", "fig-5.4", "--shards", "3", "--set", "h=0.5", "--emit-sbatch"])
            .arg(&script)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let ok = run(&dir.join("out"));
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let text = std::fs::read_to_string(&script).unwrap();
    let out = dir.join("out").display().to_string();
    for want in [
        "#SBATCH --array=1-3".to_string(),
        format!("#SBATCH --output={out}/slurm/shard-%a.out"),
        "--dependency=\"afterok:$SLURM_ARRAY_JOB_ID\"".to_string(),
        format!("--wrap '{} sweep merge {out} {out}/shards'", env!("CARGO_BIN_EXE_knuckle")),
        "sweep fig-5.4 --set 'h=0.5' --max-points 1000000 --shard \"$SLURM_ARRAY_TASK_ID/3\"".to_string(),
        format!("--out {out}/shards --threads"),
    ] {
        assert!(text.contains(&want), "no `{want}` in\n{text}");
    }
    assert!(dir.join("out/slurm").is_dir());
    let syntax = std::process::Command::new("bash").arg("-n").arg(&script).status().unwrap();
    assert!(syntax.success());
    // An output directory with a space cannot stand in an #SBATCH line: refused, exit 2.
    std::fs::remove_file(&script).unwrap();
    let bad = run(&dir.join("with space"));
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("--emit-sbatch: the log directory (--out)"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    assert!(!script.exists() && !dir.join("with space").exists());
}

/// `sweep --params FILE` sets the file's values as `--set` would, checks them as it
/// checks `--set` (naming the file), and hands the file to a Slurm script's tasks.
#[test]
fn a_sweep_takes_a_parameter_file_as_its_set_and_checks_it() {
    let tmp = tempfile::Builder::new().prefix("knuckle-sweep-params").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let file = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let sweep = |args: &[&str], out: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_knuckle"))
            .args(["sweep", "fig-5.4", "--quiet"])
            .args(args)
            .arg("--out")
            .arg(dir.join(out))
            .output()
            .unwrap()
    };
    let params = file("h.toml", "[calibration]\nconverged = true\n\n[parameters]\nh = 0.5\n");
    let params_text = params.to_str().unwrap();
    let (from_file, from_set, plain) =
        (sweep(&["--params", params_text], "file"), sweep(&["--set", "h=0.5"], "set"), sweep(&[], "plain"));
    for run in [&from_file, &from_set, &plain] {
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    }
    // Both runs carry the same overrides, so the same name.
    let csv = |out: &str| {
        let found: Vec<_> = std::fs::read_dir(dir.join(out))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        assert_eq!(found.len(), 1, "{found:?}");
        (found[0].file_name().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(&found[0]).unwrap())
    };
    let ((file_name, file_csv), (set_name, set_csv), (_, plain_csv)) = (csv("file"), csv("set"), csv("plain"));
    assert_eq!(file_name, set_name);
    assert_ne!(file_name, "fig-5.4.csv", "the file's values change the run's name");
    assert_eq!(file_csv, set_csv, "the file's h reaches every point as --set h=0.5 does");
    assert_ne!(file_csv, plain_csv, "h = 0.5 moves the actuator's foot: the forces change");
    // A value the study varies, or a drive parameter in a static study: refused at the
    // file, exit 2, nothing written.
    for (name, text, why) in [
        ("b.toml", "[parameters]\nh = 0.5\nb = 0.3\n", "3: b: fig-5.4 varies it"),
        ("mu.toml", "[parameters]\nTS_mu_s = 0.003\n", "2: TS_mu_s: a drive parameter does not enter the static study"),
    ] {
        let path = file(name, text);
        let bad = sweep(&["--params", path.to_str().unwrap()], "refused");
        let stderr = String::from_utf8_lossy(&bad.stderr);
        assert_eq!(bad.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(&format!("--params {}:{why}", path.display())), "{stderr}");
        assert!(!dir.join("refused").exists());
    }
    // A Slurm script's tasks read the file by its absolute path, from any directory.
    let script = dir.join("sweep.sbatch");
    let emitted = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .current_dir(&dir)
        .args(["sweep", "fig-5.4", "--shards", "2", "--params", "h.toml", "--emit-sbatch"])
        .arg(&script)
        .arg("--out")
        .arg(dir.join("slurm-out"))
        .output()
        .unwrap();
    assert!(emitted.status.success(), "{}", String::from_utf8_lossy(&emitted.stderr));
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains(&format!("sweep fig-5.4 --params {params_text} --max-points")), "{text}");
}

#[test]
fn stepping_through_the_points_finds_each_points_own_values() {
    // Two configurations, a 3 × 2 grid and two protocols of different lengths: every
    // wrap of the stepping (pose, protocol, the last and the first varied parameter,
    // configuration) against `point(i)`, which divides the index.
    let text = r#"
name = "steps"
description = "a grid"
kind = "static"
configuration = ["long", "short"]
load_kg = 16.0

[[vary]]
parameter = "h"
values = [0.3, 0.35, 0.4]

[[vary]]
parameter = "u"
values = [0.05, 0.06]

[[poses]]
label = "a"
theta1_deg = 0.0
theta2_deg = { from = 10.0, to = 12.0, step = 1.0 }
theta3_deg = -45.0

[[poses]]
label = "b"
theta1_deg = 0.0
theta2_deg = 45.0
theta3_deg = { from = -90.0, to = -80.0, step = 5.0 }
"#;
    let file = Study::parse(text, "steps.toml").unwrap();
    let mut studies = vec![file];
    studies.extend(Study::list().iter().map(|(name, _)| Study::built_in(name).unwrap()));
    for study in &studies {
        let n = study.point_count();
        let by_index: Vec<_> = (0..n).map(|i| study.point(i)).collect();
        assert_eq!(study.points(0..n).collect::<Vec<_>>(), by_index, "{}", study.name);
        for (a, b) in [(1, 7), (n / 3, n / 2), (n - 1, n), (n, n), (n - 2, n + 5)] {
            let want: Vec<_> = (a..b.min(n)).map(|i| study.point(i)).collect();
            assert_eq!(study.points(a..b).collect::<Vec<_>>(), want, "{} {a}..{b}", study.name);
        }
    }
    let s = &studies[0];
    assert_eq!(s.point_count(), 2 * 6 * (3 + 3));
    // The points computed in parallel, each curve's values kept from point to point, are
    // those of each point evaluated on its own.
    for study in [s, &Study::built_in("fig-5.28").unwrap()] {
        let models: Vec<_> =
            (0..study.configurations.len()).map(|c| StaticModel::new(study, c, &[]).unwrap()).collect();
        let alone: Vec<_> = (0..study.point_count())
            .map(|i| {
                let p = study.point(i);
                models[p.configuration].evaluate(study, &p)
            })
            .collect();
        assert_eq!(static_points(study, &[], Some(2)).unwrap(), alone, "{}", study.name);
    }
    let last = s.points(0..s.point_count()).last().unwrap();
    assert_eq!((last.configuration, &last.values[..2], last.protocol, last.pose), (1, &[2, 1][..], 1, 2));
}

#[test]
fn solver_options_reach_a_scenario_studys_runs() {
    use knuckle::io::summary::Summary;
    use knuckle::scenario::run::run;
    use knuckle::scenario::Scenario;
    use knuckle::sim::solver::Method;
    let tmp = tempfile::Builder::new().prefix("knuckle-sweep-solver").tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    // `words` (split at spaces), then each option with its path.
    let knuckle = |words: &str, paths: &[(&str, &std::path::Path)]| {
        let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle"));
        command.args(words.split(' '));
        for (option, path) in paths {
            command.arg(option).arg(path);
        }
        command.output().unwrap()
    };
    let out = dir.join("out");
    let sweep =
        knuckle("sweep drive-sizing --method esdirk34 --rtol 1e-7 --name drive-sizing --quiet", &[("--out", &out)]);
    assert!(sweep.status.success(), "{}", String::from_utf8_lossy(&sweep.stderr));
    let csv = std::fs::read_to_string(out.join("drive-sizing.csv")).unwrap();
    let row: Vec<&str> = csv.lines().nth(1 + 18).unwrap().split(',').collect();
    assert_eq!(row[..4], ["18", "short", "26", "7.1"]);
    // Lab test 1 itself run by hand on the same solver gives the row's travel time to
    // the digit; on the default BDF it differs (by some microseconds).
    let mut lab = Scenario::built_in("lab-test-1").unwrap();
    let model = lab.model(None, &[]).unwrap();
    let travel = |lab: &Scenario| {
        let mut summary = Summary::new(lab);
        run(lab, &model).unwrap().samples.iter().for_each(|s| summary.add(s));
        summary.figures().travel.unwrap()
    };
    let on_bdf = travel(&lab);
    lab.solver.method = Some(Method::Esdirk34);
    lab.solver.relative_tolerance = Some(1e-7);
    let on_esdirk = travel(&lab);
    let got: f64 = row[5].parse().unwrap();
    assert_eq!(got, on_esdirk, "row {row:?}");
    assert!(got != on_bdf && (got - on_bdf).abs() < 1e-3, "{got} s on ESDIRK34, {on_bdf} s on BDF");
    // A batch script carries them to every shard.
    let script = dir.join("sweep.sbatch");
    let emitted =
        knuckle("sweep drive-sizing --method bdf --rtol 1e-5", &[("--emit-sbatch", &script), ("--out", &out)]);
    assert!(emitted.status.success(), "{}", String::from_utf8_lossy(&emitted.stderr));
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("sweep drive-sizing --method bdf --rtol 1e-5 --max-points 1000000 --shard"), "{text}");
    // A static study runs no solver: the options are refused, nothing written.
    let static_out = dir.join("static");
    let refused = knuckle("sweep fig-5.4 --rtol 1e-5", &[("--out", &static_out)]);
    assert_eq!(refused.status.code(), Some(2));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("fig-5.4 is a static study"), "{err}");
    assert!(!static_out.exists());
}
