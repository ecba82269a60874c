//! A static study's replay page (`sweep --replay`): the same viewer, its slider stepping
//! through the study's points, each posed with the geometry of its curve (configuration
//! and varied values, [`crate::study::statics::StaticModel::values_at`]), every tip a dot
//! coloured by whether the pose is within the strokes.

use super::{geometry, html, significant, ReplayData, Resampling};
use crate::study::statics::StaticModel;
use crate::study::sweep::SweepResult;
use crate::study::{Study, StudyKind};

/// The page of `study` run with `overrides` into `result`; `None` for a scenario study
/// or a single pose (nothing to step through).
pub fn study_page(study: &Study, overrides: &[(String, f64)], result: &SweepResult) -> Result<Option<String>, String> {
    if study.kind != StudyKind::Static || study.pose_count() < 2 || result.statics.len() != study.point_count() {
        return Ok(None);
    }
    let spec = crate::spec::crane();
    let models = (0..study.configurations.len())
        .map(|c| StaticModel::new(study, c, overrides))
        .collect::<Result<Vec<_>, _>>()?;
    let curves = study.configurations.len() * study.grid_count();
    let mut geometries: Vec<Option<geometry::Geometry>> = vec![None; curves];
    let n = study.point_count();
    let mut q: Vec<Vec<f64>> = (0..3).map(|_| Vec::with_capacity(n)).collect();
    let mut geometry_of = Vec::with_capacity(n);
    for i in 0..n {
        let p = study.point(i);
        let curve = p.series;
        if geometries[curve].is_none() {
            let values = models[p.configuration].values_at(study, &p);
            let value = |name: &str| spec.info.parameter_index(name).map(|k| values[k]);
            geometries[curve] = Some(geometry::geometry(spec.source, &value)?);
        }
        for (k, angle) in p.q().iter().enumerate() {
            q[k].push(significant(*angle, 12));
        }
        geometry_of.push(curve);
    }
    let geometries: Vec<geometry::Geometry> = geometries.into_iter().flatten().collect();
    let labels = (0..curves).map(|c| crate::study::figure::series_legend(study, c)).collect();
    let within = result.statics.iter().map(|p| p.as_ref().map(|p| u8::from(p.within_strokes))).collect();
    let data = ReplayData {
        name: study.name.clone(),
        title: format!("{}: {}", study.name, study.description),
        overrides: crate::io::manifest::Overrides::new(None, overrides, None, &[]).text(),
        geometry: geometries[0].clone(),
        t: Vec::new(),
        q,
        tension: None,
        load: None,
        slack: None,
        wire: None,
        stops: Vec::new(),
        plot: Vec::new(),
        resampled: Resampling { rate_hz: 0.0, rows: n, kept: n },
        mode: Some("points"),
        geometries: Some(geometries),
        geometry_of: Some(geometry_of),
        labels: Some(labels),
        within: Some(within),
    };
    Ok(Some(html(&data)))
}
