#!/usr/bin/env bash
# Table 5.3.1: associative Goal Babbling on the 10-DoF planar arm, two
# branches (3000 + 3000 epochs) sharing one OARBF, 10 runs, beta_q by
# Eq. 5.2 (n/m * beta_x = 4); then the same with an explicit [oarbf] beta_q
# of 6, 8 and 12 (sharper joint-space units).
# Writes bench/results/table531.{txt,json} and table531-beta_q.txt.
# Usage: bench/table531.sh   (about 8 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babble-sim
mkdir -p bench/results
sc=sim/scenarios/planar10-oarbf.toml
./target/release/babble-sim experiment --scenario "$sc" --runs 10 --quiet \
  --json bench/results/table531.json | tee bench/results/table531.txt
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
out=bench/results/table531-beta_q.txt
: > "$out"
for bq in 6.0 8.0 12.0; do
  sed "s/^beta_x = 20.0 .*/beta_x = 20.0\nbeta_q = $bq/" "$sc" > "$tmp/bq.toml"
  grep -q "^beta_q = $bq\$" "$tmp/bq.toml"
  ./target/release/babble-sim experiment --scenario "$tmp/bq.toml" --runs 10 --quiet | tee -a "$out"
done
