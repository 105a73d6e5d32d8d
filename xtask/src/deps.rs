//! The dependency policy, part of `cargo xtask test`: `cargo deny check` (advisories, bans, licences, sources;
//! `deny.toml`) and `cargo machete` (no unused dependency). Both tools are installed with `cargo install` when missing.
//!
//! The RustSec database cannot be fetched on the project's machines: the advisories are checked against the
//! snapshot in `../shared/data/advisory-db` (or `$TELEGLOVE_ADVISORY_DB`), laid out where cargo-deny looks for its
//! git checkout. A clone alone, without it, says so in one line and checks the rest.

use std::{
    fs,
    path::{Path, PathBuf},
    process::Command,
};

use anyhow::{Context, bail};

use crate::{cargo, run, target_dir};

/// The cargo-deny release the policy is written for.
const CARGO_DENY: &str = "cargo-deny@0.22.2";
/// The cargo-machete release.
const CARGO_MACHETE: &str = "cargo-machete@0.9.1";
/// The workspace's own crates, for `cargo machete`.
const MEMBERS: [&str; 8] = ["core", "fmu", "zenoh-bridge", "glove-emulator", "demo", "tests", "cli", "xtask"];
/// The folder cargo-deny reads for `db-urls = ["https://github.com/rustsec/advisory-db"]`: the URL's hash.
const DB_FOLDER: &str = "advisory-db-3157b0e258782691";

pub fn check(root: &Path) -> anyhow::Result<()> {
    ensure_tool("deny", CARGO_DENY)?;
    ensure_tool("machete", CARGO_MACHETE)?;
    run(cargo().arg("fetch").arg("--locked"))?;
    let db = advisory_db(root);
    let mut deny = cargo();
    deny.args(["deny", "--offline", "--log-level", "warn", "check", "--hide-inclusion-graph"]);
    match &db {
        Some(src) => {
            let parent = install_db(root, src)?;
            // deny.toml's `db-path` is `$TELEGLOVE_ADVISORY_DB_PARENT`.
            deny.env("TELEGLOVE_ADVISORY_DB_PARENT", &parent);
            deny.args(["advisories", "bans", "licenses", "sources"]);
        }
        None => {
            eprintln!(
                "xtask: SKIPPED the RustSec advisories: no advisory database at ../shared/data/advisory-db and \
                 TELEGLOVE_ADVISORY_DB is not set (a clone alone); checking bans, licences and sources"
            );
            deny.args(["bans", "licenses", "sources"]);
        }
    }
    run(&mut deny)?;
    // Our crates only: the vendored ones are upstream's as published (xtask/src/vendor.rs).
    // Run as its own binary: `cargo machete <paths>` would hand it `machete` as one more path.
    run(Command::new("cargo-machete").args(MEMBERS.iter().map(|m| root.join(m))))
}

/// Installs `cargo <sub>` from crates.io (`cargo install --locked`) unless it answers `--version`.
fn ensure_tool(sub: &str, package: &str) -> anyhow::Result<()> {
    let present = Command::new(format!("cargo-{sub}")).arg("--version").output().is_ok_and(|o| o.status.success());
    if present {
        return Ok(());
    }
    eprintln!("xtask: `cargo {sub}` is missing; installing {package}");
    run(cargo().args(["install", "--locked", package]))
}

/// The advisory snapshot: `$TELEGLOVE_ADVISORY_DB` (which must exist), else `../shared/data/advisory-db`.
fn advisory_db(root: &Path) -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("TELEGLOVE_ADVISORY_DB") {
        return Some(PathBuf::from(dir));
    }
    let beside = root.join("../shared/data/advisory-db");
    beside.join("crates").is_dir().then_some(beside)
}

/// Lays the snapshot out as cargo-deny's git checkout, `target/advisory-dbs/<DB_FOLDER>`, once; returns its parent
/// (deny.toml's `db-path`).
fn install_db(root: &Path, src: &Path) -> anyhow::Result<PathBuf> {
    if !src.join("crates").is_dir() {
        bail!("{} holds no RustSec advisories (no crates/ folder)", src.display());
    }
    let parent = target_dir(root).join("advisory-dbs");
    let dest = parent.join(DB_FOLDER);
    if dest.join(".git").is_dir() {
        return Ok(parent);
    }
    let _ = fs::remove_dir_all(&dest);
    fs::create_dir_all(&dest)?;
    copy_dir(src, &dest).with_context(|| format!("copying {} to {}", src.display(), dest.display()))?;
    let git = |args: &[&str]| {
        let mut cmd = Command::new("git");
        cmd.arg("-C").arg(&dest).args(args);
        cmd.env("GIT_AUTHOR_NAME", "xtask")
            .env("GIT_AUTHOR_EMAIL", "xtask@localhost")
            .env("GIT_COMMITTER_NAME", "xtask")
            .env("GIT_COMMITTER_EMAIL", "xtask@localhost");
        cmd
    };
    run(&mut git(&["init", "-q"]))?;
    run(&mut git(&["add", "-A"]))?;
    run(&mut git(&["commit", "-q", "-m", "RustSec advisory-db snapshot"]))?;
    Ok(parent)
}

fn copy_dir(src: &Path, dest: &Path) -> std::io::Result<()> {
    for entry in fs::read_dir(src)? {
        let entry = entry?;
        let to = dest.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            fs::create_dir_all(&to)?;
            copy_dir(&entry.path(), &to)?;
        } else {
            fs::copy(entry.path(), &to)?;
        }
    }
    Ok(())
}
