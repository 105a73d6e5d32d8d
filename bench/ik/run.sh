#!/usr/bin/env bash
# The side-by-side IK benchmark on the TRAC-IK protocol, one command: bash bench/ik/run.sh [DIR]
# 1. targets (10,000 random in-limit configurations per robot, and 20 tracking paths of 200 steps), seeded;
# 2. ours and the `k` crate in one Rust process; 3. TRAC-IK (pytracik) and the Robotics Toolbox's ik_LM in
# bench/.venv (from bench/requirements.txt); 4. every answer judged by our own FK. Run it on an idle machine.
set -euo pipefail
cd "$(dirname "$0")/../.."
DIR="${1:-target/ik-bench}"
cargo build --release -p teleglove-core --example ik_bench
BIN=target/release/examples/ik_bench
"$BIN" gen "$DIR"
"$BIN" run "$DIR"
if [ ! -x bench/.venv/bin/python ]; then
  python3 -m venv bench/.venv
  bench/.venv/bin/pip install -q -r bench/requirements.txt
fi
bench/.venv/bin/python bench/ik/baselines.py "$DIR"
"$BIN" judge "$DIR" | tee "$DIR/results.md"
