//! The `knuckle` command.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use knuckle::cli::{kinematics_command, KinematicsArgs};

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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Kinematics(args) => kinematics_command(&args),
    };
    match result {
        Ok(text) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
