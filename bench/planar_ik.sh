#!/usr/bin/env bash
# Planar 10-link arm: babble's OARBF IK vs the k crate's numeric IK on the
# same chain, accuracy, branch consistency and time per query.
# Writes bench/results/planar_ik.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babble-sim --example planar_ik_vs_k
mkdir -p bench/results
./target/release/examples/planar_ik_vs_k "$@" | tee bench/results/planar_ik.txt
