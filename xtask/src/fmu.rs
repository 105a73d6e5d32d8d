//! `cargo xtask fmu`: builds the FMU in release and packages `target/dist/teleglove.fmu`.
//!
//! The archive holds `modelDescription.xml` (rendered from the variable table, and checked against the committed
//! `modelDescription/modelDescription.xml`), `binaries/linux64/teleglove.so`, `resources/robots/*.toml` and
//! `resources/hands/*.toml` from the repository root, and `documentation/index.html` (rendered from the table).
//! Entries are deflated, use forward slashes and contain no symlinks (FMI 2.0 §2.3).

use std::{
    fs,
    io::Write,
    path::{Path, PathBuf},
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

/// Builds the release library, checks the model description and writes `target/dist/teleglove.fmu`.
pub fn build(root: &Path) -> anyhow::Result<PathBuf> {
    check_model_description(root)?;
    run(cargo().args(["build", "--release", "-p", "teleglove-fmu", "--lib"]))?;
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    let so = target.join("release/libteleglove.so");
    let mut files: Vec<(String, Vec<u8>)> = vec![
        ("modelDescription.xml".into(), teleglove::description::model_description_xml().as_bytes().to_vec()),
        ("binaries/linux64/teleglove.so".into(), fs::read(&so).with_context(|| format!("reading {}", so.display()))?),
        ("documentation/index.html".into(), teleglove::docs::index_html().into_bytes()),
    ];
    for dir in ["robots", "hands"] {
        let Ok(entries) = fs::read_dir(root.join(dir)) else { continue };
        let mut names: Vec<PathBuf> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml") && p.is_file())
            .collect();
        names.sort();
        for p in names {
            let name = p.file_name().expect("a file").to_string_lossy().into_owned();
            files.push((format!("resources/{dir}/{name}"), fs::read(&p)?));
        }
    }
    let cross_check = root.join("target/dist/cross-check");
    if let Ok(entries) = fs::read_dir(&cross_check) {
        let mut names: Vec<PathBuf> = entries.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect();
        names.sort();
        for p in names {
            let name = p.file_name().expect("a file").to_string_lossy().into_owned();
            files.push((format!("documentation/{name}"), fs::read(&p)?));
        }
    }
    let dist = target.join("dist");
    fs::create_dir_all(&dist)?;
    let out = dist.join("teleglove.fmu");
    let tmp = dist.join("teleglove.fmu.tmp");
    {
        let mut zip = zip::ZipWriter::new(fs::File::create(&tmp)?);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(0o644);
        for (name, bytes) in &files {
            zip.start_file(name.as_str(), options)?;
            zip.write_all(bytes)?;
        }
        zip.finish()?;
    }
    fs::rename(&tmp, &out)?;
    Ok(out)
}
