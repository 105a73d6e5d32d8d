//! Developer tasks, run as `cargo xtask <task>` (the alias lives in `.cargo/config.toml`).
//!
//! - `test`: everything CI checks, in order: formatting, clippy, the Rust tests, the FMU, the Python tests.
//! - `fmu`: builds `target/dist/teleglove.fmu`.
//! - `codegen`: regenerates the committed generated files (modelDescription.xml, FlatBuffers code).

use std::{
    path::{Path, PathBuf},
    process::Command,
    time::Instant,
};

use anyhow::{Context, bail};

mod codegen;
mod fmu;
mod python;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let task = args.first().map(String::as_str).unwrap_or("help");
    let root = project_root();
    std::env::set_current_dir(&root)?;
    match task {
        "test" => test(&root),
        "fmu" => fmu::task(&root, &args[1..]),
        "codegen" => codegen::codegen(&root, &args[1..]),
        _ => {
            eprintln!("usage: cargo xtask <test>");
            if task == "help" { Ok(()) } else { bail!("unknown task {task:?}") }
        }
    }
}

fn test(root: &Path) -> anyhow::Result<()> {
    let start = Instant::now();
    fmu::ensure_libclang()?;
    run(cargo().args(["fmt", "--all", "--check"]))?;
    codegen::codegen(root, &["--check".into()])?;
    run(cargo().args(["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]))?;
    run(cargo().args(["test", "--workspace"]))?;
    fmu::build(root)?;
    python::test(root)?;
    eprintln!("xtask test: all checks passed in {:.0} s", start.elapsed().as_secs_f64());
    Ok(())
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
