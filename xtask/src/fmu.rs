//! `cargo xtask fmu`: builds the FMU (profile `fmu`: release, stripped) and packages `target/dist/teleglove.fmu`.
//!
//! The layout is `teleglove_fmu::package`'s; this task builds the stripped release library, checks the committed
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
    fs::write(&path, teleglove_fmu::description::model_description_xml())?;
    eprintln!("xtask fmu: wrote {}", path.display());
    Ok(())
}

/// Fails when the committed model description differs from a fresh rendering of the variable table.
pub fn check_model_description(root: &Path) -> anyhow::Result<()> {
    let committed = fs::read_to_string(root.join(COMMITTED)).unwrap_or_default();
    if committed != teleglove_fmu::description::model_description_xml() {
        bail!("{COMMITTED} drifted from the variable table: run `cargo xtask fmu --update-model-description`");
    }
    Ok(())
}

/// Builds the stripped release library (profile `fmu`), checks the model description and writes `target/dist/teleglove.fmu`.
pub fn build(root: &Path) -> anyhow::Result<PathBuf> {
    check_model_description(root)?;
    run(cargo().args(["build", "--profile", teleglove_fmu::package::CARGO_PROFILE, "-p", "teleglove-fmu", "--lib"]))?;
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    let so = teleglove_fmu::package::built_library(&target);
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
    teleglove_fmu::package::write_fmu(&out, &so, root, &extra).with_context(|| format!("writing {}", out.display()))?;
    Ok(out)
}

/// Makes sure libclang is available for the `fmi` crate's bindgen (the FMU's end-to-end test in `tests/e2e/fmu.rs`
/// imports the FMU with it): installs `libclang-dev` with apt-get when running as root, and otherwise fails with
/// what to install.
pub fn ensure_libclang() -> anyhow::Result<()> {
    if let Some(found) = find_libclang() {
        eprintln!("xtask: libclang for bindgen: {}", found.display());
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
        if let Some(found) = find_libclang() {
            eprintln!("xtask: libclang for bindgen: {}", found.display());
            return Ok(());
        }
    }
    bail!(
        "libclang is needed to build the fmi crate (bindgen) used by tests/e2e/fmu.rs, and xtask cannot install it \
         here (it needs root and apt-get): install libclang-dev (Debian/Ubuntu) or clang, or set LIBCLANG_PATH"
    )
}

/// The directories clang-sys searches on Linux (`clang-sys` 1.8, `build/common.rs`), in its order, after
/// `LIBCLANG_PATH`: the ones that exist here, with `/usr/lib/llvm-*/lib` and friends expanded.
fn search_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(dir) = std::env::var_os("LIBCLANG_PATH") {
        dirs.push(PathBuf::from(dir));
    }
    for fixed in ["/usr/local/lib", "/usr/lib", "/usr/lib64", "/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu"]
    {
        dirs.push(PathBuf::from(fixed));
    }
    for (parent, prefix) in [("/usr/lib", "llvm"), ("/usr/local", "llvm"), ("/usr/lib64", "llvm"), ("/opt", "llvm")] {
        let Ok(entries) = fs::read_dir(parent) else { continue };
        let mut found: Vec<PathBuf> = entries
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
            .map(|e| e.path().join("lib"))
            .collect();
        found.sort();
        dirs.extend(found);
    }
    dirs
}

/// The first libclang shared library in clang-sys's search directories.
fn find_libclang() -> Option<PathBuf> {
    search_dirs().into_iter().find_map(|dir| {
        let names = fs::read_dir(&dir).ok()?.flatten().map(|e| e.file_name().to_string_lossy().into_owned());
        first_libclang(names).map(|name| dir.join(name))
    })
}

/// The first name among `names` that is libclang itself: `libclang.so`, `libclang.so.<version>`,
/// `libclang-<version>.so` or `libclang-<version>.so.<n>` (clang-sys's patterns). `libclang-cpp.so.*`, the C++
/// library that LLVM images ship without libclang, is not libclang: bindgen cannot load it.
fn first_libclang(names: impl IntoIterator<Item = String>) -> Option<String> {
    names.into_iter().find(|name| is_libclang(name))
}

fn is_libclang(name: &str) -> bool {
    if let Some(rest) = name.strip_prefix("libclang.so") {
        return rest.is_empty() || rest.starts_with('.');
    }
    let Some(rest) = name.strip_prefix("libclang-") else { return false };
    // The version: digits and dots, then `.so` and nothing or a `.<n>` suffix.
    let Some((version, so)) = rest.split_once(".so") else { return false };
    !version.is_empty()
        && version.chars().all(|c| c.is_ascii_digit() || c == '.')
        && version.starts_with(|c: char| c.is_ascii_digit())
        && (so.is_empty() || so.starts_with('.'))
}

#[cfg(test)]
mod tests {
    use super::first_libclang;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    /// The file lists of `/usr/lib/llvm-14/lib` on this project's machine image, before and after
    /// `apt-get install libclang-dev`, and of other distributions' layouts.
    #[test]
    fn libclang_is_told_from_libclang_cpp() {
        let cases: [(&[&str], Option<&str>); 7] = [
            // Debian 12's image: LLVM 14 without libclang-dev (the case that broke a fresh machine).
            (&["libLLVM-14.so", "libLLVM-14.so.1", "libclang-cpp.so.14", "libclang-cpp.so"], None),
            // The same after `apt-get install libclang-dev`.
            (
                &["libclang-cpp.so.14", "libLLVM-14.so.1", "libclang-14.so.14.0.6", "libclang.so.1", "libclang.so"],
                Some("libclang-14.so.14.0.6"),
            ),
            (&["libclang.so"], Some("libclang.so")),
            (&["libclang.so.18.1"], Some("libclang.so.18.1")),
            (&["libclang-17.so"], Some("libclang-17.so")),
            (&["libclang-cpp.so.17", "libclang-rt.so", "libclangBasic.a", "libclang.a"], None),
            (&["libclang-.so", "libclang-x.so.1", "libclang.sox"], None),
        ];
        for (list, expected) in cases {
            assert_eq!(first_libclang(names(list)).as_deref(), expected, "{list:?}");
        }
    }
}
