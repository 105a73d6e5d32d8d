//! `cargo xtask fmu`: builds the FMU (profile `fmu`: release, stripped) and packages `target/dist/teleglove.fmu`.
//!
//! The layout is `teleglove::package`'s; this task builds the stripped release library, checks the committed
//! `modelDescription/modelDescription.xml` against the variable table and adds the cross-check artefacts found in
//! `target/dist/cross-check/` to `documentation/`.

use std::{
    fs,
    path::{Path, PathBuf},
    process::Command,
};

use anyhow::{Context, bail};

use crate::{cargo, run};

/// Where the committed model description lives.
const COMMITTED: &str = "modelDescription/modelDescription.xml";

/// `cargo xtask fmu [--update-model-description]`.
pub fn task(root: &Path, args: &[String]) -> anyhow::Result<()> {
    if args.iter().any(|a| a == "--update-model-description") {
        update_model_description(root)?;
    }
    let fmu = build(root)?;
    eprintln!("xtask fmu: wrote {}", fmu.display());
    Ok(())
}

/// Writes the committed model description from the variable table.
pub fn update_model_description(root: &Path) -> anyhow::Result<()> {
    let path = root.join(COMMITTED);
    fs::create_dir_all(path.parent().expect("has a parent"))?;
    fs::write(&path, teleglove::description::model_description_xml())?;
    eprintln!("xtask fmu: wrote {}", path.display());
    Ok(())
}

/// Fails when the committed model description differs from a fresh rendering of the variable table.
pub fn check_model_description(root: &Path) -> anyhow::Result<()> {
    let committed = fs::read_to_string(root.join(COMMITTED)).unwrap_or_default();
    if committed != teleglove::description::model_description_xml() {
        bail!("{COMMITTED} drifted from the variable table: run `cargo xtask fmu --update-model-description`");
    }
    Ok(())
}

/// Builds the stripped release library (profile `fmu`), checks the model description and writes `target/dist/teleglove.fmu`.
pub fn build(root: &Path) -> anyhow::Result<PathBuf> {
    check_model_description(root)?;
    run(cargo().args(["build", "--profile", teleglove::package::CARGO_PROFILE, "-p", "teleglove-fmu", "--lib"]))?;
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    let so = teleglove::package::built_library(&target);
    let mut extra = Vec::new();
    let cross_check = target.join("dist/cross-check");
    // The cross-check artefacts: the Rust pipeline run directly on an emulator recording with the FMU's default
    // parameters (inertial glove), in the form of the FMI cross-check rules.
    run(cargo()
        .args(["run", "-q", "-p", "teleglove-fmu", "--example", "reference", "--", "--emulate"])
        .args(["open-close,1,1,inertial", "--glove", "inertial", "--out"])
        .arg(cross_check.join("teleglove_ref.csv"))
        .arg("--cross-check")
        .arg(&cross_check))?;
    if let Ok(entries) = fs::read_dir(&cross_check) {
        let mut names: Vec<PathBuf> = entries.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect();
        names.sort();
        for p in names {
            extra.push((p.file_name().expect("a file").to_string_lossy().into_owned(), fs::read(&p)?));
        }
    }
    let out = target.join("dist/teleglove.fmu");
    teleglove::package::write_fmu(&out, &so, root, &extra).with_context(|| format!("writing {}", out.display()))?;
    Ok(out)
}

/// Makes sure libclang is available for the `fmi` crate's bindgen (the FMU's end-to-end test in `tests/e2e/fmu.rs`
/// imports the FMU with it): installs `libclang-dev` with apt-get when running as root, and otherwise fails with
/// what to install.
pub fn ensure_libclang() -> anyhow::Result<()> {
    if std::env::var_os("LIBCLANG_PATH").is_some() || libclang_found() {
        return Ok(());
    }
    let root_user = Command::new("id").arg("-u").output().is_ok_and(|o| o.stdout.starts_with(b"0"));
    let has_apt = Command::new("apt-get").arg("--version").output().is_ok_and(|o| o.status.success());
    if root_user && has_apt {
        eprintln!("xtask: libclang (for the fmi crate's bindgen) is missing; installing libclang-dev with apt-get");
        run(Command::new("apt-get").args(["update", "-q"]))?;
        run(Command::new("apt-get")
            .args(["install", "-y", "-q", "libclang-dev"])
            .env("DEBIAN_FRONTEND", "noninteractive"))?;
        if libclang_found() {
            return Ok(());
        }
    }
    bail!(
        "libclang is needed to build the fmi crate (bindgen) used by tests/e2e/fmu.rs, and xtask cannot install it \
         here (it needs root and apt-get): install libclang-dev (Debian/Ubuntu) or clang, or set LIBCLANG_PATH"
    )
}

fn libclang_found() -> bool {
    let dirs = ["/usr/lib", "/usr/lib64", "/usr/local/lib", "/usr/lib/x86_64-linux-gnu"];
    let has = |dir: &Path| {
        fs::read_dir(dir).is_ok_and(|entries| {
            entries.flatten().any(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                name.starts_with("libclang.so") || name.starts_with("libclang-") && name.contains(".so")
            })
        })
    };
    if dirs.iter().any(|d| has(Path::new(d))) {
        return true;
    }
    // Debian and Ubuntu put it in /usr/lib/llvm-<version>/lib.
    fs::read_dir("/usr/lib").is_ok_and(|entries| {
        entries.flatten().any(|e| e.file_name().to_string_lossy().starts_with("llvm-") && has(&e.path().join("lib")))
    })
}
