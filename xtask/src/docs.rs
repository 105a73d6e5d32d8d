//! `cargo xtask docs`, part of `cargo xtask test`: ARCHITECTURE.md stays a map.
//!
//! It has at most [`MAX_LINES`] lines, and every repository path it names in backticks exists. A backticked token
//! counts as a path when it contains a `/` or ends in one of [`PATH_ENDINGS`], unless it starts with `http` or
//! contains whitespace, `<`, `*` or `::` (key expressions, globs, Rust paths, commands); a trailing `/` (a folder)
//! is allowed. Code fences are not read, and inline code never spans a blank line, as in Markdown.

use std::{fs, path::Path};

use anyhow::{Context, bail};

/// The document checked, relative to the root.
const DOC: &str = "ARCHITECTURE.md";
/// The most lines the map may have (the aim is about 250).
const MAX_LINES: usize = 260;
/// File endings that make a backticked token a path even without a `/`.
const PATH_ENDINGS: [&str; 8] = [".rs", ".toml", ".md", ".fbs", ".py", ".json5", ".xml", ".sh"];

/// Fails when ARCHITECTURE.md is too long or names a path that does not exist, listing every one.
pub fn check(root: &Path) -> anyhow::Result<()> {
    let path = root.join(DOC);
    let text = fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut problems = Vec::new();
    let n_lines = text.lines().count();
    if n_lines > MAX_LINES {
        problems.push(format!("{DOC} has {n_lines} lines, at most {MAX_LINES} (it is a map, not an atlas)"));
    }
    let paths = named_paths(&text);
    let missing: Vec<&str> = paths.iter().copied().filter(|p| !root.join(p).exists()).collect();
    if !missing.is_empty() {
        problems.push(format!("{DOC} names paths that do not exist: {}", missing.join(", ")));
    }
    if !problems.is_empty() {
        bail!("{}", problems.join("; "));
    }
    eprintln!("xtask docs: {DOC} has {n_lines} lines and every one of its {} paths exists", paths.len());
    Ok(())
}

/// The repository paths a Markdown text names in backticks, in order, each once, without a trailing `/`.
fn named_paths(markdown: &str) -> Vec<&str> {
    let mut res: Vec<&str> = Vec::new();
    let mut in_fence = false;
    let mut paragraph_start: Option<usize> = None;
    let mut offset = 0;
    let mut paragraphs = Vec::new();
    for line in markdown.split_inclusive('\n') {
        let trimmed = line.trim();
        let boundary = trimmed.is_empty() || trimmed.starts_with("```");
        if boundary {
            if let Some(start) = paragraph_start.take() {
                paragraphs.push(&markdown[start..offset]);
            }
            if trimmed.starts_with("```") {
                in_fence = !in_fence;
            }
        } else if !in_fence && paragraph_start.is_none() {
            paragraph_start = Some(offset);
        }
        offset += line.len();
    }
    if let Some(start) = paragraph_start {
        paragraphs.push(&markdown[start..]);
    }
    for paragraph in paragraphs {
        for token in paragraph.split('`').skip(1).step_by(2) {
            if looks_like_path(token) {
                let path = token.trim_end_matches('/');
                if !res.contains(&path) {
                    res.push(path);
                }
            }
        }
    }
    res
}

fn looks_like_path(token: &str) -> bool {
    let excluded = token.is_empty()
        || token.starts_with("http")
        || token.chars().any(|c| c.is_whitespace() || c == '<' || c == '*')
        || token.contains("::");
    let pathy = token.contains('/') || PATH_ENDINGS.iter().any(|ending| token.ends_with(ending));
    pathy && !excluded && token != "/"
}

#[cfg(test)]
mod tests {
    use super::named_paths;

    #[test]
    fn paths_are_told_from_other_code() {
        let text = "\
Paths: `core/src/lib.rs`, `deny.toml`, `vendor/zenoh-sync/` (a folder), `README.md`,
`zenoh-bridge/schema/teleglove.fbs`, `tests/python/test_fmu.py`, `configs/peer.json5`, `bench/ik/run.sh`,
`modelDescription/modelDescription.xml`, and `core/src/lib.rs` again.

Not paths: `https://example.com/a.md`, `teleglove/<robot>/<arm>/command`, `tests/e2e/*.rs`,
`core::pipeline::Pipeline`, `teleglove_core::frame`, `cargo xtask test`, `Pipeline`, `fmi2DoStep`, `1.5`,
`.venv`, `cargo run -p teleglove -- plan --out trajectory.csv`, `src/a.rs b.rs`, ``.

```sh
cat fenced/file.rs
```

An inline span does not reach over a blank line: `unclosed

`xtask/src/docs.rs`.
";
        assert_eq!(
            named_paths(text),
            [
                "core/src/lib.rs",
                "deny.toml",
                "vendor/zenoh-sync",
                "README.md",
                "zenoh-bridge/schema/teleglove.fbs",
                "tests/python/test_fmu.py",
                "configs/peer.json5",
                "bench/ik/run.sh",
                "modelDescription/modelDescription.xml",
                "xtask/src/docs.rs",
            ]
        );
    }

    #[test]
    fn the_architecture_map_passes() {
        let root = crate::project_root();
        super::check(&root).unwrap();
    }
}
