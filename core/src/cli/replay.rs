//! `knuckle replay`: a run's 3-D replay page ([`crate::replay`]), NAME.html beside its
//! CSV (or in `--out`), written atomically.

use std::path::PathBuf;

use super::CliError;

/// Arguments of `knuckle replay`.
#[derive(clap::Args, Debug, Clone)]
pub struct ReplayArgs {
    /// A CSV of `knuckle simulate`, with its manifest NAME.json beside it.
    #[arg(value_name = "RUN.csv")]
    pub csv: PathBuf,
    /// Directory for NAME.html (default: the CSV's).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The page's name, its file's stem (default: the run's name).
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// The columns of the page's small plot, comma-separated (default: theta2 and theta3,
    /// or on the wire the tension and the load's height).
    #[arg(long, value_delimiter = ',', value_name = "COLUMN,...")]
    pub plot: Vec<String>,
    /// What to write: html (the page), glb (a glTF 2.0 binary with one animation channel
    /// per joint, for Blender and other tools) or both.
    #[arg(long, value_enum, default_value_t = ReplayFormat::Html)]
    pub format: ReplayFormat,
}

/// The files `knuckle replay` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReplayFormat {
    /// NAME.html, the page.
    Html,
    /// NAME.glb, the glTF 2.0 binary.
    Glb,
    /// Both.
    Both,
}

/// Runs `knuckle replay`.
pub fn replay_command(args: &ReplayArgs) -> Result<String, CliError> {
    let dir = match &args.out {
        Some(d) => d.clone(),
        None => args.csv.parent().map_or_else(|| PathBuf::from("."), |p| p.to_path_buf()),
    };
    write_replay(&args.csv, &dir, args.name.as_deref(), &args.plot, args.format)
}

/// Writes the replay of the run of `csv` into `dir` as NAME.html and/or NAME.glb
/// (`name`, default the run's name), published together; returns the line saying so.
pub(crate) fn write_replay(
    csv: &std::path::Path,
    dir: &std::path::Path,
    name: Option<&str>,
    plot: &[String],
    format: ReplayFormat,
) -> Result<String, CliError> {
    use crate::io::atomic::{check_target, publish, Pending};
    let failed = |e: crate::replay::ReplayError| CliError::BadArgument(e.to_string());
    let run = crate::io::compare::read_run(csv).map_err(|e| failed(e.into()))?;
    let name = super::files_name(name, || run.manifest.run.clone())?;
    // The run's data once, for the page and the glTF alike.
    let data = crate::replay::replay_data(&run, plot).map_err(failed)?;
    let mut files: Vec<(std::path::PathBuf, Vec<u8>)> = Vec::new();
    if format != ReplayFormat::Glb {
        files.push((dir.join(format!("{name}.html")), crate::replay::html(&data).into_bytes()));
    }
    if format != ReplayFormat::Html {
        files.push((dir.join(format!("{name}.glb")), crate::replay::gltf::glb(&data)));
    }
    let created = super::output_directory(dir)?;
    let written = (|| {
        let mut pending = Vec::new();
        for (path, bytes) in &files {
            check_target(path)?;
            pending.push(Pending::with_bytes(path, bytes)?);
        }
        publish(pending)
    })();
    if let Err(e) = written {
        if created {
            let _ = std::fs::remove_dir(dir);
        }
        return Err(CliError::Sweep(e.to_string()));
    }
    let lines: Vec<String> =
        files.iter().map(|(p, b)| format!("wrote {} ({:.1} MB)\n", p.display(), b.len() as f64 / 1e6)).collect();
    Ok(lines.concat())
}
