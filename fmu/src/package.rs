//! Packaging `teleglove.fmu`: the archive layout of FMI 2.0 §2.3, used by `cargo xtask fmu` and the tests.
//!
//! The archive holds `modelDescription.xml` (rendered from the variable table), `binaries/linux64/teleglove.so`,
//! `resources/robots/*.toml` and `resources/hands/*.toml` from the repository root, `documentation/index.html`
//! (rendered from the table) and any extra documentation files given (the cross-check artefacts). Entries are
//! deflated, named with forward slashes and contain no symlinks or directories.

use std::{
    fs,
    io::{self, Write},
    path::{Path, PathBuf},
};

use crate::{description, docs};

/// The cargo profile the FMU binary is built with (`cargo build --profile fmu -p teleglove-fmu --lib`): release
/// code, stripped of debug information and of the static symbol table, so the packaged binary is small and its
/// symbols are exactly the exported `fmi2*` functions.
pub const CARGO_PROFILE: &str = "fmu";

/// The shared library `cargo build --profile fmu -p teleglove-fmu --lib` writes under the target directory.
pub fn built_library(target_dir: &Path) -> PathBuf {
    target_dir.join(CARGO_PROFILE).join("libteleglove_fmu.so")
}

/// The `*.toml` files of a directory, sorted by name.
fn tomls(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = fs::read_dir(dir) else { return Vec::new() };
    let mut paths: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml") && p.is_file())
        .collect();
    paths.sort();
    paths
}

/// Writes the FMU to `out` from the shared library `so`, the resource files under `repo_root` and extra
/// `documentation/` files `(name, bytes)`. The archive is written to a temporary file first and then renamed.
pub fn write_fmu(out: &Path, so: &Path, repo_root: &Path, extra_docs: &[(String, Vec<u8>)]) -> io::Result<()> {
    let mut files: Vec<(String, Vec<u8>)> = vec![
        ("modelDescription.xml".into(), description::model_description_xml().as_bytes().to_vec()),
        (format!("binaries/linux64/{}.so", description::MODEL_IDENTIFIER), fs::read(so)?),
        ("documentation/index.html".into(), docs::index_html().into_bytes()),
    ];
    for dir in ["robots", "hands"] {
        for p in tomls(&repo_root.join(dir)) {
            let name = p.file_name().expect("a file has a name").to_string_lossy().into_owned();
            files.push((format!("resources/{dir}/{name}"), fs::read(&p)?));
        }
    }
    for (name, bytes) in extra_docs {
        files.push((format!("documentation/{name}"), bytes.clone()));
    }
    if let Some(parent) = out.parent() {
        fs::create_dir_all(parent)?;
    }
    let tmp = out.with_extension("fmu.tmp");
    {
        let mut zip = zip::ZipWriter::new(fs::File::create(&tmp)?);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(0o644);
        for (name, bytes) in &files {
            zip.start_file(name.as_str(), options).map_err(io::Error::other)?;
            zip.write_all(bytes)?;
        }
        zip.finish().map_err(io::Error::other)?;
    }
    fs::rename(&tmp, out)
}
