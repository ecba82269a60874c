//! A Python venv for a test suite: made with `python3 -m venv` and filled from PyPI by
//! pip with pinned requirements (and constraints), remade when the pins change. Shared
//! by `tests/capytaine.rs` and `fmu/tests/python.rs` (included by path: they are tests
//! of two crates).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The venv at `$env` or else `default`, with `requirements` (and `constraints`)
/// installed; its Python.
pub fn venv(env: &str, default: PathBuf, requirements: &Path, constraints: Option<&Path>) -> PathBuf {
    let dir = std::env::var_os(env).map(PathBuf::from).unwrap_or(default);
    let python = dir.join("bin").join("python");
    let mut pins = std::fs::read_to_string(requirements).unwrap();
    if let Some(c) = constraints {
        pins += &std::fs::read_to_string(c).unwrap();
    }
    let stamp = dir.join("knuckle-pins.txt");
    if python.exists() && std::fs::read_to_string(&stamp).ok().as_deref() == Some(pins.as_str()) {
        return python;
    }
    let status = Command::new("python3").args(["-m", "venv", "--clear"]).arg(&dir).status().expect("python3 runs");
    assert!(status.success(), "python3 -m venv {} failed", dir.display());
    let mut pip = Command::new(&python);
    pip.args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "-r"]).arg(requirements);
    if let Some(c) = constraints {
        pip.arg("-c").arg(c);
    }
    let status = pip.status().expect("pip runs");
    assert!(status.success(), "pip install of {} failed", requirements.display());
    std::fs::write(&stamp, pins).unwrap();
    python
}
