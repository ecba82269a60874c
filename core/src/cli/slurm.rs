//! `knuckle sweep --emit-sbatch`: the Slurm batch script of a sweep, every shell word
//! quoted (shlex) and what `#SBATCH` lines carry checked (docs/limits.md).

use super::sweep::SweepArgs;
use super::{names_a_file, CliError};

/// `s` if it can stand in an `#SBATCH` line, which Slurm reads without the shell's
/// quoting: letters, digits and `/ . _ - + , = @ :` only (no white space, quote, `$`,
/// `%`, which Slurm expands in file names, or control character).
fn sbatch_word<'a>(s: &'a str, what: &str) -> Result<&'a str, CliError> {
    let safe = |c: char| c.is_ascii_alphanumeric() || "/._-+,=@:".contains(c);
    if s.is_empty() || !s.chars().all(safe) {
        return Err(CliError::BadArgument(format!(
            "--emit-sbatch: {what} {s:?} has a character an #SBATCH line cannot carry (only letters, digits and \
             / . _ - + , = @ : are allowed there)"
        )));
    }
    Ok(s)
}

/// `s` quoted as one word of a shell command (the shlex crate); a control character
/// (a newline would start a new line of the script) is refused.
fn shell_word(s: &str, what: &str) -> Result<String, CliError> {
    let bad = || CliError::BadArgument(format!("--emit-sbatch: {what} {s:?} has a control character"));
    if s.chars().any(char::is_control) {
        return Err(bad());
    }
    shlex::try_quote(s).map(|q| q.into_owned()).map_err(|_| bad())
}

/// Writes the Slurm script of `knuckle sweep --emit-sbatch`: the study `given` (a
/// built-in name, or its file made absolute) with the same `--config`, `--params` (made
/// absolute), `--set`, solver options and `--max-points`, in `--shards` array tasks
/// into `OUT/shards/`, and a merge job (submitted by task 1, dependent on the whole
/// array) into `OUT/NAME.csv`. Every word of a shell line is quoted ([`shell_word`]); what an
/// `#SBATCH` line carries is checked ([`sbatch_word`]). Creates `OUT/slurm/` for the
/// jobs' logs (Slurm does not create an output file's directory), and removes what it
/// created if the script cannot be written.
pub(super) fn emit_sbatch(
    args: &SweepArgs,
    given: &str,
    study: &crate::study::Study,
    file: &std::path::Path,
) -> Result<String, CliError> {
    let n = args.shards;
    let points = study.point_count();
    if n == 0 || n > points {
        return Err(CliError::BadArgument(format!(
            "--shards {n}: must be 1 to the study's {points} points (Slurm's MaxArraySize, 1001 by default, may \
             bound it further)"
        )));
    }
    let absolute = |p: &std::path::Path| -> Result<std::path::PathBuf, CliError> {
        std::path::absolute(p).map_err(|e| CliError::BadArgument(format!("{}: {e}", p.display())))
    };
    let knuckle = std::env::current_exe().map_err(|e| CliError::Sweep(format!("cannot find this program: {e}")))?;
    let path = std::path::Path::new(given);
    let study_arg = if names_a_file(given, |n| crate::study::Study::built_in(n).is_some()) {
        absolute(path)?.display().to_string()
    } else {
        given.to_string()
    };
    let out = absolute(&args.run.out)?;
    let logs = out.join("slurm");
    let mut options = Vec::new();
    if let Some(c) = &args.run.config {
        options.extend(["--config".to_string(), c.clone()]);
    }
    // The tasks read the parameter file where it is now, from any working directory.
    if let Some(params) = &args.run.params {
        options.extend(["--params".to_string(), absolute(params)?.display().to_string()]);
    }
    for s in &args.run.set {
        options.extend(["--set".to_string(), s.clone()]);
    }
    options.extend(args.solver.words());
    if let Some(name) = &args.name {
        options.extend(["--name".to_string(), name.clone()]);
    }
    options.extend(["--max-points".to_string(), args.max_points.to_string()]);
    let name = sbatch_word(&study.name, "the study's name")?;
    let (out_text, logs_text) = (out.display().to_string(), logs.display().to_string());
    let logs_word = sbatch_word(&logs_text, "the log directory (--out)")?;
    let q_knuckle = shell_word(&knuckle.display().to_string(), "the program's path")?;
    let q_out = shell_word(&out_text, "--out")?;
    let q_shards = shell_word(&format!("{out_text}/shards"), "--out")?;
    let q_logs = shell_word(logs_word, "--out")?;
    let q_study = shell_word(&study_arg, "the study")?;
    let q_file = shell_word(&file.display().to_string(), "the script's path")?;
    let q_options: String =
        options.iter().map(|o| shell_word(o, "an option").map(|w| format!(" {w}"))).collect::<Result<_, _>>()?;
    // The merge job's command: a string that `sbatch --wrap` hands to sh, quoted again.
    let wrap = shell_word(&format!("{q_knuckle} sweep merge {q_out} {q_shards}"), "the merge command")?;
    let script = format!(
        r#"#!/bin/bash
# knuckle sweep {name} on Slurm, written by `knuckle sweep --emit-sbatch`:
# {points} points in {n} shards as a job array; task 1 submits the merge job, which runs
# once every shard has succeeded and writes {name}.csv into the output directory.
# Submit with: sbatch {q_file}
#SBATCH --job-name=knuckle-{name}
#SBATCH --array=1-{n}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --output={logs_word}/shard-%a.out
set -euo pipefail
if [ "$SLURM_ARRAY_TASK_ID" = 1 ]; then
    sbatch --parsable --job-name=knuckle-{name}-merge --dependency="afterok:$SLURM_ARRAY_JOB_ID" \
        --output={q_logs}/merge.out --wrap {wrap} > {q_logs}/merge.jobid
fi
{q_knuckle} sweep {q_study}{q_options} --shard "$SLURM_ARRAY_TASK_ID/{n}" \
    --out {q_shards} --threads "${{SLURM_CPUS_PER_TASK:-1}}" --quiet
"#,
    );
    crate::io::atomic::check_target(file).map_err(|e| CliError::Sweep(e.to_string()))?;
    let created = create_directories(&logs)?;
    let written = crate::io::atomic::write_atomically(file, |w| w.write_all(script.as_bytes()));
    if let Err(e) = written {
        for dir in created.iter().rev() {
            let _ = std::fs::remove_dir(dir);
        }
        return Err(CliError::Sweep(e.to_string()));
    }
    Ok(format!(
        "{name}: {points} points in {n} shards; submit with `sbatch {q_file}`; the merged CSV will be {}\nwrote {}\n",
        out.join(format!("{name}.csv")).display(),
        file.display()
    ))
}

/// Creates `dir` and its missing parents; returns those it created, outermost first,
/// so that a failure later can remove them again.
fn create_directories(dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>, CliError> {
    let missing: Vec<std::path::PathBuf> =
        dir.ancestors().take_while(|d| !d.as_os_str().is_empty() && !d.exists()).map(|d| d.to_path_buf()).collect();
    std::fs::create_dir_all(dir).map_err(|e| CliError::BadArgument(format!("--out {}: {e}", dir.display())))?;
    Ok(missing.into_iter().rev().collect())
}
