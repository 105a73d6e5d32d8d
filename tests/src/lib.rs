//! End-to-end tests live in `e2e/` (one integration test binary, `cargo test -p teleglove-tests`)
//! and, for the FMU and the Python ecosystem, in `python/` (pytest, run by `cargo xtask test`).
