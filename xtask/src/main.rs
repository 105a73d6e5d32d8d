//! Developer tasks, run as `cargo xtask <task>` (the alias lives in `.cargo/config.toml`).
//!
//! - `test`: everything CI checks, in order: libclang, formatting, generated files, the architecture map, clippy,
//!   the dependency policy (`cargo deny`, `cargo machete`), the test artefacts, the Rust tests, the FMU, the Python
//!   tests.
//! - `fmu`: builds `target/dist/teleglove.fmu`.
//! - `vendor`: checks that `vendor/<crate>/` is the published crate plus its patch (`--update-patches` rewrites them).
//! - `codegen`: regenerates the committed generated files (modelDescription.xml, FlatBuffers code).
//! - `docs`: checks that ARCHITECTURE.md stays a map (its length, and that every path it names exists).

use std::{
    path::{Path, PathBuf},
    process::Command,
    time::Instant,
};

use anyhow::{Context, bail};

mod codegen;
mod deps;
mod docs;
mod fmu;
mod python;
mod vendor;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let task = args.first().map(String::as_str).unwrap_or("help");
    let root = project_root();
    std::env::set_current_dir(&root)?;
    match task {
        "test" => test(&root),
        "fmu" => fmu::task(&root, &args[1..]),
        "codegen" => codegen::codegen(&root, &args[1..]),
        "vendor" => vendor::task(&root, &args[1..]),
        "docs" => docs::check(&root),
        _ => {
            eprintln!("usage: cargo xtask <test|fmu|codegen|vendor|docs>");
            if task == "help" { Ok(()) } else { bail!("unknown task {task:?}") }
        }
    }
}

fn test(root: &Path) -> anyhow::Result<()> {
    let start = Instant::now();
    fmu::ensure_libclang()?;
    run(cargo().args(["fmt", "--all", "--check"]))?;
    codegen::codegen(root, &["--check".into()])?;
    docs::check(root)?;
    run(cargo().args(["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]))?;
    deps::check(root)?;
    vendor::check(root)?;
    let artefacts = Artefacts::build(root)?;
    run(artefacts.env(cargo().args(["test", "--workspace"])))?;
    fmu::build(root)?;
    python::test(root, &artefacts)?;
    eprintln!("xtask test: all checks passed in {:.0} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// What the end-to-end tests run, built once before them (no test runs cargo itself): the `teleglove` binary and
/// the FMU's reference example (debug, as `cargo test` builds), and the FMU library (profile `fmu`).
///
/// The debug build selects the whole workspace, as `cargo test --workspace` does, so that both resolve the same
/// features: built for two packages only, a dozen shared dependencies (flate2, rand, base64, ...) got other features
/// and Zenoh and everything above them were compiled and stored twice.
#[derive(Debug)]
pub struct Artefacts {
    bin: PathBuf,
    reference: PathBuf,
    fmu_lib: PathBuf,
}

impl Artefacts {
    fn build(root: &Path) -> anyhow::Result<Artefacts> {
        run(cargo().args(["build", "--workspace", "--bin", "teleglove", "--example", "reference"]))?;
        run(cargo().args([
            "build",
            "--profile",
            teleglove_fmu::package::CARGO_PROFILE,
            "-p",
            "teleglove-fmu",
            "--lib",
        ]))?;
        let target = target_dir(root);
        Ok(Artefacts {
            bin: target.join("debug/teleglove"),
            reference: target.join("debug/examples/reference"),
            fmu_lib: teleglove_fmu::package::built_library(&target),
        })
    }

    /// Points a test command at the artefacts (`TELEGLOVE_BIN`, `TELEGLOVE_REFERENCE`, `TELEGLOVE_FMU_LIB`).
    pub fn env<'c>(&self, cmd: &'c mut Command) -> &'c mut Command {
        cmd.env("TELEGLOVE_BIN", &self.bin)
            .env("TELEGLOVE_REFERENCE", &self.reference)
            .env("TELEGLOVE_FMU_LIB", &self.fmu_lib)
    }
}

/// The target directory: `CARGO_TARGET_DIR`, or `target/` at the root.
pub fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"))
}

/// The directory holding the workspace's `Cargo.toml`.
pub fn project_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives one level below the root").to_path_buf()
}

/// A `cargo` command using the same toolchain as the one running xtask.
pub fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

/// Runs a command, echoing it, and fails when it fails.
pub fn run(cmd: &mut Command) -> anyhow::Result<()> {
    eprintln!("$ {cmd:?}");
    let status = cmd.status().with_context(|| format!("cannot start {cmd:?}"))?;
    if !status.success() {
        bail!("{cmd:?} failed with {status}");
    }
    Ok(())
}
