#!/usr/bin/env bash
# Table 4.4.1: learning from demonstrated goals, three placements (cases 1-3),
# 20 runs each: intrinsic phase (500 epochs, probabilistic intrinsic signal),
# noise-free try of each demo goal, extrinsic phase; plus the built-in ablation
# (same fork, intrinsic signal on G_train + demo goals). Then the same three
# scenarios on seeds 2-5 (20 runs each), so a criterion met or missed on the
# scenarios' seed 1 can be told from the seed's luck. Writes bench/results/.
# Usage: bench/table441.sh
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/seeds.sh
cargo build -q --release -p babble-sim
mkdir -p bench/results
for case in mixed inside border; do
  ./target/release/babble-sim experiment --scenario "sim/scenarios/planar10-demo-$case.toml" \
    --runs 20 --json "bench/results/table441-$case.json" | tee "bench/results/table441-$case.txt"
done
for case in mixed inside border; do
  run_seeds "table441-$case" "sim/scenarios/planar10-demo-$case.toml"
done
