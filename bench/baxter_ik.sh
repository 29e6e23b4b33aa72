#!/usr/bin/env bash
# Baxter IK: babble's learned map vs the k crate's numeric IK on the same
# chain, accuracy and time per query. Writes
# bench/results/baxter_ik.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babble-sim --example baxter_ik_vs_k
mkdir -p bench/results
./target/release/examples/baxter_ik_vs_k "$@" | tee bench/results/baxter_ik.txt
