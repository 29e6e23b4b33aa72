#!/usr/bin/env bash
# Baxter in the sim (thesis 3.6, 4.5 and 5.6), 20 runs each, the scenarios
# and their *-literal readings (sim/scenarios/gen_baxter.py). Writes
# bench/results/baxter-*.{txt,json}.
set -euo pipefail
cd "$(dirname "$0")/.."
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
# chosen on seed 1 (README): the same scenarios with other seeds.
for sc in baxter-interest baxter-demo; do
  for s in 2 3 4 5; do
    tmp=$(mktemp --suffix .toml)
    sed "s/^seed = 1$/seed = $s/" "sim/scenarios/$sc.toml" > "$tmp"
    grep -q "^seed = $s$" "$tmp"
    epochs=()
    [ "$sc" = baxter-interest ] && epochs=(--epochs 4)
    ./target/release/babble-sim experiment --scenario "$tmp" --runs 20 "${epochs[@]}" --quiet \
      --json "bench/results/$sc-seed$s.json" | tee "bench/results/$sc-seed$s.txt"
    rm -f "$tmp"
  done
done
# baxter-two-solutions: spreads and epochs chosen on seed 1 (README); -interest:
# the thesis's schedule (interest + OEMR, 5 + 5 epochs). Seeds 2-5 as a check
# out of that sample.
for sc in baxter-two-solutions baxter-two-solutions-interest; do
  ./target/release/babble-sim experiment --scenario "sim/scenarios/$sc.toml" --runs 20 \
    --quiet --json "bench/results/$sc.json" | tee "bench/results/$sc.txt"
  for s in 2 3 4 5; do
    tmp=$(mktemp --suffix .toml)
    sed "s/^seed = 1$/seed = $s/" "sim/scenarios/$sc.toml" > "$tmp"
    grep -q "^seed = $s$" "$tmp"
    ./target/release/babble-sim experiment --scenario "$tmp" --runs 20 --quiet \
      --json "bench/results/$sc-seed$s.json" | tee "bench/results/$sc-seed$s.txt"
    rm -f "$tmp"
  done
done
