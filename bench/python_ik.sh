#!/usr/bin/env bash
# Python Client.ik against babblectl bench ik, side by side in one run
# (target: Python p50 <= 3x the Rust client's). The same lockstep babbled
# as bench/ik_roundtrip.sh (planar10 with r = 0.06, paused at ~200
# prototypes, release build); 5 rounds, each 10,000 queries of babblectl
# (polling 30 us, its default) then 10,000 of Python (the same poll), on
# the daemon's goals in turn. Installs ./python in target/bench-venv.
# Writes bench/results/python_ik.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p babbled -p babble-sim -p babblectl
mkdir -p bench/results
tmp=$(mktemp -d)
venv=target/bench-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
cp -r python "$tmp/python" # pip's build writes beside the sources
"$venv/bin/pip" install -q --disable-pip-version-check "$tmp/python"
prefix="bench-pyik-$$"
sed 's/^radius = 0.1 /radius = 0.06/' sim/scenarios/planar10.toml > "$tmp/planar10-r006.toml"
grep -q '^radius = 0.06' "$tmp/planar10-r006.toml"
./target/release/babbled --scenario "$tmp/planar10-r006.toml" --prefix "$prefix" \
  --state-dir "$tmp/state" --lockstep --sim --max-epochs 100000000 2>"$tmp/daemon.log" &
daemon=$!
trap 'kill $daemon 2>/dev/null; wait $daemon 2>/dev/null; rm -rf "$tmp"' EXIT
ctl() { ./target/release/babblectl --prefix "$prefix" "$@"; }
for _ in $(seq 1 600); do
  p=$(ctl --json status 2>/dev/null | python3 -c 'import json,sys; print(json.load(sys.stdin)["prototypes"])' 2>/dev/null || echo 0)
  [ "$p" -ge 195 ] && break
  sleep 0.2
done
ctl pause >/dev/null
{
  echo "IK round trip over IPC, Rust (babblectl bench ik) vs Python (babble.Client.ik), lockstep babbled (paused) on planar10 r = 0.06, 10,000 queries each"
  echo "round client prototypes p50_us p99_us max_us queries_per_s"
  for round in 1 2 3 4 5; do
    ctl --json bench ik --n 10000 | python3 -c "
import json,sys; b=json.load(sys.stdin)
print($round, 'rust', b['prototypes'], '%.1f %.1f %.1f %.0f' % (b['p50_us'], b['p99_us'], b['max_us'], b['queries_per_s']))"
    "$venv/bin/python" bench/python_ik.py "$prefix" 10000 | python3 -c "
import json,sys; b=json.load(sys.stdin)
print($round, 'python', b['prototypes'], '%.1f %.1f %.1f %.0f' % (b['p50_us'], b['p99_us'], b['max_us'], b['queries_per_s']))"
  done
} | tee "$tmp/out.txt"
python3 - "$tmp/out.txt" <<'PY' | tee -a "$tmp/out.txt"
import sys, statistics
rows = [l.split() for l in open(sys.argv[1]) if l[0].isdigit()]
med = {}
for client in ("rust", "python"):
    p50 = statistics.median(float(r[3]) for r in rows if r[1] == client)
    p99 = statistics.median(float(r[4]) for r in rows if r[1] == client)
    med[client] = p50
    print(f"median over rounds, {client}: p50 {p50:.1f} us, p99 {p99:.1f} us")
print(f"python p50 / rust p50 = {med['python'] / med['rust']:.2f} (target <= 3)")
PY
cp "$tmp/out.txt" bench/results/python_ik.txt
