//! Ranges of values as study files give them (`from`, `step`, `count`, or `from`, `to`,
//! `step` of an angle), counted before they are made, and made without the step's
//! binary rounding; the poses of a protocol from its three angles' ranges.

/// `x` rounded to 12 significant digits: `from + i·step` without the binary rounding
/// of the step (0.1 + 2·0.1 is 0.3, not 0.30000000000000004).
fn tidy(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(11 - x.abs().log10().floor() as i32);
    let y = (x * scale).round() / scale;
    if y.is_finite() {
        y
    } else {
        x
    }
}

/// A `{ from, to, step }` range of angles (or one angle), before its values are made.
#[derive(Debug, Clone, Copy)]
pub(super) struct AngleRange {
    pub(super) from: f64,
    pub(super) step: f64,
    pub(super) count: usize,
}

impl AngleRange {
    pub(super) fn values(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.count).map(|k| tidy(self.from + self.step * k as f64))
    }
}

/// The poses of one protocol: θ1 slowest, θ3 fastest [deg].
pub(super) fn poses_of([a1, a2, a3]: &[AngleRange; 3]) -> Vec<[f64; 3]> {
    let mut poses = Vec::with_capacity(a1.count * a2.count * a3.count);
    for t1 in a1.values() {
        for t2 in a2.values() {
            for t3 in a3.values() {
                poses.push([t1, t2, t3]);
            }
        }
    }
    poses
}
