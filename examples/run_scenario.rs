//! Runs built-in scenarios once each, as `cargo bench --bench mechanics -- scenario/`
//! times them: the model built first, then `knuckle::scenario::run::run` (the
//! integration and the observations of every recorded state, no files). Made for
//! counting instructions, which this shared machine measures more steadily than time:
//! `scripts/instructions.sh` runs it under callgrind with the collection switched on
//! inside `run` only.
//!
//! `cargo run --release --example run_scenario -- [SCENARIO ...]` (default: the seven
//! runs with the wire) prints each run's simulated time and samples; `knuckle simulate`
//! prints what its solver did.

use std::process::ExitCode;

/// The built-in scenarios with the load on the wire, in the README's order.
const WIRE_RUNS: [&str; 7] = [
    "pendulum-release",
    "hoist",
    "brake-test",
    "load-follow-wave",
    "lab-test-1-wire",
    "lab-test-2-wire",
    "lab-test-3-wire",
];

fn main() -> ExitCode {
    let names: Vec<String> = std::env::args().skip(1).collect();
    let names: Vec<&str> =
        if names.is_empty() { WIRE_RUNS.to_vec() } else { names.iter().map(String::as_str).collect() };
    for name in names {
        let Some(scenario) = knuckle::scenario::Scenario::built_in(name) else {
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
