//! Shards of a sweep and their merge: the manifest published beside each shard's CSV
//! (the study's text and options it was made with, its range of points, its CSV's
//! SHA-256), and `sweep merge`, which joins only shards of one sweep and checks every
//! row against their manifests (docs/limits.md).

use std::path::{Path, PathBuf};

use crate::study::sweep::{header, shard_file};
use crate::study::Study;

/// What a shard's CSV is, written beside it as `NAME.shard-K-of-N.json` and published
/// with it: `sweep merge` joins only shards whose manifests agree (one study text, one
/// set of overrides, one knuckle) and whose CSVs are what their manifests say.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardManifest {
    /// The version of knuckle that computed it.
    pub knuckle: String,
    /// The frames and orders its CSV follows ([`crate::io::manifest::CONVENTIONS`]).
    pub conventions: String,
    /// The kinematics spec it was computed with.
    pub spec: crate::io::manifest::FileRef,
    /// The study's name.
    pub study: String,
    /// Where the study was read from (`studies/NAME.toml` for a built-in one).
    pub study_file: String,
    /// The SHA-256 of the study's text.
    pub study_sha256: String,
    /// The command line's options that change the points (`--config`, `--set`, the
    /// solver's), as words.
    pub overrides: Vec<String>,
    /// `[K, N]`: shard K of N.
    pub shard: [usize; 2],
    /// The range of point indices `[first, end)` it holds.
    pub points: [usize; 2],
    /// The study's number of points.
    pub total_points: usize,
    /// The CSV's header line.
    pub columns: String,
    /// The SHA-256 of the CSV file.
    pub csv_sha256: String,
    /// Wall time of the shard's sweep \[s\].
    pub wall_seconds: f64,
}

impl ShardManifest {
    /// The manifest of shard `(k, n)` of `study` with `overrides`, its CSV `csv` computed
    /// in `wall_seconds`.
    pub fn new(
        study: &Study,
        overrides: &[String],
        (k, n): (usize, usize),
        csv: &str,
        wall_seconds: f64,
    ) -> ShardManifest {
        let range = study.shard(k, n);
        ShardManifest {
            knuckle: env!("CARGO_PKG_VERSION").into(),
            conventions: crate::io::manifest::CONVENTIONS.into(),
            spec: crate::io::manifest::spec_ref(),
            study: study.name.clone(),
            study_file: study.file.clone(),
            study_sha256: study.sha256.clone(),
            overrides: overrides.to_vec(),
            shard: [k, n],
            points: [range.start, range.end],
            total_points: study.point_count(),
            columns: header(study).trim_end().into(),
            csv_sha256: crate::io::sha256_hex(csv.as_bytes()),
            wall_seconds,
        }
    }

    /// Whether `other` is a shard of the same sweep: `Err` names what differs.
    fn same_sweep(&self, other: &ShardManifest) -> Result<(), &'static str> {
        let checks = [
            (self.knuckle == other.knuckle, "knuckle's version"),
            (self.spec == other.spec, "the kinematics spec (its SHA-256)"),
            (self.study == other.study, "the study's name"),
            (self.study_sha256 == other.study_sha256, "the study's text (its SHA-256)"),
            (self.overrides == other.overrides, "the options (--config, --set, solver)"),
            (self.shard[1] == other.shard[1], "the number of shards"),
            (self.total_points == other.total_points, "the number of points"),
            (self.columns == other.columns, "the columns"),
        ];
        checks.iter().find(|(same, _)| !same).map_or(Ok(()), |(_, what)| Err(what))
    }
}

/// Columns of a study's CSV that hold text; every other holds a number.
const TEXT_COLUMNS: [&str; 3] = ["configuration", "protocol", "status"];

/// Joins the shard files in `dirs` (one sweep's, `NAME.shard-K-of-N.csv` for every K
/// of one N, each with its [`ShardManifest`]) into the rows a single run writes:
/// returns (study name, CSV text). Refuses shards of different sweeps, a missing or
/// doubled shard, and a CSV that is not what its manifest says (its SHA-256, its
/// header, a row per point of its range in order, every row's field count and
/// numbers).
pub fn merge(dirs: &[PathBuf]) -> Result<(String, String), String> {
    let mut shards = find_shards(dirs)?;
    let Some((_, first_path, first)) = shards.first().cloned() else {
        return Err(format!(
            "no shard files (NAME.shard-K-of-N.csv) in {}",
            dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ")
        ));
    };
    for (_, path, m) in &shards {
        first.same_sweep(m).map_err(|what| {
            format!("shards of different sweeps: {} and {} differ in {what}", first_path.display(), path.display())
        })?;
    }
    let (name, n, total) = (first.study.clone(), first.shard[1], first.total_points);
    if n == 0 || n > total {
        return Err(format!("{}: {n} shards of {total} points", first_path.display()));
    }
    shards.sort_by_key(|s| s.0);
    for k in 1..=n {
        match shards.iter().filter(|s| s.0 == k).count() {
            0 => return Err(format!("shard {k} of {n} of {name} is missing")),
            1 => {}
            _ => return Err(format!("shard {k} of {n} of {name} is there more than once")),
        }
    }
    let columns: Vec<&str> = first.columns.split(',').collect();
    let mut csv = format!("{}\n", first.columns);
    for (k, path, m) in &shards {
        let at = |k: usize| (k as u128 * total as u128 / n as u128) as usize;
        if m.points != [at(k - 1), at(*k)] {
            return Err(format!("{}: points {:?}, not those of shard {k} of {n}", path.display(), m.points));
        }
        csv.push_str(&checked_rows(path, m, &columns)?);
    }
    Ok((name, csv))
}

/// The shard files of `dirs` (`NAME.shard-K-of-N.csv`, other files passed over), each
/// with K, its path and its manifest (`NAME.shard-K-of-N.json`, which must name it).
fn find_shards(dirs: &[PathBuf]) -> Result<Vec<(usize, PathBuf, ShardManifest)>, String> {
    let mut shards = Vec::new();
    for dir in dirs {
        let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for entry in entries {
            let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
            let Some(file) = path.file_name().and_then(|f| f.to_str()) else { continue };
            let Some(stem) = file.strip_suffix(".csv") else { continue };
            let Some((_, part)) = stem.rsplit_once(".shard-") else { continue };
            let Some((k, n)) = part.split_once("-of-") else { continue };
            let (Ok(k), Ok(_)) = (k.parse::<usize>(), n.parse::<usize>()) else { continue };
            let manifest_path = path.with_extension("json");
            let text = std::fs::read_to_string(&manifest_path)
                .map_err(|e| format!("{}: its manifest {}: {e}", path.display(), manifest_path.display()))?;
            let manifest: ShardManifest = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not a shard manifest: {e}", manifest_path.display()))?;
            if manifest.shard[0] != k || file != shard_file(&manifest.study, k, manifest.shard[1]) {
                return Err(format!(
                    "{}: its manifest is of {}",
                    path.display(),
                    shard_file(&manifest.study, manifest.shard[0], manifest.shard[1])
                ));
            }
            shards.push((k, path, manifest));
        }
    }
    Ok(shards)
}

/// The rows of the shard CSV at `path` (after its header), checked against its
/// manifest `m`: its SHA-256, its header, one row per point of `m.points` in order, each
/// with a field per column of `columns` and a number in every numeric column.
fn checked_rows(path: &Path, m: &ShardManifest, columns: &[&str]) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if crate::io::sha256_hex(&bytes) != m.csv_sha256 {
        return Err(format!(
            "{}: not the file its manifest describes (its SHA-256 differs): cut or changed",
            path.display()
        ));
    }
    let text = std::str::from_utf8(&bytes).map_err(|_| format!("{}: not UTF-8", path.display()))?;
    let (header_line, rows) = text.split_once('\n').ok_or_else(|| format!("{}: empty", path.display()))?;
    if header_line != m.columns {
        return Err(format!("{}: its columns are not its manifest's", path.display()));
    }
    let numeric: Vec<bool> = columns.iter().map(|c| !TEXT_COLUMNS.contains(c)).collect();
    let mut reader = ::csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(rows.as_bytes());
    let mut record = ::csv::StringRecord::new();
    let mut next_point = m.points[0];
    for line in 2.. {
        let more = reader.read_record(&mut record).map_err(|e| format!("{}:{line}: {e}", path.display()))?;
        if !more {
            break;
        }
        let bad = |why: String| format!("{}:{line}: {why}", path.display());
        if record.len() != columns.len() {
            return Err(bad(format!("{} fields, the header has {}", record.len(), columns.len())));
        }
        if record.get(0).and_then(|p| p.parse::<usize>().ok()) != Some(next_point) {
            return Err(bad(format!("expected point {next_point}")));
        }
        if let Some((c, field)) = record.iter().enumerate().find(|(c, f)| numeric[*c] && f.parse::<f64>().is_err()) {
            return Err(bad(format!("{}: `{field}` is not a number", columns[c])));
        }
        next_point += 1;
    }
    if next_point != m.points[1] {
        return Err(format!(
            "{}: {} rows, its manifest says {}",
            path.display(),
            next_point - m.points[0],
            m.points[1] - m.points[0]
        ));
    }
    Ok(rows.to_string())
}
