#!/usr/bin/env bash
# "No lost run": 20 runs of every shipped scenario that the plain runner
# takes (no [[demos]], no [oarbf]), with the scenario's own signal, and the
# worst final validation RMSE against the median (500 epochs; 4 epochs of
# 1000 samples for the Baxter scenarios). Writes
# bench/results/lost_runs.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babble-sim
out=bench/results/lost_runs.txt
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%-24s %-9s %5s %12s %12s %8s\n' scenario signal runs "median [mm]" "worst [mm]" worst/med | tee "$out"
for f in sim/scenarios/*.toml; do
  grep -q '^\[\[demos\]\]\|^\[oarbf\]' "$f" && continue
  s=$(basename "$f" .toml)
  sig=$(sed -n 's/^signal *= *"\([a-z-]*\)".*/\1/p' "$f" | head -1)
  sig=${sig:-interest}
  # The Baxter scenarios learn in epochs of 1000 samples: 4 epochs, as §3.6.
  L=$(sed -n 's/^samples_per_epoch *= *\([0-9]*\).*/\1/p' "$f" | head -1)
  epochs=500
  [ "${L:-100}" -ge 1000 ] && epochs=4
  ./target/release/babble-sim experiment --scenario "$f" --signals "$sig" --runs 20 --epochs $epochs \
    --quiet --json "$tmp/$s.json" > /dev/null 2>&1
  python3 - "$tmp/$s.json" "$s" "$sig" <<'PY' | tee -a "$out"
import json, statistics as st, sys
r = json.load(open(sys.argv[1]))
v = [x * 1e3 for x in r["signals"][sys.argv[3]]["runs_val_rmse_m"]]
m, w = st.median(v), max(v)
print(f"{sys.argv[2]:<24} {sys.argv[3]:<9} {len(v):>5} {m:12.2f} {w:12.2f} {w / m:8.2f}")
PY
done
