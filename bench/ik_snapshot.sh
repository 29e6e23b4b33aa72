#!/usr/bin/env bash
# IK round trips over IPC on the UR5e whole-workspace state, the query
# snapshots of REV (before) against this checkout's (after), side by side
# in one run. Each round starts babbled (release, lockstep, built-in sim)
# on sim/scenarios/ur5e-whole.toml, waits until it has learned EPOCHS
# epochs, then times `babblectl bench ik --n 10000` (default poll; the
# epoch each starts at is in the table) twice:
#   learning: the daemon keeps learning during the queries, so every model
#             snapshot (one per 5 ms) has a changed map to copy;
#   paused:   `babblectl pause`, nothing changes between snapshots (as on a
#             robot between two samples, which take a second or more).
# 3 rounds, before and after alternating; medians over the rounds.
#
#   bench/ik_snapshot.sh REV [EPOCHS]      # e.g. bench/ik_snapshot.sh 68924fe 100
# Writes bench/results/ik_snapshot.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:?usage: bench/ik_snapshot.sh REV [EPOCHS]}
epochs=${2:-100}
wt=target/before-$rev
[ -d "$wt" ] || git worktree add -q "$wt" "$rev"
(cd "$wt" && CARGO_TARGET_DIR="$PWD/target" cargo build -q --release -p babbled -p babblectl -p babble-sim)
cargo build -q --release -p babbled -p babblectl -p babble-sim
mkdir -p bench/results
tmp=$(mktemp -d)
daemon=
trap '[ -n "$daemon" ] && kill $daemon 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"' EXIT
sc=sim/scenarios/ur5e-whole.toml
round() { # WHO BINDIR ROUND
  local who=$1 bin=$2 r=$3 prefix="bench-snap-$$-$1-$3"
  ctl() { "$bin/babblectl" --prefix "$prefix" "$@"; }
  "$bin/babbled" --scenario "$sc" --prefix "$prefix" --state-dir "$tmp/state-$who-$r" \
    --lockstep --sim 2>"$tmp/daemon-$who-$r.log" &
  daemon=$!
  local e=0
  for _ in $(seq 1 3000); do
    kill -0 $daemon 2>/dev/null || { echo "$who round $r: babbled exited: $(tail -3 "$tmp/daemon-$who-$r.log")" >&2; exit 1; }
    e=$(ctl --json status 2>/dev/null | python3 -c 'import json,sys; print(json.load(sys.stdin)["epoch"])' 2>/dev/null || echo 0)
    [ "$e" -ge "$epochs" ] && break
    sleep 0.1
  done
  [ "$e" -ge "$epochs" ] || { echo "$who round $r: epoch $e after 300 s" >&2; exit 1; }
  for cond in learning paused; do
    [ $cond = paused ] && ctl pause >/dev/null
    e=$(ctl --json status | python3 -c 'import json,sys; print(json.load(sys.stdin)["epoch"])')
    ctl --json bench ik --n 10000 | python3 -c "
import json,sys; b=json.load(sys.stdin)
print('$r', '$who', '$cond', '$e', b['prototypes'], '%.1f %.1f %.1f %.0f' % (b['p50_us'], b['p99_us'], b['max_us'], b['queries_per_s']))"
  done
  kill -TERM $daemon; wait $daemon || true; daemon=
}
{
  echo "IK round trips over IPC (babblectl bench ik --n 10000), babbled lockstep on $sc from epoch $epochs"
  echo "before: $rev, after: $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- . ':!bench' || echo ' + uncommitted changes')"
  echo "round who condition epoch prototypes p50_us p99_us max_us queries_per_s"
  for r in 1 2 3; do
    round before "$wt/target/release" $r
    round after target/release $r
  done
} | tee "$tmp/out.txt"
python3 - "$tmp/out.txt" <<'PY' | tee -a "$tmp/out.txt"
import sys, statistics
rows = [l.split() for l in open(sys.argv[1]) if l[0].isdigit()]
for cond in ("learning", "paused"):
    for who in ("before", "after"):
        sel = [r for r in rows if r[1] == who and r[2] == cond]
        med = lambda i: statistics.median(float(r[i]) for r in sel)
        print(f"median over rounds, {cond}, {who}: p50 {med(5):.1f} us, p99 {med(6):.1f} us, max {med(7):.1f} us")
PY
cp "$tmp/out.txt" bench/results/ik_snapshot.txt
