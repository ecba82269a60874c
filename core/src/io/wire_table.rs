//! The wire's table beside a run's CSV: `NAME.wire.csv`, written by `knuckle simulate`
//! where the load hangs on the wire, one row per row of `NAME.csv` (the same times), as a
//! lumped line code writes a line's nodes beside its main output. Its columns are
//! `time_s`, then for each element j = 1…N (element j joins node j−1 to node j, node 0
//! being the tip, node N the load): `nodeJ_x_m`, `nodeJ_y_m`, `nodeJ_z_m` (world frame,
//! z up), `elementJ_tension_N` and `elementJ_slack_1` (0/1: stretch ≤ 0). The number of
//! elements is the run's `NWE`, so the table has its own header rather than columns of
//! the one output table ([`crate::io::outputs`]), whose columns every run shares. The
//! manifest lists it with its SHA-256 like the CSV; the replay draws the wire from it.

use std::path::{Path, PathBuf};

use crate::io::compare::{CompareError, ComparedRun};
use crate::mechanics::wire::WireShape;

/// The table's file name beside the run `name`'s CSV.
pub fn file_name(name: &str) -> String {
    format!("{name}.wire.csv")
}

/// The table's path beside the run's CSV `csv` (`NAME.csv` → `NAME.wire.csv`).
pub fn path_beside(csv: &Path) -> PathBuf {
    csv.with_extension("wire.csv")
}

/// The header of a wire of `elements` elements.
pub fn header(elements: usize) -> Vec<String> {
    let mut h = vec!["time_s".to_string()];
    for j in 1..=elements {
        h.extend(["x", "y", "z"].map(|a| format!("node{j}_{a}_m")));
        h.push(format!("element{j}_tension_N"));
        h.push(format!("element{j}_slack_1"));
    }
    h
}

/// The row of `shape` at time `t` \[s\], in [`header`] order.
pub fn values(t: f64, shape: &WireShape) -> impl Iterator<Item = f64> + '_ {
    let elements = shape.nodes.iter().zip(&shape.tensions).zip(&shape.slack);
    std::iter::once(t)
        .chain(elements.flat_map(|((p, &tension), &slack)| [p.x, p.y, p.z, tension, if slack { 1.0 } else { 0.0 }]))
}

/// A run's wire table read back.
#[derive(Debug, Clone, PartialEq)]
pub struct WireTable {
    /// The rows' times \[s\].
    pub t: Vec<f64>,
    /// Each node's x, y and z per row \[m\] (nodes 1…N).
    pub nodes: Vec<[Vec<f64>; 3]>,
    /// Each element's tension per row \[N\].
    pub tensions: Vec<Vec<f64>>,
    /// Each element's slack flag per row (0/1).
    pub slack: Vec<Vec<f64>>,
}

/// The wire table of `run`, if its manifest lists one: read and checked against the
/// manifest's SHA-256, its header against [`header`], and its times against the CSV's row
/// for row.
pub fn read(run: &ComparedRun) -> Result<Option<WireTable>, CompareError> {
    let path = path_beside(&run.csv);
    let Some((names, columns)) = crate::io::compare::read_listed_table(run, &path)? else {
        return Ok(None);
    };
    let wrong = |line: u64, why: String| CompareError::Csv { path: path.clone(), line, why };
    let elements = names.len().saturating_sub(1) / 5;
    if names != header(elements) || elements == 0 {
        return Err(wrong(
            1,
            "not a wire table's header (time_s, then nodeJ_x_m … elementJ_slack_1 per element)".into(),
        ));
    }
    let t = columns[0].clone();
    let times = run.column("time_s").unwrap_or_default();
    if let Some(row) = (0..t.len().max(times.len())).find(|&i| t.get(i) != times.get(i)) {
        return Err(wrong(row as u64 + 2, format!("its rows are not the CSV's (row {} differs in time_s)", row + 1)));
    }
    let column = |j: usize, k: usize| columns[1 + 5 * j + k].clone();
    Ok(Some(WireTable {
        t,
        nodes: (0..elements).map(|j| [column(j, 0), column(j, 1), column(j, 2)]).collect(),
        tensions: (0..elements).map(|j| column(j, 3)).collect(),
        slack: (0..elements).map(|j| column(j, 4)).collect(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn a_row_has_a_value_per_column() {
        let shape = WireShape {
            nodes: vec![Vector3::new(1.0, 2.0, 3.0), Vector3::new(4.0, 5.0, 6.0)],
            tensions: vec![10.0, 0.0],
            slack: vec![false, true],
        };
        let row: Vec<f64> = values(0.5, &shape).collect();
        assert_eq!(row, [0.5, 1.0, 2.0, 3.0, 10.0, 0.0, 4.0, 5.0, 6.0, 0.0, 1.0]);
        let h = header(2);
        assert_eq!(h.len(), row.len());
        assert_eq!(h[1..6], ["node1_x_m", "node1_y_m", "node1_z_m", "element1_tension_N", "element1_slack_1"]);
        assert_eq!(path_beside(Path::new("out/pendulum-follow.csv")), Path::new("out/pendulum-follow.wire.csv"));
    }
}
