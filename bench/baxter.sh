#!/usr/bin/env bash
# Baxter in the sim (thesis 3.6 and 4.5), 20 runs each, with the thesis's
# learning rate and with eta = 0.5. Writes bench/results/baxter-*.{txt,json}.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babble-sim
mkdir -p bench/results
for s in baxter-interest baxter-interest-eta0.5; do
  ./target/release/babble-sim experiment --scenario "sim/scenarios/$s.toml" --runs 20 --epochs 4 \
    --quiet --json "bench/results/$s.json" | tee "bench/results/$s.txt"
done
for s in baxter-demo baxter-demo-eta0.5; do
  ./target/release/babble-sim experiment --scenario "sim/scenarios/$s.toml" --runs 20 \
    --quiet --json "bench/results/$s.json" | tee "bench/results/$s.txt"
done
./target/release/babble-sim experiment --scenario sim/scenarios/baxter-two-solutions.toml --runs 20 \
  --quiet --json bench/results/baxter-two-solutions.json | tee bench/results/baxter-two-solutions.txt
# The two-solutions spreads and epochs were chosen on seed 1 (README): the
# same scenario with other seeds, as a check out of that sample.
for s in 2 3 4 5; do
  tmp=$(mktemp --suffix .toml)
  sed "s/^seed = 1$/seed = $s/" sim/scenarios/baxter-two-solutions.toml > "$tmp"
  grep -q "^seed = $s$" "$tmp"
  ./target/release/babble-sim experiment --scenario "$tmp" --runs 20 --quiet \
    --json "bench/results/baxter-two-solutions-seed$s.json" | tee "bench/results/baxter-two-solutions-seed$s.txt"
  rm -f "$tmp"
done
