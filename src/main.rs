//! The `knuckle` command.

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use knuckle::cli::{
    calibrate_command, compare_command, fmu_command, kinematics_command, parameters_command, replay_command,
    scenarios_command, simulate_command, studies_command, sweep_command, CalibrateArgs, CompareArgs, FmuArgs,
    KinematicsArgs, ParametersArgs, ReplayArgs, SimulateArgs, SweepArgs,
};

/// knuckle: modelling, simulation and design of marine knuckle-boom cranes.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate the generated kinematics at one pose: B, ∂B/∂q, gravity, link
    /// lengths and gradients, tip position and Jacobian.
    Kinematics(KinematicsArgs),
    /// Run a scenario (built in, see `knuckle scenarios`, or a .toml file) and write
    /// its CSV, figure and manifest; `--set NAME=A,B,...` runs each value and compares them.
    Simulate(SimulateArgs),
    /// Overlay runs of `simulate` (their CSVs, each with its manifest) in one figure and
    /// put their summary figures side by side with the differences.
    Compare(CompareArgs),
    /// Write a run's 3-D replay: one HTML page (three.js, no network) beside its CSV.
    Replay(ReplayArgs),
    /// List the built-in scenarios.
    Scenarios,
    /// List every parameter `--set` and scenario files take: name, value, unit, meaning.
    Parameters(ParametersArgs),
    /// Run a design study (built in, see `knuckle studies`, or a .toml file) over its
    /// points, in parallel, and write one CSV row per point; `sweep merge` joins shards.
    Sweep(SweepArgs),
    /// List the built-in design studies.
    Studies,
    /// Build the FMI 2.0 co-simulation FMU (knuckle.fmu) from the FMU library.
    Fmu(FmuArgs),
    /// Fit parameters to a recorded run by least squares, with standard errors and
    /// correlations, and write a parameter file that `simulate --params` reads.
    Calibrate(CalibrateArgs),
}

fn main() -> ExitCode {
    // SIGINT, SIGTERM, SIGHUP: let a publish under way finish, remove the temporaries
    // being written, then end (status 130).
    let _ = ctrlc::set_handler(|| knuckle::io::atomic::end_on_signal());
    // `simulate --help` lists the CSV columns from the output table.
    let matches = Cli::command()
        .mut_subcommand("simulate", |c| c.after_long_help(knuckle::io::outputs::help_text()))
        .get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let result = match cli.command {
        Command::Kinematics(args) => kinematics_command(&args),
        Command::Simulate(args) => simulate_command(&args),
        Command::Compare(args) => compare_command(&args),
        Command::Replay(args) => replay_command(&args),
        Command::Scenarios => Ok(scenarios_command()),
        Command::Parameters(args) => parameters_command(&args),
        Command::Sweep(args) => sweep_command(&args),
        Command::Studies => Ok(studies_command()),
        Command::Fmu(args) => fmu_command(&args),
        Command::Calibrate(args) => calibrate_command(&args),
    };
    match result {
        Ok(text) => {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
                Ok(()) => ExitCode::SUCCESS,
                // A closed pipe (`knuckle parameters | head`) ends the program quietly, with
                // the status a Unix tool killed by SIGPIPE reports.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::from(141),
                Err(e) => {
                    error_line(&format!("cannot write to standard output: {e}"));
                    ExitCode::from(2)
                }
            }
        }
        Err(knuckle::cli::CliError::NotConverged { report }) => {
            use std::io::Write;
            let _ = std::io::stdout().lock().write_all(report.as_bytes());
            error_line("the fit did not converge (its report says why); its files are written, marked as unconverged");
            ExitCode::from(1)
        }
        Err(e) => {
            error_line(&e.to_string());
            ExitCode::from(2)
        }
    }
}

/// Writes `error: MESSAGE` to standard error; a standard error that cannot be written
/// (full, closed) is ignored, so that the exit status stays 2 (`eprintln!` would panic).
fn error_line(message: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "error: {message}");
}
