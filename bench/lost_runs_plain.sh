#!/usr/bin/env bash
# "No lost run" for learners without [discovery] on the lean protocol: 20
# runs each of interest and random goals at 50,000 movements on the
# generated box layouts (sim/scenarios/{ur5e,panda,gen3}.toml) and a
# hand-written front sector of the planar10 60-degree arm
# (bench/layouts/planar10-60deg-front.toml), this checkout against REV
# (before the lost-run guard) side by side: worst final validation RMSE
# against the median, test RMSE, returns to a snapshot and goals damped.
#
#   bench/lost_runs_plain.sh REV     # e.g. bench/lost_runs_plain.sh c5793a4
# Writes bench/results/lost_runs_plain.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:?usage: bench/lost_runs_plain.sh REV}
wt=target/before-after-$rev
[ -d "$wt" ] || git worktree add -q "$wt" "$rev"
(cd "$wt" && CARGO_TARGET_DIR="$PWD/target" cargo build -q --release -p babble-sim)
cargo build -q --release -p babble-sim
out=bench/results/lost_runs_plain.txt
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "before = $rev, after = $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- . ':!bench' || echo ' + uncommitted changes'); 20 runs per signal, 50,000 movements" | tee "$out"
printf '%-22s %-6s %-9s %8s %8s %8s %10s %10s %9s %6s\n' layout who signal "val med" "val max" max/med "test mean" "test max" rollbacks damped | tee -a "$out"
for f in sim/scenarios/ur5e.toml sim/scenarios/panda.toml sim/scenarios/gen3.toml bench/layouts/planar10-60deg-front.toml; do
  s=$(basename "$f" .toml)
  for who in before after; do
    bin=target/release/babble-sim
    [ $who = before ] && bin=$wt/target/release/babble-sim
    $bin experiment --scenario "$f" --signals interest,random --runs 20 --budget-movements 50000 \
      --quiet --json "$tmp/$s.$who.json" > /dev/null 2>&1
    python3 - "$tmp/$s.$who.json" "$s" "$who" <<'PY' | tee -a "$out"
import json, statistics as st, sys
r = json.load(open(sys.argv[1]))
for sig, d in r["signals"].items():
    v = [x * 1e3 for x in d["runs_val_rmse_m"]]
    t = [x * 1e3 for x in d["runs_test_rmse_m"]]
    m, w = st.median(v), max(v)
    print(f"{sys.argv[2]:<22} {sys.argv[3]:<6} {sig:<9} {m:8.2f} {w:8.2f} {w / m:8.2f} {st.mean(t):10.2f} {max(t):10.2f} {sum(d['runs_rollbacks']):9d} {sum(d['runs_damped']):6d}")
PY
  done
done
