#!/usr/bin/env bash
# The fault test of tests/tests/faults.rs for 10 minutes (BABBLE_FAULT_SECS,
# default 600), with Python clients (./python installed in
# target/bench-venv), then a machine-wide check: /dev/shm and /tmp/iceoryx2
# must hold nothing but iceoryx2's global management file (and its empty
# nodes/ and services/ directories). Run it on a quiet machine: no other
# iceoryx2 program may run meanwhile. Writes bench/results/faults.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${BABBLE_FAULT_SECS:-600}
mkdir -p bench/results
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
venv=target/bench-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
cp -r python "$tmp/python" # pip's build writes beside the sources
"$venv/bin/pip" install -q --disable-pip-version-check "$tmp/python"
cargo build -q --workspace --bins --locked
start=$(date +%s)
BABBLE_FAULT_SECS=$secs BABBLE_PYTHON_VENV=$(pwd)/$venv \
  cargo test -q --locked -p babble-tests --test faults -- --nocapture 2>&1 | tee "$tmp/test.txt"
took=$(( $(date +%s) - start ))
# One more node creation once every leftover is old enough for its remover
# (10 s for a half-created service's static config): the next start.
sleep 11
./target/debug/babblectl --prefix "bench-faults-after-$$" status >/dev/null 2>&1 || true
left=$( { find /dev/shm -maxdepth 1 -name 'iox2_*' ! -name 'iox2_*.global_mgmt'
          find /tmp/iceoryx2 -mindepth 1 \( -type d \( -name nodes -o -name services \) -empty \) -prune -o -print 2>/dev/null
        } | grep -v -e '^/tmp/iceoryx2/nodes$' -e '^/tmp/iceoryx2/services$' || true)
{
  echo "fault test, ${secs} s ($(date -u +%F), $(nproc) cores, ${took} s wall):"
  grep -E '^fault test|forced after' "$tmp/test.txt" || true
  grep -E '^test result' "$tmp/test.txt"
  if [ -z "$left" ]; then
    echo "afterwards: /dev/shm and /tmp/iceoryx2 hold only iceoryx2's global management file"
  else
    echo "afterwards, left in /dev/shm or /tmp/iceoryx2:"
    echo "$left"
  fi
} | tee bench/results/faults.txt
grep -q '^test result: ok' "$tmp/test.txt" && [ -z "$left" ]
