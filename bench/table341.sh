#!/usr/bin/env bash
# Table 3.4.1 in full (4 signals x 20 runs x 500 epochs x 100 samples = 4 million
# samples), with samples/s; also Tables 3.4.3 and .3.2. Writes bench/results/.
# Usage: bench/table341.sh [--only-341]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babble-sim
mkdir -p bench/results
run() { # name scenario signals
  ./target/release/babble-sim experiment --scenario "$2" --signals "$3" --runs 20 --epochs 500 \
    --json "bench/results/$1.json" | tee "bench/results/$1.txt"
}
run table341 sim/scenarios/planar10.toml interest,random,competence,progress
[ "${1:-}" = "--only-341" ] && exit 0
run table343 sim/scenarios/planar10.toml interest,interest-competence,interest-progress,probabilistic
run tableC32 sim/scenarios/planar10-scattered.toml interest,probabilistic,competence,progress,random
