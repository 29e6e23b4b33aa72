#!/usr/bin/env bash
# Lockstep sim-in-the-loop throughput: babbled --lockstep + babble-sim serve
# --lockstep as two real processes over iceoryx2, planar10, 1000 epochs
# (100,000 training samples; plus trial evaluations, validation and test
# commands, all real round trips). Median of 3 repeats, whole-process wall
# time (start-up included). Writes bench/results/lockstep.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babbled -p babble-sim
mkdir -p bench/results
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
rates=()
for i in 1 2 3; do
  start=$(date +%s.%N)
  ./target/release/babbled --scenario sim/scenarios/planar10.toml --prefix "bench-lockstep-$$-$i" \
    --state-dir "$tmp/state$i" --lockstep --sim --max-epochs 1000 --status-out "$tmp/s$i.json" 2>/dev/null
  end=$(date +%s.%N)
  rates+=("$(python3 -c "
import json; s=json.load(open('$tmp/s$i.json')); w=$end-$start
print('%.0f %d %d %.1f %.1f %.2f' % (s['samples']/w, s['samples'], s['loop']['ticks'], s['loop']['period_p50_us'], s['loop']['period_p99_us'], w))")")
done
{
  echo "lockstep throughput, planar10, 1000 epochs, 3 repeats (samples/s, samples, robot round trips, round-trip p50 us, p99 us, wall s)"
  printf '%s\n' "${rates[@]}"
  printf '%s\n' "${rates[@]}" | sort -n | sed -n 2p | awk '{print "median: " $1 " samples/s"}'
} | tee bench/results/lockstep.txt
