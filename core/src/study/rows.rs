//! The rows of a study's CSV: its columns (each parameter's with its unit), one point's
//! row with the numbers the summary takes from it (a static point's statics, a scenario
//! point's run and key figures, a failed point's reason), and the spec values of the
//! curve being evaluated, kept from point to point. The rows are written here, not by
//! the csv crate: the study format quotes its text fields always (`"ok"`, an empty
//! protocol `""`, docs/studies.md) and leaves its numbers and `NaN` bare, a style per
//! field that the csv crate's writer does not offer (it quotes every field, only the
//! fields that need it, or every field that is not a number, the configuration's name
//! among them).
//! The merge reads them back with the csv crate (`study::merge`).

use std::fmt::Write as _;

// A number as a CSV field, as the runs' CSVs write it.
use knuckle_naming::Decimal as Num;

use crate::study::statics::{stroke_violation, StaticModel, StaticPoint};
use crate::study::{Point, Study, StudyKind};

/// The CSV column of a parameter's value, with its unit: `h_m`, `LAGR_1`, `I_1z_kg_m2`.
fn column(name: &str) -> String {
    let unit = crate::sim::parameters::parameter_unit(name).unwrap_or("1");
    let unit: String = unit.replace('^', "").split_whitespace().collect::<Vec<_>>().join("_").replace('/', "_per_");
    format!("{name}_{unit}")
}

/// The columns of a study's CSV.
pub fn header(study: &Study) -> String {
    let mut h = String::from("point,configuration");
    for v in &study.vary {
        h.push(',');
        h.push_str(&column(&v.parameter));
    }
    if study.kind == StudyKind::Scenario {
        h.push_str(",simulated_s,travel_time_s,peak_lower_motor_current_A,peak_upper_motor_current_A,");
        h.push_str("peak_slew_motor_current_A,rms_tracking_error_m,peak_wire_tension_N,status\n");
        return h;
    }
    h.push_str(",protocol,theta1_deg,theta2_deg,theta3_deg,lower_actuator_length_m,upper_actuator_length_m,");
    h.push_str(
        "lower_actuator_elongation_m,upper_actuator_elongation_m,lower_actuator_force_N,upper_actuator_force_N,",
    );
    h.push_str("tip_x_m,tip_y_m,tip_z_m,reach_m,tilting_moment_Nm,axial_force_N,within_strokes,status\n");
    h
}

/// A computed value as its field: below 1e-12 of its SI unit written as `0` (the
/// study's points are independent, so the scale is the unit's, not the column's).
fn computed(v: f64) -> Num {
    Num::denoised(v, 1.0)
}

/// A CSV field in quotes, quotes doubled.
fn quoted(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

/// One point's row and its numbers for the summary: (series, forces, tip z and reach
/// when inside the strokes, failed, outside).
pub(super) struct Row {
    /// Curve and protocol: series · protocols + protocol.
    pub(super) series: usize,
    pub(super) forces: Option<[f64; 2]>,
    pub(super) tip: Option<[f64; 2]>,
    /// The tilting moment, inside the strokes.
    pub(super) tilting: Option<f64>,
    /// A scenario run's figures.
    pub(super) figures: Option<crate::io::summary::Figures>,
    /// A scenario run's solver: its tolerances and what it did.
    pub(super) solver: Option<(crate::sim::solver::Tolerances, crate::sim::solver::SolverStatistics)>,
    /// A static point's statics.
    pub(super) statics: Option<crate::study::statics::StaticPoint>,
    pub(super) failed: bool,
    pub(super) outside: bool,
}

impl Row {
    /// The row of a point of curve `series` that failed: nothing to summarize.
    fn failed(series: usize) -> Row {
        Row {
            series,
            forces: None,
            tip: None,
            tilting: None,
            figures: None,
            solver: None,
            statics: None,
            failed: true,
            outside: false,
        }
    }
}

/// A scenario study's row: the scenario run at point `i`, its key figures.
pub(super) fn scenario_row(study: &Study, overrides: &[(String, f64)], i: usize, out: &mut String) -> Row {
    use crate::io::summary::Summary;
    use crate::scenario::run::{run_streamed, RunOptions};
    let p = study.point(i);
    let t = out;
    let _ = write!(t, "{},{}", i, study.configurations[p.configuration].info().name);
    for (j, v) in study.vary.iter().enumerate() {
        let _ = write!(t, ",{}", Num::new(v.values[p.values[j]]));
    }
    let series = p.series;
    let failed = |t: &mut String, why: String| {
        t.push_str(&",NaN".repeat(7));
        let _ = writeln!(t, ",{}", quoted(&format!("failed: {why}")));
        Row::failed(series)
    };
    let scenario = study.scenario.as_ref().expect("a scenario study");
    let model = match study.scenario_model(&p, overrides) {
        Ok(m) => m,
        Err(why) => return failed(t, why),
    };
    let mut summary = Summary::new(scenario);
    let options = RunOptions { output_interval: None, ..RunOptions::default() };
    let stats = match run_streamed(scenario, &model, options, |s, _| {
        summary.add(s);
        Ok(())
    }) {
        Ok(stats) => stats,
        Err(e) => return failed(t, e.to_string()),
    };
    let f = summary.figures();
    let opt = |v: Option<f64>| v.map_or("NaN".to_string(), |v| computed(v).to_string());
    let [a, b, c] = f.peak_currents.map(computed);
    let _ = writeln!(
        t,
        ",{},{},{a},{b},{c},{},{},\"ok\"",
        computed(f.simulated),
        opt(f.travel),
        opt(f.rms_tracking_error),
        opt(f.peak_tension)
    );
    Row {
        series,
        forces: None,
        tip: None,
        tilting: None,
        figures: Some(f),
        solver: Some((stats.tolerances, stats.solver)),
        statics: None,
        failed: false,
        outside: false,
    }
}

/// A static study's row: the statics at `p` (`curve` keeps its values).
pub(super) fn row(study: &Study, curve: &mut CurveValues, p: &Point, out: &mut String) -> Row {
    let i = p.index;
    let t = out;
    let _ = write!(t, "{},{}", i, study.configurations[p.configuration].info().name);
    for (j, v) in study.vary.iter().enumerate() {
        let _ = write!(t, ",{}", Num::new(v.values[p.values[j]]));
    }
    let [a, b, c] = p.degrees.map(Num::new);
    let _ = write!(t, ",{},{a},{b},{c}", quoted(&study.protocols[p.protocol].label));
    match curve.evaluate(study, p) {
        Ok(s) => {
            let status = match stroke_violation(&s) {
                None => "ok".to_string(),
                Some(why) => format!("outside the strokes: {why}"),
            };
            let _ = writeln!(
                t,
                ",{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                computed(s.lengths[0]),
                computed(s.lengths[1]),
                computed(s.elongations[0]),
                computed(s.elongations[1]),
                computed(s.forces[0]),
                computed(s.forces[1]),
                computed(s.tip[0]),
                computed(s.tip[1]),
                computed(s.tip[2]),
                computed(s.reach),
                computed(s.tilting_moment),
                computed(s.axial_force),
                u8::from(s.within_strokes),
                quoted(&status)
            );
            Row {
                series: p.series * study.protocols.len() + p.protocol,
                forces: Some(s.forces),
                tip: s.within_strokes.then_some([s.tip[2], s.reach]),
                tilting: s.within_strokes.then_some(s.tilting_moment),
                figures: None,
                solver: None,
                statics: Some(s),
                failed: false,
                outside: !s.within_strokes,
            }
        }
        Err(why) => {
            t.push_str(&",NaN".repeat(13));
            let _ = writeln!(t, ",0,{}", quoted(&format!("failed: {why}")));
            Row::failed(p.series * study.protocols.len() + p.protocol)
        }
    }
}

/// The spec values of the curve being evaluated, set again only when a point is on
/// another curve (the points of a curve are consecutive).
pub(super) struct CurveValues<'a> {
    models: &'a [StaticModel],
    series: usize,
    values: Vec<f64>,
}

impl<'a> CurveValues<'a> {
    pub(super) fn new(models: &'a [StaticModel]) -> CurveValues<'a> {
        CurveValues { models, series: usize::MAX, values: Vec::new() }
    }

    /// The statics at `p`.
    pub(super) fn evaluate(&mut self, study: &Study, p: &Point) -> Result<StaticPoint, String> {
        if p.series != self.series {
            self.values = self.models[p.configuration].values_at(study, p);
            self.series = p.series;
        }
        crate::study::statics::evaluate(&self.values, p)
    }
}
