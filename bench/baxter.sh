#!/usr/bin/env bash
# Baxter in the sim (thesis 3.6, 4.5 and 5.6), 20 runs each, the scenarios
# and their *-literal readings (sim/scenarios/gen_baxter.py). Writes
# bench/results/baxter-*.{txt,json}.
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/seeds.sh
cargo build -q --release -p babble-sim
mkdir -p bench/results
for s in baxter-interest baxter-interest-literal; do
  ./target/release/babble-sim experiment --scenario "sim/scenarios/$s.toml" --runs 20 --epochs 4 \
    --quiet --json "bench/results/$s.json" | tee "bench/results/$s.txt"
done
for s in baxter-demo baxter-demo-literal; do
  ./target/release/babble-sim experiment --scenario "sim/scenarios/$s.toml" --runs 20 \
    --quiet --json "bench/results/$s.json" | tee "bench/results/$s.txt"
done
# kappa, the OEMR passes and the step length of baxter-interest / -demo were
# chosen on seed 1 (docs/results/baxter.md): the same scenarios with other seeds.
run_seeds baxter-interest sim/scenarios/baxter-interest.toml --epochs 4
run_seeds baxter-demo sim/scenarios/baxter-demo.toml
# baxter-two-solutions: spreads and epochs chosen on seed 1 (docs/results/baxter.md); -interest:
# the thesis's schedule (interest + OEMR, 5 + 5 epochs). Seeds 2-5 as a check
# out of that sample.
for sc in baxter-two-solutions baxter-two-solutions-interest; do
  ./target/release/babble-sim experiment --scenario "sim/scenarios/$sc.toml" --runs 20 \
    --quiet --json "bench/results/$sc.json" | tee "bench/results/$sc.txt"
  run_seeds "$sc" "sim/scenarios/$sc.toml"
done
