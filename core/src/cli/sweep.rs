//! `knuckle sweep` and `knuckle sweep merge`: a design study's points (or a shard of
//! them, with its manifest) and the merge of shards, the overrides checked (never
//! ignored).

use super::{names_a_file, output_directory, parse_overrides, unknown_configuration, CliError, RunArgs, SolverArgs};
use crate::naming::closest;
use crate::spec::crane;

/// Arguments of `knuckle sweep`.
#[derive(clap::Args, Debug, Clone)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `merge OUT SHARD_DIR...`: join the shards of a sweep.
    #[command(subcommand)]
    pub merge: Option<SweepCommand>,
    /// A built-in study (`knuckle studies` lists them) or a study file (.toml).
    #[arg(required = true)]
    pub study: Option<String>,
    /// The arm, the overrides and the output directory.
    #[command(flatten)]
    pub run: RunArgs,
    /// Worker threads (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Compute only the K-th of N equal parts of the points (1-based K), into
    /// NAME.shard-K-of-N.csv; `knuckle sweep merge` joins them.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// No progress report on standard error.
    #[arg(long)]
    pub quiet: bool,
    /// Print the manifest (JSON, as NAME.json or the shard's manifest holds it) to stdout
    /// instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Write a replay page too, NAME.html: the viewer of `knuckle replay` stepping through
    /// the study's poses (a static study of several poses; not with --shard).
    #[arg(long, conflicts_with = "shard")]
    pub replay: bool,
    /// The run's name, the stem of its files (NAME.csv, NAME.svg, NAME.json, the shards'
    /// NAME.shard-K-of-N.*); default the study's name, followed by 8 hex digits of the
    /// overrides' hash when --config, --set or the solver's options change anything.
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// Write a Slurm batch script instead of sweeping: a job array of `--shards` tasks,
    /// each running its shard, and a merge job that waits for them all and writes
    /// OUT/NAME.csv. Submit it with `sbatch FILE`.
    #[arg(long, value_name = "FILE", conflicts_with = "shard")]
    pub emit_sbatch: Option<std::path::PathBuf>,
    /// Number of shards (array tasks) of `--emit-sbatch`, at most the study's points.
    #[arg(long, value_name = "N", default_value_t = 4, requires = "emit_sbatch")]
    pub shards: usize,
    /// Refuse a study of more points than this, before anything is made (its CSV and
    /// figures are held in memory: about 300 bytes a point).
    #[arg(long, value_name = "N", default_value_t = crate::study::DEFAULT_MAX_POINTS)]
    pub max_points: usize,
    /// The adaptive solver of a scenario study's runs.
    #[command(flatten)]
    pub solver: SolverArgs,
}

/// The subcommands of `knuckle sweep`.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum SweepCommand {
    /// Join the shard files of one sweep (NAME.shard-K-of-N.csv, every K) found in
    /// the SHARD_DIRs into OUT/NAME.csv, the file a single run writes.
    Merge {
        /// Directory for the merged CSV (created if missing).
        out: std::path::PathBuf,
        /// Directories holding the shards.
        #[arg(required = true)]
        shard_dirs: Vec<std::path::PathBuf>,
    },
}

/// Parses `K/N` of `--shard`.
fn parse_shard(text: &str) -> Result<(usize, usize), CliError> {
    let bad = || CliError::BadArgument(format!("--shard {text}: expected K/N with 1 <= K <= N, for example 2/4"));
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Runs `knuckle sweep`: the study's points (or a shard of them) into `--out`, and the
/// summary line; or `knuckle sweep merge`.
pub fn sweep_command(args: &SweepArgs) -> Result<String, CliError> {
    use crate::study::sweep::{sweep, Progress, SweepOptions};
    use crate::study::Study;
    if let Some(SweepCommand::Merge { out, shard_dirs }) = &args.merge {
        return merge_command(out, shard_dirs);
    }
    let given = args.study.as_deref().expect("clap requires a study without a subcommand");
    let path = std::path::Path::new(given);
    let mut study = if names_a_file(given, |n| Study::built_in(n).is_some()) {
        Study::read_limited(path, args.max_points)?
    } else {
        Study::built_in(given).ok_or_else(|| CliError::UnknownStudy {
            name: given.into(),
            known: Study::list().into_iter().map(|(n, _)| n).collect::<Vec<_>>().join(", "),
        })?
    };
    if let Some(c) = &args.run.config {
        let configuration =
            crate::spec::Configuration::from_name(c).ok_or_else(|| unknown_configuration(crane().info, c))?;
        study.configurations = vec![configuration];
    }
    if study.point_count() > args.max_points {
        return Err(CliError::BadArgument(format!(
            "{}: {} points, more than --max-points {}",
            study.name,
            study.point_count(),
            args.max_points
        )));
    }
    // The parameter file's values, then --set's, each named by where it came from.
    let mut given_values: Vec<(String, String, f64)> = Vec::new();
    if let Some(path) = &args.run.params {
        let file = super::read_parameter_file(path)?;
        let at = |line: &usize| format!("--params {}:{line}:", path.display());
        given_values.extend(file.values.into_iter().zip(&file.lines).map(|((n, v), line)| (at(line), n, v)));
    }
    given_values.extend(parse_overrides(&args.run.set)?.into_iter().map(|(n, v)| ("--set".to_string(), n, v)));
    let overrides = study_overrides(&mut study, &given_values)?;
    if args.solver.any() {
        let Some(scenario) = study.scenario.as_mut() else {
            return Err(CliError::BadArgument(format!(
                "--method, --rtol, --atol and --atol-rates set the solver of a scenario study's runs; {} is a static study",
                study.name
            )));
        };
        scenario.solver = args.solver.over(scenario.solver)?;
    }
    // The run's name is the stem of every file it writes, its shards' and their merge's.
    let set: Vec<(String, f64)> = given_values.iter().map(|(_, n, v)| (n.clone(), *v)).collect();
    let recorded = crate::io::manifest::Overrides::new(args.run.config.as_deref(), &set, None, &args.solver.words());
    study.name = super::run_name(args.name.as_deref(), &recorded, &study.name)?;
    // Every point admissible with the overrides and the solver's options, before
    // anything runs or is written.
    study.check(&overrides).map_err(CliError::Sweep)?;
    if let Some(file) = &args.emit_sbatch {
        return super::slurm::emit_sbatch(args, given, &study, file);
    }
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if let Some((k, n)) = shard {
        if n > study.point_count() {
            return Err(CliError::BadArgument(format!(
                "--shard {k}/{n}: more shards than the study's {} points",
                study.point_count()
            )));
        }
    }
    let progress = if args.quiet {
        Progress::Quiet
    } else if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        Progress::Terminal
    } else {
        Progress::Lines
    };
    let created = output_directory(&args.run.out)?;
    let targets = crate::study::sweep::output_paths(&study, &args.run.out, shard, args.run.format);
    let failed = |e: String| {
        remove_if_created(created, &args.run.out);
        CliError::Sweep(e)
    };
    targets.iter().try_for_each(|p| crate::io::atomic::check_target(p)).map_err(|e| failed(e.to_string()))?;
    let result = sweep(&study, &overrides, SweepOptions { threads: args.threads, shard, progress })
        .map_err(|e| failed(e.to_string()))?;
    let words = sweep_words(args, &set, &overrides);
    let (paths, manifest) =
        crate::study::sweep::write_outputs(&study, &result, &args.run.out, shard, (&words, &recorded), args.run.format)
            .map_err(|e| failed(e.to_string()))?;
    let replay = if args.replay { study_replay(&study, &overrides, &result, &args.run.out)? } else { String::new() };
    if args.json {
        return Ok(manifest);
    }
    let wrote = crate::naming::and_list(&paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>());
    Ok(format!("{}\nwrote {wrote}\n{replay}", result.summary(&study)))
}

/// Writes the replay page of `study`'s `result` into `out` (NAME.html); the line saying so.
fn study_replay(
    study: &crate::study::Study,
    overrides: &[(String, f64)],
    result: &crate::study::sweep::SweepResult,
    out: &std::path::Path,
) -> Result<String, CliError> {
    let page = crate::replay::study::study_page(study, overrides, result).map_err(CliError::Sweep)?;
    let page = page.ok_or_else(|| {
        CliError::BadArgument(format!(
            "--replay: {} has nothing to step through (a replay page is for a static study of several poses)",
            study.name
        ))
    })?;
    let path = out.join(format!("{}.html", study.name));
    let pending = crate::io::atomic::Pending::with_text(&path, &page).map_err(|e| CliError::Sweep(e.to_string()))?;
    crate::io::atomic::publish(vec![pending]).map_err(|e| CliError::Sweep(e.to_string()))?;
    Ok(format!("wrote {} ({:.1} MB)\n", path.display(), page.len() as f64 / 1e6))
}

/// `sweep merge --out OUT SHARD_DIR...`: the shards' rows checked and merged into
/// `OUT/NAME.csv`.
fn merge_command(out: &std::path::Path, shard_dirs: &[std::path::PathBuf]) -> Result<String, CliError> {
    let (name, csv) = crate::study::sweep::merge(shard_dirs).map_err(CliError::Sweep)?;
    let created = output_directory(out)?;
    let path = out.join(format!("{name}.csv"));
    let failed = |e: String| {
        remove_if_created(created, out);
        CliError::Sweep(e)
    };
    crate::io::atomic::check_target(&path).map_err(|e| failed(e.to_string()))?;
    crate::io::atomic::write_atomically(&path, |w| w.write_all(csv.as_bytes())).map_err(|e| failed(e.to_string()))?;
    let rows = csv.lines().count().saturating_sub(1);
    Ok(format!("merged {} shard directories: {rows} points\nwrote {}\n", shard_dirs.len(), path.display()))
}

/// Removes the output directory `dir` if this command created it (it is empty then:
/// nothing was published into it).
fn remove_if_created(created: bool, dir: &std::path::Path) {
    if created {
        let _ = std::fs::remove_dir(dir);
    }
}

/// The overrides of a sweep of `study`, each `(from, name, value)` with `from` where it
/// came from (`--set`, `--params FILE:LINE:`), checked: a spec parameter (or, for a scenario
/// study, a drive parameter); `m0` sets the study's load (`load_kg`) and its
/// scenario's; a varied parameter is refused (the study gives its values). Nothing is
/// ignored.
fn study_overrides(
    study: &mut crate::study::Study,
    given: &[(String, String, f64)],
) -> Result<Vec<(String, f64)>, CliError> {
    use crate::study::StudyKind;
    let spec = crane().info;
    let mut overrides = Vec::new();
    for (from, name, value) in given {
        let (name, value) = (name.clone(), *value);
        let drive = crate::sim::parameters::drive_parameter_index(&name).is_some();
        if spec.parameter_index(&name).is_none() && !drive {
            let known = crate::sim::crane::parameter_names();
            return Err(CliError::UnknownParameter { suggestions: closest(&name, known), name });
        }
        if drive && study.kind == StudyKind::Static {
            return Err(CliError::BadArgument(format!(
                "{from} {name}: a drive parameter does not enter the static study {}",
                study.name
            )));
        }
        if let Some(v) = study.vary.iter().find(|v| v.parameter == name || v.tied.contains(&name)) {
            return Err(CliError::BadArgument(format!(
                "{from} {name}: {} varies it (with [[vary]] parameter = \"{}\"); it cannot also be fixed",
                study.name, v.parameter
            )));
        }
        if name == "m0" {
            if value < 0.0 {
                return Err(CliError::BadArgument(format!(
                    "{from} m0={}: the load must be ≥ 0 kg",
                    crate::naming::number(value)
                )));
            }
            study.load = value;
            if let Some(scenario) = study.scenario.as_mut() {
                scenario.load = value;
            }
            continue;
        }
        overrides.push((name, value));
    }
    Ok(overrides)
}

/// The options of a sweep that change its points, as words: the shards' manifests
/// carry them, and `sweep merge` joins only shards made with the same.
///
/// `set` holds the parameter file's values and `--set`'s, in that order, and `overrides`
/// what of them the study takes.
fn sweep_words(args: &SweepArgs, set: &[(String, f64)], overrides: &[(String, f64)]) -> Vec<String> {
    let mut words = Vec::new();
    if let Some(c) = &args.run.config {
        words.extend(["--config".to_string(), c.clone()]);
    }
    for (name, value) in set {
        if name == "m0" || overrides.iter().any(|(n, _)| n == name) {
            words.extend(["--set".to_string(), format!("{name}={value:e}")]);
        }
    }
    words.extend(args.solver.words());
    words
}
