//! Issue 29, item 2: every built-in scenario's and study's figure, built as it is
//! written and checked by what it contains: panel titles, axes with quantity and unit,
//! the series and their legends with units, the summary's peaks present (the min-max
//! decimation keeps them), marks at the stop switches' trips and the motors' failures,
//! the tip path and the workspace at one scale, the tilting moment as a colour map; each
//! figure rendered as SVG holding its titles, units and legends, and the PNG's size and
//! resolution.

use knuckle::io::figure::render::{panel_ranges, plot_pixels, png, svg, PNG_SCALE, SVG_WIDTH};
use knuckle::io::figure::run::FigureSamples;
use knuckle::io::figure::{Content, Figure, Panel, Style};
use knuckle::io::summary::Summary;
use knuckle::scenario::run::{run_streamed, RunOptions};
use knuckle::scenario::Scenario;
use knuckle::study::sweep::{sweep, SweepOptions};
use knuckle::study::Study;

/// The figure and the summary's manifest figures of built-in scenario `name`, fed as
/// `simulate` feeds them (every solver instant).
fn run_figure(name: &str) -> (Scenario, Figure, Vec<(String, f64)>) {
    let s = Scenario::built_in(name).unwrap();
    let model = s.model(None, &[]).unwrap();
    let mut figure = FigureSamples::new(&s);
    let mut summary = Summary::new(&s);
    run_streamed(&s, &model, RunOptions::default(), |x, recorded| {
        if recorded.is_step() {
            figure.add(x);
            summary.add(x);
        }
        Ok(())
    })
    .unwrap();
    let figures = summary.manifest_figures().into_iter().map(|f| (f.name, f.value)).collect();
    (s.clone(), figure.into_figure(&s, ""), figures)
}

/// Every panel's axes carry a quantity and a unit in brackets, and it has a title.
fn axes_are_labelled(name: &str, figure: &Figure) {
    for p in &figure.panels {
        assert!(!p.title.is_empty(), "{name}: a panel without a title");
        for label in [&p.x_label, &p.y_label] {
            let (quantity, unit) = label.split_once(" [").unwrap_or_else(|| panic!("{name}: {label:?} has no unit"));
            assert!(!quantity.is_empty() && unit.ends_with(']') && unit.len() > 1, "{name}: axis {label:?}");
        }
    }
}

/// The panels whose title starts with `title` (a split panel's continuation included).
fn panels<'f>(figure: &'f Figure, title: &str) -> Vec<&'f Panel> {
    figure.panels.iter().filter(|p| p.title.starts_with(title)).collect()
}

/// The largest magnitude of series `label` over the panels titled `title`.
fn peak_of(figure: &Figure, title: &str, label: &str) -> f64 {
    let series: Vec<_> =
        panels(figure, title).into_iter().flat_map(|p| p.series()).filter(|s| s.label == label).collect();
    assert_eq!(series.len(), 1, "one series {label:?} in {title:?}");
    series[0].peak()
}

/// The SVG of `figure` holds every panel's title and axis labels (as text, XML-escaped
/// or not) and a legend entry per series.
fn rendered_with_its_labels(name: &str, figure: &Figure) {
    let text = svg(figure).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{name}");
    let has = |s: &str| {
        let escaped = s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
        text.contains(s)
            || text.contains(&escaped)
            || text.contains(&escaped.replace('\'', "&apos;"))
            || text.contains(&escaped.replace('\'', "&#39;"))
    };
    for p in &figure.panels {
        for label in [&p.title, &p.x_label, &p.y_label] {
            assert!(has(label), "{name}: {label:?} is not in the SVG");
        }
        for s in p.series().iter().take(14) {
            assert!(has(&s.label), "{name}: the legend {:?} is not in the SVG", s.label);
        }
    }
}

/// Whether the panel's ranges give a unit the same length on both axes.
fn one_to_one(panel: &Panel) -> bool {
    let (x, y) = panel_ranges(panel, 1.0);
    let (w, h) = plot_pixels(SVG_WIDTH, 1.0);
    ((x[1] - x[0]) / w - (y[1] - y[0]) / h).abs() <= 1e-9 * (x[1] - x[0]) / w
}

#[test]
fn every_scenario_figure_shows_the_summary_peaks_and_its_events() {
    let degrees = 180.0 / std::f64::consts::PI;
    for (name, _) in Scenario::list() {
        let (s, figure, figures) = run_figure(&name);
        let figure_of = |n: &str| figures.iter().find(|f| f.0 == n).unwrap_or_else(|| panic!("{name}: {n}")).1;
        assert_eq!(figure.title, s.description, "{name}: the title is the description, said once");
        assert_eq!(figure.subtitle, [format!("knuckle simulate {name}")]);
        axes_are_labelled(&name, &figure);
        rendered_with_its_labels(&name, &figure);
        // The summary's peaks (from the steps) are the figure's, to rounding.
        for (peak, title, label, scale) in [
            ("peak_theta2_ddot_rad_s2", "angular accelerations", "theta2 (lower arm)", degrees),
            ("peak_theta3_ddot_rad_s2", "angular accelerations", "theta3 (upper arm)", degrees),
            ("peak_theta1_dot_rad_s", "joint rates", "theta1 (slew)", degrees),
            ("peak_lower_motor_current_A", "motor currents", "lower", 1.0),
            ("peak_upper_motor_current_A", "motor currents", "upper", 1.0),
            ("peak_slew_motor_current_A", "motor currents", "slew", 1.0),
        ] {
            let (want, got) = (figure_of(peak) * scale, peak_of(&figure, title, label));
            assert!(
                (got - want).abs() <= 1e-12 * want.abs(),
                "{name}: {peak} {want} in the summary, {got} in the figure"
            );
        }
        let titles: Vec<&str> = figure.panels.iter().map(|p| p.title.as_str()).collect();
        if s.hoist.is_some() {
            let tension = peak_of(&figure, "wire tension at the tip", "tension");
            assert_eq!(tension, figure_of("peak_wire_tension"), "{name}: the peak tension");
            for t in
                ["wire length (tip to load) and on the reel", "brake signal", "brake torque", "winch motor current"]
            {
                assert!(titles.contains(&t), "{name}: no {t:?} panel in {titles:?}");
            }
        }
        // An arm that moves: the tip's path, at one scale.
        let tip = panels(&figure, "tip path in the arm's plane");
        let arm_moves =
            panels(&figure, "joint angles").iter().flat_map(|p| p.series()).skip(1).any(|s| s.range() > 0.1);
        assert_eq!(tip.len(), usize::from(arm_moves), "{name}: a tip path exactly when an arm moves");
        if let Some(p) = tip.first() {
            assert!(p.equal_aspect && one_to_one(p), "{name}: the tip path at 1:1");
            assert_eq!((p.x_label.as_str(), p.y_label.as_str()), ("tip y [m]", "tip z [m]"));
        }
        // Events on every time axis: the stop switch of a run that stops there, the
        // motors' failures.
        let marks: Vec<String> = match &figure.panels[0].content {
            Content::Curves { marks, .. } => marks.iter().map(|m| m.label.clone()).collect(),
            _ => unreachable!("time panels first"),
        };
        if s.stop_at.is_some() {
            assert!(marks.iter().any(|m| m.ends_with("stop trips")), "{name}: the stop's trip marked, {marks:?}");
        }
        for (motor, failure) in ["lower", "upper", "slew"].iter().zip(s.motor_failures) {
            let label = format!("{motor} motor fails");
            assert_eq!(failure.is_some(), marks.contains(&label), "{name}: {label}");
        }
    }
}

#[test]
fn a_spike_of_one_step_survives_the_figure() {
    // Lab test 1's 42.4 deg/s² on the lower arm lasts one step at 0.99 s; the figure of
    // 700 bins over 15 s used to draw it at about 23.
    let (_, figure, figures) = run_figure("lab-test-1");
    let peak = figures.iter().find(|f| f.0 == "peak_theta2_ddot_rad_s2").unwrap().1.to_degrees();
    assert!((peak - 42.4).abs() < 0.05, "{peak}");
    assert!((peak_of(&figure, "angular accelerations", "theta2 (lower arm)") - peak).abs() < 1e-9);
    // A split axis: theta3's rate is far below theta2's.
    let rates = panels(&figure, "joint rates");
    assert_eq!(rates.len(), 2, "the joint rates split");
    assert!(rates[0].notes[0].starts_with("split axis") && rates[1].title.contains("continued"));
}

#[test]
fn every_study_figure_labels_its_curves_with_units_and_marks_its_points() {
    for (name, _) in Study::list() {
        let study = Study::built_in(&name).unwrap();
        let result = sweep(&study, &[], SweepOptions::default()).unwrap();
        let Some(figure) = result.figure(&study, "") else {
            assert_eq!(name, "lift-height", "only a single pose has no figure");
            continue;
        };
        assert_eq!(figure.title, study.description, "{name}: the title said once");
        axes_are_labelled(&name, &figure);
        rendered_with_its_labels(&name, &figure);
        for p in &figure.panels {
            for s in p.series().iter().filter(|s| s.style != Style::Crosses) {
                if !study.vary.is_empty() {
                    assert!(s.label.contains(" = "), "{name}: legend {:?} names its value", s.label);
                }
            }
        }
        let curves = study.configurations.len() * study.grid_count();
        match name.as_str() {
            "workspace" | "tilting-moment" => {
                let regions = panels(&figure, "tip region");
                let maps = panels(&figure, "tilting moment");
                assert_eq!((regions.len(), maps.len()), (curves, curves), "{name}: a workspace and a map per curve");
                for p in regions {
                    let Content::Regions { classes, cells } = &p.content else { panic!("{name}: regions") };
                    assert!(p.equal_aspect && one_to_one(p), "{name}: the workspace at 1:1");
                    let colours: std::collections::HashSet<_> = classes.iter().map(|c| c.1).collect();
                    assert_eq!(colours.len(), classes.len(), "{name}: a colour per limit");
                    assert!(classes.len() >= 3 && !cells.is_empty());
                    assert_eq!(classes[0].0, "within the strokes");
                }
                // The map's largest value is the largest tilting moment of its curve.
                let largest = result.statics.iter().flatten().map(|p| p.tilting_moment).fold(0.0, f64::max);
                let map_largest = maps
                    .iter()
                    .map(|p| match &p.content {
                        Content::ColourMap { values, value_label, .. } => {
                            assert_eq!(value_label, "tilting moment [kN m]");
                            values.iter().flatten().copied().filter(|v| v.is_finite()).fold(0.0, f64::max)
                        }
                        _ => panic!("{name}: a colour map"),
                    })
                    .fold(0.0, f64::max);
                assert!(
                    (map_largest * 1e3 - largest).abs() < 1e-9 * largest,
                    "{name}: {map_largest} kN m vs {largest} N m"
                );
            }
            "drive-sizing" => {
                assert_eq!(figure.panels[0].x_label, "LAGR [1]");
                let travel = figure.panels[0].series();
                assert_eq!(travel.len(), 4, "a curve per C_Limit");
                assert!(travel.iter().all(|s| s.style == Style::LineAndMarkers), "discrete points marked");
                assert_eq!(travel[0].label, "C_Limit = 5 A");
                assert!(
                    figure.panels[0].notes.iter().any(|n| n.contains("no travel time")),
                    "points without one listed"
                );
            }
            _ => {
                // The chapter 5 sweeps: force, length and elongation over one angle.
                let force = panels(&figure, "(a)");
                assert!(!force.is_empty(), "{name}: a force panel");
                assert_eq!(force[0].y_label, "force per actuator [N]");
                let drawn: usize =
                    force.iter().map(|p| p.series().iter().filter(|s| s.style != Style::Crosses).count()).sum();
                assert_eq!(drawn % curves, 0, "{name}: every curve drawn ({drawn} for {curves})");
                let outside = result.statics.iter().flatten().filter(|p| !p.within_strokes).count();
                let crossed: usize = force
                    .iter()
                    .flat_map(|p| p.series())
                    .filter(|s| s.style == Style::Crosses)
                    .map(|s| s.points.len())
                    .sum();
                // Each point outside the strokes crossed once, on the force curve it lies on.
                assert_eq!(crossed, outside, "{name}: {outside} outside, {crossed} crossed");
                if outside > 0 {
                    assert!(
                        force.iter().flat_map(|p| &p.notes).any(|n| n.contains("outside the strokes at theta")),
                        "{name}"
                    );
                }
                assert!(!panels(&figure, "(b)").is_empty(), "{name}: length and elongation");
            }
        }
    }
}

#[test]
fn fig_5_3_splits_the_curve_that_squashed_the_others() {
    let study = Study::built_in("fig-5.3").unwrap();
    let figure = sweep(&study, &[], SweepOptions::default()).unwrap().figure(&study, "").unwrap();
    let force = panels(&figure, "(a) lower actuator force");
    let labels = |p: &Panel| {
        p.series().iter().filter(|s| s.style != Style::Crosses).map(|s| s.label.clone()).collect::<Vec<_>>()
    };
    assert_eq!(labels(force[0]), ["h = 0.1 m"], "h = 0.1 m (15.9 kN) alone");
    assert_eq!(labels(force[1]).len(), 9);
    assert!(force[0].series().iter().find(|s| s.label == "h = 0.1 m").unwrap().peak() > 15_000.0);
}

#[test]
fn figures_render_as_svg_and_as_png_at_300_dpi() {
    let (_, figure, _) = run_figure("lab-test-3");
    let text = svg(&figure).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    for p in &figure.panels {
        assert!(text.contains(&p.title) && text.contains(&p.y_label), "{} in the SVG", p.title);
    }
    let bytes = png(&figure).unwrap();
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    assert_eq!(info.width, (SVG_WIDTH as f64 * PNG_SCALE).round() as u32, "160 mm at 300 dpi");
    let dims = info.pixel_dims.expect("a pHYs chunk");
    assert_eq!((dims.xppu, dims.unit), (11811, png::Unit::Meter), "300 dpi");
    assert!((info.width as f64 / 11811.0 * 1e3 - 160.0).abs() < 0.1, "160 mm wide");
}

#[test]
fn an_unknown_format_is_refused_with_the_formats_there_are() {
    let tmp = tempfile::Builder::new().prefix("knuckle-figure-format").tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["simulate", "lab-test-1", "--format", "pdf", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("'pdf'") && err.contains("svg, png, both"), "{err}");
    assert!(!out.exists(), "nothing written");
    // Both formats: the PNG and the SVG side by side, in the manifest with their hashes.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_knuckle"))
        .args(["simulate", "lab-test-3", "--format", "both", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("lab-test-3.json")).unwrap()).unwrap();
    let files: Vec<&str> =
        manifest["outputs"].as_array().unwrap().iter().map(|f| f["file"].as_str().unwrap()).collect();
    assert_eq!(files, ["lab-test-3.csv", "lab-test-3.svg", "lab-test-3.png"]);
    assert!(std::fs::read(out.join("lab-test-3.png")).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn points_that_cannot_be_evaluated_are_drawn_and_listed() {
    // Fig. 5.2's geometry with the lower actuator's top pin below the arm by the joint's
    // height (u = h = 0.45 m) and as far along it as the base pin (b = a = 0.5 m): at
    // theta2 = 0 the two pins meet, the actuator has no length and the pose no statics.
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/studies/fig-5.2.toml"))
        .unwrap()
        .replace("name = \"fig-5.2\"", "name = \"singular\"")
        .replace("u = 0.3\n", "u = 0.45\n")
        .replace("from = 0.0\nstep = 0.05\ncount = 10", "from = 0.5\nstep = 0.1\ncount = 2")
        .replace(
            "theta2_deg = { from = 5.0, to = 85.0, step = 0.5 }",
            "theta2_deg = { from = 0.0, to = 40.0, step = 5.0 }",
        );
    let tmp = tempfile::Builder::new().prefix("knuckle-figure-singular").tempdir().unwrap();
    let path = tmp.path().join("singular.toml");
    std::fs::write(&path, text).unwrap();
    let study = Study::read(&path).unwrap();
    let result = sweep(&study, &[], SweepOptions::default()).unwrap();
    assert_eq!(result.failed, 1, "the pose at 0 deg of a = 0.5 m fails");
    let figure = result.figure(&study, "").unwrap();
    let force = &panels(&figure, "(a)")[0];
    let unevaluable = force.series().iter().find(|s| s.label.starts_with("not evaluable")).expect("drawn");
    assert_eq!(unevaluable.points, [(0.0, 0.0)]);
    assert!(force.notes.iter().any(|n| n == "a = 0.5 m: not evaluable at theta2 = 0 deg"), "{:?}", force.notes);
    assert!(force.series().iter().filter(|s| s.label.starts_with("a = ")).all(|s| s.style == Style::LineAndMarkers));
}
