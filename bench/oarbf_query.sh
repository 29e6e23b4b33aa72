#!/usr/bin/env bash
# In-process OARBF IK query time at two net sizes. Writes
# bench/results/oarbf_query.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babble-sim --example oarbf_query
mkdir -p bench/results
./target/release/examples/oarbf_query | tee bench/results/oarbf_query.txt
