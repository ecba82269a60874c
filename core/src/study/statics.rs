//! The statics of one study point (section 5.3, figs. 5.2-5.13 and 5.28): the actuator
//! lengths and their elongation from the retracted stroke, the actuator forces that hold
//! the crane and its load at rest, the tip's position, the tilting moment and axial
//! force on the slewing ring (section 5.6.1), and whether the pose is inside the strokes. Through the generated parametric module: a changed geometry needs no rebuild.
//!
//! The forces solve Gᵀ F = −τ_g (the generated gravity force τ_g, which holds the load
//! `m0` at the tip, and the generated link-length gradients G = ∂ℓ/∂q), the virtual-work
//! balance of the arm coordinates; the lower link's force is shared by its `n_lower`
//! actuators. Positive forces push (extend the actuator).

use crate::spec::{crane, param};
use crate::study::{Point, Study};

/// The spec values of one configuration of a study, before the varied parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticModel {
    /// The spec values (configuration, `[parameters]`, overrides, load).
    pub values: Vec<f64>,
    /// Index in the spec's values of each varied parameter and its tied ones.
    pub varied: Vec<Vec<usize>>,
}

/// What a study computes at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticPoint {
    /// Pin-to-pin length of the lower and upper actuator \[m\].
    pub lengths: [f64; 2],
    /// Elongation from the retracted (shortest) length, `A1Min` / `A2Min` \[m\].
    pub elongations: [f64; 2],
    /// Force of each lower actuator (the link's force over `n_lower`) and of the upper
    /// actuator that holds the pose \[N\], positive pushing.
    pub forces: [f64; 2],
    /// The tip's position \[m\] (world frame, z up from the base).
    pub tip: [f64; 3],
    /// The tip's horizontal distance from the slew axis \[m\].
    pub reach: f64,
    /// Tilting moment on the base \[N m\]: the moment of every mass's weight (load
    /// included) about the horizontal axis through the slewing ring's centre (the world
    /// origin), g·|Σ m r_xy| from the generated first mass moment.
    pub tilting_moment: f64,
    /// Axial force on the slewing ring \[N\]: the weight of everything it carries, g·Σ m.
    pub axial_force: f64,
    /// The strokes `[min, max]` of the lower and upper actuator at this point \[m\]
    /// (`A1Min`, `A1Max`, `A2Min`, `A2Max`).
    pub strokes: [[f64; 2]; 2],
    /// Whether both actuators are within their strokes.
    pub within_strokes: bool,
}

/// The indices of the stroke limits `[min, max]` of each link, lower then upper.
fn strokes() -> [[usize; 2]; 2] {
    let p = param();
    [[p.A1Min, p.A1Max], [p.A2Min, p.A2Max]]
}

impl StaticModel {
    /// The model of configuration `c` of `study` with the command line's `overrides`
    /// (applied after the study's `[parameters]`). `Err` says why the values are not
    /// admissible.
    pub fn new(study: &Study, c: usize, overrides: &[(String, f64)]) -> Result<StaticModel, String> {
        let info = study.configurations[c].info();
        let mut values = info.values.to_vec();
        let spec = crane().info;
        let index = |name: &str| -> Result<usize, String> {
            spec.parameter_index(name).ok_or_else(|| {
                if crate::sim::parameters::drive_parameter_index(name).is_some() {
                    format!("`{name}` is a drive parameter: it does not enter a static study")
                } else {
                    format!("unknown parameter `{name}`")
                }
            })
        };
        for (name, v) in study.parameters.iter().chain(overrides) {
            values[index(name)?] = *v;
        }
        values[param().m0] = study.load;
        let mut varied = Vec::new();
        for v in &study.vary {
            let mut at = vec![index(&v.parameter)?];
            for t in &v.tied {
                at.push(index(t)?);
            }
            varied.push(at);
        }
        // Every value of every varied parameter must be admissible (each checked with the
        // other varied parameters at their first values; the ranges are per parameter).
        let model = StaticModel { values, varied };
        let mut first = model.values.clone();
        for (j, vary) in study.vary.iter().enumerate() {
            for &i in &model.varied[j] {
                first[i] = vary.values[0];
            }
        }
        for (j, vary) in study.vary.iter().enumerate() {
            for &value in &vary.values {
                let mut v = first.clone();
                for &i in &model.varied[j] {
                    v[i] = value;
                }
                spec.check_values(&v)
                    .map_err(|e| format!("configuration {}: {e}", study.configurations[c].info().name))?;
            }
        }
        Ok(model)
    }

    /// The spec values at `point` of `study`.
    pub fn values_at(&self, study: &Study, point: &Point) -> Vec<f64> {
        let mut v = self.values.clone();
        for (j, vary) in study.vary.iter().enumerate() {
            for &i in &self.varied[j] {
                v[i] = vary.values[point.values[j]];
            }
        }
        v
    }

    /// The statics at `point` of `study`; `Err` if the pose cannot be evaluated (an
    /// impossible geometry) or the arms cannot be held there.
    pub fn evaluate(&self, study: &Study, point: &Point) -> Result<StaticPoint, String> {
        evaluate(&self.values_at(study, point), point)
    }
}

/// The statics at `point` with the spec `values` (those of its configuration and grid
/// point, [`StaticModel::values_at`]): [`StaticModel::evaluate`] for a caller that keeps
/// the values from one point to the next of the same curve.
pub fn evaluate(values: &[f64], point: &Point) -> Result<StaticPoint, String> {
    let q = point.q();
    let mut k = crate::kinematics::Statics::default();
    (crane().functions.statics)(&q, values, &mut k).map_err(|e| e.to_string())?;
    let forces = crate::mechanics::static_link_forces(&k.link_length_gradients, &k.gravity)
        .ok_or("the actuators cannot hold this pose (singular link geometry)")?;
    let lengths = [k.link_lengths[0], k.link_lengths[1]];
    let tip = k.point_positions[crate::spec::TIP];
    let strokes = strokes().map(|limits| limits.map(|i| values[i]));
    Ok(StaticPoint {
        lengths,
        elongations: [lengths[0] - values[param().A1Min], lengths[1] - values[param().A2Min]],
        forces: [forces[0] / values[param().n_lower], forces[1]],
        tip: [tip.x, tip.y, tip.z],
        reach: tip.xy().norm(),
        tilting_moment: values[param().g] * k.mass_moment.xy().norm(),
        axial_force: values[param().g] * k.total_mass,
        strokes,
        within_strokes: outside_stroke(lengths, strokes).is_none(),
    })
}

/// The first actuator (0 lower, 1 upper) whose length is outside its stroke, and
/// whether it is beyond the upper end; `None` inside both.
pub(crate) fn outside_stroke(lengths: [f64; 2], strokes: [[f64; 2]; 2]) -> Option<(usize, bool)> {
    (0..2).find_map(|j| {
        let [min, max] = strokes[j];
        if lengths[j] < min {
            Some((j, false))
        } else if lengths[j] > max {
            Some((j, true))
        } else {
            None
        }
    })
}

/// Why a point is outside the strokes, naming the actuator and its limit; `None` inside.
pub fn stroke_violation(point: &StaticPoint) -> Option<String> {
    let names = ["lower", "upper"];
    let limits = [["A1Min", "A1Max"], ["A2Min", "A2Max"]];
    outside_stroke(point.lengths, point.strokes).map(|(j, upper)| {
        let (sign, k) = if upper { (">", 1) } else { ("<", 0) };
        format!("{} actuator {:.4} m {sign} {} {:.4} m", names[j], point.lengths[j], limits[j][k], point.strokes[j][k])
    })
}
