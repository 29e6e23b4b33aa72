#!/usr/bin/env bash
# The generated scenarios (sim/scenarios/generate.sh) through the offline
# runner: 10 runs x 500 epochs x 100 samples (50,000 samples) per signal,
# interest and random goals. Writes bench/results/urdf-*.{txt,json}.
# The whole-workspace scenarios (*-whole, [discovery]) are measured side by
# side with explauto by bench/vs_explauto.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babble-sim
mkdir -p bench/results
for s in ur5e panda gen3; do
  ./target/release/babble-sim experiment --scenario "sim/scenarios/$s.toml" --signals interest,random \
    --runs 10 --epochs 500 --quiet --json "bench/results/urdf-$s.json" | tee "bench/results/urdf-$s.txt"
done
