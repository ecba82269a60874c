//! Writes the synthetic recordings of `examples/calibration/` (see its README):
//! `cargo run --release --example calibration [-- DIRECTORY]` (default
//! `examples/calibration`). Each is a built-in lab test run with the parameters its
//! comments state, its joint angle quantised at the motor encoder's resolution and its
//! motor current with a sensor's noise (`knuckle::calibration::synthetic`); the same
//! seed writes the same file.

use std::process::ExitCode;

use knuckle::calibration::synthetic::EXAMPLES;

fn main() -> ExitCode {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "examples/calibration".into());
    for example in EXAMPLES {
        let path = std::path::Path::new(&dir).join(example.file);
        let written = example.recording().and_then(|(_, text)| std::fs::write(&path, text).map_err(|e| e.to_string()));
        match written {
            Ok(()) => println!("wrote {}", path.display()),
            Err(e) => {
                eprintln!("error: {}: {e}", path.display());
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}
