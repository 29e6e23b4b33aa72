#!/usr/bin/env bash
# Control-loop timing: babbled in real-time mode against `babble-sim serve`
# (real time), planar10, for DURATION seconds per configuration (default 60):
#   1 kHz normal scheduling | 1 kHz SCHED_FIFO 80 | the same waking 300 us
#   early and polling the clock to the deadline | 1 kHz SCHED_FIFO 80 + 4 IK-flood
#   processes, without and with the 300 us spin | 100 Hz + 4 IK floods |
#   100 Hz SCHED_FIFO + 4 IK floods;
#   first, the machine's floor: a bare 1 kHz SCHED_FIFO loop (cyclictest).
# Reports period p50/p99/max, lateness p99/max, overruns, allocations in the
# loop, and the floods' IK round trips. SCHED_FIFO needs root or CAP_SYS_NICE
# (babbled says loudly when refused). Writes bench/results/loop.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=${1:-60}
cargo build -q --release --workspace
mkdir -p bench/results
tmp=$(mktemp -d)
trap 'pkill -TERM -f "bench-loop-$$" 2>/dev/null || true; rm -rf "$tmp"' EXIT
run() { # name rate floods extra-args
  local name=$1 rate=$2 floods=$3; shift 3
  local prefix="bench-loop-$$-$name"
  ./target/release/babbled --scenario sim/scenarios/planar10.toml --prefix "$prefix" --rate-hz "$rate" --sim \
    --state-dir "$tmp/$name" --status-out "$tmp/$name.json" "$@" 2>"$tmp/$name.log" &
  local pid=$!
  sleep 3
  local fpids=()
  for i in $(seq 1 "$floods"); do
    ./target/release/ik-flood "$prefix" "$((DURATION - 5))" > "$tmp/$name.flood$i" 2>&1 & fpids+=($!)
  done
  sleep "$((DURATION - 3))"
  kill -TERM "$pid"; wait "$pid" || true
  for p in "${fpids[@]}"; do wait "$p" || true; done
  python3 - "$tmp/$name.json" "$name" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); l = s["loop"]
print(f"{sys.argv[2]:<24} rt={str(l['realtime_scheduling']):<5} ticks={l['ticks']:>6} period p50 {l['period_p50_us']:8.1f} p99 {l['period_p99_us']:8.1f} max {l['period_max_us']:8.1f} us | lateness p99 {l['lateness_p99_us']:7.1f} max {l['lateness_max_us']:8.1f} us | overruns {l['overruns']} | loop allocations {l['allocations_after_warmup']} | samples {s['samples']}")
PY
  for i in $(seq 1 "$floods"); do sed "s/^/    flood $i: /" "$tmp/$name.flood$i"; done
}
# The machine's own floor: a bare 1 kHz SCHED_FIFO 80 loop (cyclictest,
# Debian package rt-tests) sleeping to absolute deadlines, nothing else.
baseline() {
  if ! command -v cyclictest >/dev/null; then
    echo "cyclictest-baseline      (not run: apt-get install rt-tests)"
    return
  fi
  cyclictest -m -p 80 -i 1000 -D "$DURATION" -q -h 5000 2>/dev/null | python3 -c '
import sys
h = [tuple(map(int, l.split()[:2])) for l in sys.stdin if l[:1].isdigit()]
tot = sum(c for _, c in h); acc = 0; p99 = None
for us, c in h:
    acc += c
    if p99 is None and acc >= 0.99 * tot: p99 = us
mx = max((us for us, c in h if c), default=0)
print(f"cyclictest-baseline      rt=True  ticks={tot:>6} (bare loop, 1 us buckets) | lateness p99 {p99:7.1f} max {mx:8.1f} us")'
}
{
  echo "control loop, ${DURATION} s per configuration, $(nproc) cores"
  baseline
  run 1khz-normal 1000 0
  run 1khz-fifo 1000 0 --rt-priority 80
  run 1khz-fifo-spin300 1000 0 --rt-priority 80 --loop-spin-us 300
  run 1khz-fifo-4floods 1000 4 --rt-priority 80
  run 1khz-fifo-spin300-4floods 1000 4 --rt-priority 80 --loop-spin-us 300
  run 100hz-4floods 100 4
  run 100hz-fifo-4floods 100 4 --rt-priority 80
} | tee bench/results/loop.txt
