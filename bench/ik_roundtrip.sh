#!/usr/bin/env bash
# IK round trip over IPC (target: p50 <= 20 us with H ~ 200): babblectl
# bench ik against a lockstep babbled learning planar10 with r = 0.06 (so
# the map grows to ~200 prototypes), release build. Each of 3 rounds runs
# the client blocking at once (--poll-us 0) and polling 30 us for its answer
# before blocking (babblectl's default), back to back, 10,000 queries each.
# Writes bench/results/ik_roundtrip.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babbled -p babble-sim -p babblectl
mkdir -p bench/results
tmp=$(mktemp -d)
prefix="bench-ik-$$"
sed 's/^radius = 0.1 /radius = 0.06/' sim/scenarios/planar10.toml > "$tmp/planar10-r006.toml"
grep -q '^radius = 0.06' "$tmp/planar10-r006.toml"
./target/release/babbled --scenario "$tmp/planar10-r006.toml" --prefix "$prefix" \
  --state-dir "$tmp/state" --lockstep --sim --max-epochs 100000000 2>"$tmp/daemon.log" &
daemon=$!
trap 'kill $daemon 2>/dev/null; wait $daemon 2>/dev/null; rm -rf "$tmp"' EXIT
ctl() { ./target/release/babblectl --prefix "$prefix" "$@"; }
# Wait for the map to reach ~200 prototypes.
for _ in $(seq 1 600); do
  p=$(ctl --json status 2>/dev/null | python3 -c 'import json,sys; print(json.load(sys.stdin)["prototypes"])' 2>/dev/null || echo 0)
  [ "$p" -ge 195 ] && break
  sleep 0.2
done
ctl pause >/dev/null # the map stays at the same size for every round
{
  echo "IK round trip over IPC, babblectl bench ik --n 10000, lockstep babbled (paused) on planar10 r = 0.06"
  echo "round poll_us prototypes p50_us p99_us max_us queries_per_s"
  for round in 1 2 3; do
    for poll in 0 30; do
      ctl --json bench ik --n 10000 --poll-us "$poll" | python3 -c "
import json,sys; b=json.load(sys.stdin)
print($round, b['poll_us'], b['prototypes'], '%.1f %.1f %.1f %.0f' % (b['p50_us'], b['p99_us'], b['max_us'], b['queries_per_s']))"
    done
  done
} | tee "$tmp/out.txt"
python3 - "$tmp/out.txt" <<'EOF' | tee -a "$tmp/out.txt"
import sys, statistics
rows = [l.split() for l in open(sys.argv[1]) if l[0].isdigit()]
for poll in ("0", "30"):
    p50 = [float(r[3]) for r in rows if r[1] == poll]
    p99 = [float(r[4]) for r in rows if r[1] == poll]
    print(f"median over rounds, poll {poll} us: p50 {statistics.median(p50):.1f} us, p99 {statistics.median(p99):.1f} us")
EOF
cp "$tmp/out.txt" bench/results/ik_roundtrip.txt
