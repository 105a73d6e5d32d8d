//! The Python side of the tests: a `.venv` made from `tests/requirements.txt`, then pytest over `tests/python`.

use std::{path::Path, process::Command};

use crate::{Artefacts, run};

/// Creates (or reuses) `.venv`, installs `tests/requirements.txt` into it and runs pytest on `tests/python`.
pub fn test(root: &Path, artefacts: &Artefacts) -> anyhow::Result<()> {
    let tests = root.join("tests/python");
    let has_tests = std::fs::read_dir(&tests)
        .map(|dir| dir.flatten().any(|e| e.file_name().to_string_lossy().starts_with("test_")))
        .unwrap_or(false);
    if !has_tests {
        eprintln!("xtask: no Python tests yet in {}", tests.display());
        return Ok(());
    }
    let python = venv(root)?;
    run(artefacts.env(Command::new(&python).args(["-m", "pytest", "-q", "tests/python"]).current_dir(root)))
}

/// The `.venv`'s python, after making the venv and installing the requirements.
pub fn venv(root: &Path) -> anyhow::Result<std::path::PathBuf> {
    let venv = root.join(".venv");
    let python = venv.join("bin/python");
    if !python.exists() {
        run(Command::new("python3").args(["-m", "venv"]).arg(&venv))?;
    }
    run(Command::new(&python)
        .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "-r"])
        .arg(root.join("tests/requirements.txt")))?;
    Ok(python)
}
