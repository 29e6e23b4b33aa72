#!/usr/bin/env bash
# "No lost run" under the lean protocol: 20 runs of every whole-workspace
# layout (sim/scenarios/*-whole.toml and bench/layouts/*.toml) at 50,000
# movements, interest, worst final validation RMSE against the median.
# Writes bench/results/lost_runs_movements.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babble-sim
out=bench/results/lost_runs_movements.txt
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%-24s %5s %12s %12s %8s\n' layout runs "median [mm]" "worst [mm]" worst/med | tee "$out"
for f in sim/scenarios/*-whole.toml bench/layouts/*.toml; do
  grep -q '^\[discovery\]' "$f" || continue # bench/lost_runs_plain.sh has the others
  s=$(basename "$f" .toml)
  ./target/release/babble-sim experiment --scenario "$f" --signals interest --runs 20 --budget-movements 50000 \
    --quiet --json "$tmp/$s.json" > /dev/null 2>&1
  python3 - "$tmp/$s.json" "$s" <<'PY' | tee -a "$out"
import json, statistics as st, sys
r = json.load(open(sys.argv[1]))
v = [x * 1e3 for x in r["signals"]["interest"]["runs_val_rmse_m"]]
m, w = st.median(v), max(v)
print(f"{sys.argv[2]:<24} {len(v):>5} {m:12.2f} {w:12.2f} {w / m:8.2f}")
PY
done
