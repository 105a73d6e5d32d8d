//! The vendored crates (`vendor/<crate>/`, used through `[patch.crates-io]`): each is the crates.io source as
//! published plus `teleglove.patch`, and this check proves it. It downloads the published package with cargo
//! (a scratch manifest under `target/vendor-check/`), applies the patch with `git apply`, and compares the result
//! with the committed tree file by file. `PATCH.md` (why) and `teleglove.patch` (what) are the only files of ours.
//!
//! To change a patch: edit the tree, then `cargo xtask vendor --update-patches` writes the patches anew from the
//! published source.

use std::{
    collections::{BTreeMap, BTreeSet},
    fs,
    path::{Path, PathBuf},
    process::Command,
};

use anyhow::{Context, bail};

use crate::{cargo, run, target_dir};

/// The files of ours in a vendored crate's directory, not part of the published package.
const OURS: [&str; 2] = ["PATCH.md", "teleglove.patch"];
const PATCH: &str = "teleglove.patch";

/// A vendored crate: its directory name under `vendor/` and the published version it patches.
#[derive(Debug)]
struct Vendored {
    name: String,
    version: String,
}

/// `cargo xtask vendor [--update-patches]`.
pub fn task(root: &Path, args: &[String]) -> anyhow::Result<()> {
    if args.iter().any(|a| a == "--update-patches") {
        for v in vendored(root)? {
            let pristine = pristine(root, &v)?;
            let patch = diff(&pristine, &root.join("vendor").join(&v.name))?;
            fs::write(root.join("vendor").join(&v.name).join(PATCH), patch)?;
            eprintln!("xtask vendor: wrote vendor/{}/{PATCH}", v.name);
        }
    }
    check(root)
}

/// Fails unless every `vendor/<crate>/` equals its published source plus its patch.
pub fn check(root: &Path) -> anyhow::Result<()> {
    for v in vendored(root)? {
        let dir = root.join("vendor").join(&v.name);
        let patched = pristine(root, &v)?;
        let patch = dir.join(PATCH);
        run(Command::new("git").arg("apply").arg("-p1").arg(&patch).current_dir(&patched))
            .with_context(|| format!("vendor/{}/{PATCH} does not apply to {} {}", v.name, v.name, v.version))?;
        let expected = files(&patched)?;
        let mut actual = files(&dir)?;
        for ours in OURS {
            actual.remove(Path::new(ours));
        }
        if expected != actual {
            let differ: BTreeSet<String> = expected
                .keys()
                .chain(actual.keys())
                .filter(|p| expected.get(*p) != actual.get(*p))
                .map(|p| p.display().to_string())
                .collect();
            let differ: Vec<String> = differ.into_iter().collect();
            bail!(
                "vendor/{} is not {} {} from crates.io plus vendor/{}/{PATCH}; these files differ: {}. Run \
                 `cargo xtask vendor --update-patches` after changing the tree.",
                v.name,
                v.name,
                v.version,
                v.name,
                differ.join(", ")
            );
        }
        eprintln!("xtask: vendor/{} = {} {} from crates.io + {PATCH}", v.name, v.name, v.version);
    }
    Ok(())
}

/// The vendored crates: every `vendor/*/Cargo.toml`, with the package's name and version.
fn vendored(root: &Path) -> anyhow::Result<Vec<Vendored>> {
    let mut out = Vec::new();
    for entry in fs::read_dir(root.join("vendor"))? {
        let dir = entry?.path();
        let Ok(manifest) = fs::read_to_string(dir.join("Cargo.toml")) else { continue };
        let field = |key: &str| {
            manifest
                .lines()
                .skip_while(|l| l.trim() != "[package]")
                .find_map(|l| l.strip_prefix(key)?.trim_start().strip_prefix('=').map(|v| v.trim().trim_matches('"')))
                .map(str::to_owned)
                .with_context(|| format!("{}: no package {key}", dir.display()))
        };
        out.push(Vendored { name: field("name")?, version: field("version")? });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

/// The published source of `v`, unpacked afresh under `target/vendor-check/<name>-<version>`.
fn pristine(root: &Path, v: &Vendored) -> anyhow::Result<PathBuf> {
    let scratch = target_dir(root).join("vendor-check").join(format!("fetch-{}", v.name));
    fs::create_dir_all(scratch.join("src"))?;
    // Its own workspace, so that the root's `[patch.crates-io]` does not replace the very crate it fetches.
    fs::write(
        scratch.join("Cargo.toml"),
        format!(
            "[package]\nname = \"vendor-check\"\nversion = \"0.0.0\"\nedition = \"2021\"\npublish = false\n\n\
             [dependencies]\n{} = \"={}\"\n\n[workspace]\n",
            v.name, v.version
        ),
    )?;
    fs::write(scratch.join("src/lib.rs"), "")?;
    run(cargo().arg("fetch").arg("--manifest-path").arg(scratch.join("Cargo.toml")))?;
    let archive = cargo_home()
        .join("registry/cache")
        .read_dir()
        .context("no cargo registry cache")?
        .flatten()
        .map(|index| index.path().join(format!("{}-{}.crate", v.name, v.version)))
        .find(|p| p.exists())
        .with_context(|| format!("cargo fetch left no {}-{}.crate in the registry cache", v.name, v.version))?;
    let out = target_dir(root).join("vendor-check");
    let unpacked = out.join(format!("{}-{}", v.name, v.version));
    let _ = fs::remove_dir_all(&unpacked);
    run(Command::new("tar").arg("xzf").arg(&archive).arg("-C").arg(&out))?;
    Ok(unpacked)
}

fn cargo_home() -> PathBuf {
    std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cargo"))
}

/// Every file under `dir`, by path relative to it, with its bytes.
fn files(dir: &Path) -> anyhow::Result<BTreeMap<PathBuf, Vec<u8>>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in fs::read_dir(&d)? {
            let path = entry?.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).expect("under dir").to_path_buf();
                out.insert(rel, fs::read(&path)?);
            }
        }
    }
    Ok(out)
}

/// A unified diff (`a/` → `b/`) of every file that differs between the published source and our tree.
fn diff(pristine: &Path, ours: &Path) -> anyhow::Result<String> {
    let before = files(pristine)?;
    let mut patch = String::new();
    for (rel, bytes) in files(ours)? {
        if OURS.iter().any(|o| Path::new(o) == rel) || before.get(&rel) == Some(&bytes) {
            continue;
        }
        let label = rel.display().to_string();
        let old = if before.contains_key(&rel) { pristine.join(&rel) } else { PathBuf::from("/dev/null") };
        let output = Command::new("diff")
            .args(["-u", "--label", &format!("a/{label}"), "--label", &format!("b/{label}")])
            .arg(&old)
            .arg(ours.join(&rel))
            .output()
            .context("cannot run diff")?;
        patch.push_str(&String::from_utf8_lossy(&output.stdout));
    }
    Ok(patch)
}
