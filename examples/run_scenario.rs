//! Runs built-in scenarios once each, as `cargo bench --bench mechanics -- scenario/`
//! times them: the model built first, then `knuckle::scenario::run::run` (the
//! integration and the observations of every recorded state, no files). Made for
//! counting instructions, which this shared machine measures more steadily than time:
//! `scripts/instructions.sh` runs it under callgrind with the collection switched on
//! inside `run` only.
//!
//! `cargo run --release --example run_scenario -- [SCENARIO ...]` (default: every
//! built-in scenario with the load on the wire) prints each run's simulated time and
//! samples; `knuckle simulate` prints what its solver did. `--wire-runs` only lists
//! the names of those with the wire, one a line.

use knuckle::scenario::Scenario;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let wire_runs = || -> Vec<String> {
        Scenario::list()
            .into_iter()
            .map(|(name, _)| name)
            .filter(|name| Scenario::built_in(name).is_some_and(|s| s.hoist.is_some()))
            .collect()
    };
    if args.iter().any(|a| a == "--wire-runs") {
        for name in wire_runs() {
            println!("{name}");
        }
        return ExitCode::SUCCESS;
    }
    let names = if args.is_empty() { wire_runs() } else { args };
    for name in names {
        let Some(scenario) = Scenario::built_in(&name) else {
            eprintln!("error: unknown scenario `{name}`; `knuckle scenarios` lists the built-in ones");
            return ExitCode::from(2);
        };
        let run = scenario
            .model(None, &[])
            .map_err(|e| e.to_string())
            .and_then(|model| knuckle::scenario::run::run(&scenario, &model).map_err(|e| e.to_string()));
        match run {
            Ok(run) => println!("{name}: {} s simulated, {} samples", run.simulated_seconds(), run.samples.len()),
            Err(e) => {
                eprintln!("error: {name}: {e}");
                return ExitCode::from(2);
            }
        }
    }
    ExitCode::SUCCESS
}
