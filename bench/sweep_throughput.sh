#!/usr/bin/env bash
# Offline throughput per runner thread on a whole-workspace scenario, this
# checkout against another revision, side by side in one run: 1 thread,
# 1 run x 300 epochs (interest), 3 alternating repeats, median samples/s;
# both also with the curves measured every 10 epochs and only at the end
# (--curve-every; a REV from before 097c6cb has no such flag). Checks that every variant ends with the same
# final test and validation RMSE (the work the learner does is the same).
#
#   bench/sweep_throughput.sh REV [SCENARIO]   # e.g. bench/sweep_throughput.sh 079d649
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:?usage: bench/sweep_throughput.sh REV [SCENARIO]}
sc=${2:-sim/scenarios/ur5e-whole.toml}
epochs=300
wt=target/before-after-$rev
[ -d "$wt" ] || git worktree add -q "$wt" "$rev"
(cd "$wt" && CARGO_TARGET_DIR="$PWD/target" cargo build -q --release -p babble-sim)
cargo build -q --release -p babble-sim
out=$(mktemp -d)
declare -A rate
variants="before after after-curve-every-10 after-curve-at-end before-curve-every-10 before-curve-at-end"
for i in 1 2 3; do
  for who in $variants; do
    bin=target/release/babble-sim extra=()
    case $who in before*) bin=$wt/target/release/babble-sim ;; esac
    case $who in
      *-curve-every-10) extra=(--curve-every 10) ;;
      *-curve-at-end) extra=(--curve-every $epochs) ;;
    esac
    $bin experiment --scenario "$sc" --signals interest --runs 1 --threads 1 --epochs $epochs \
      "${extra[@]}" --quiet --json "$out/$who.$i.json" > /dev/null 2>&1
    r=$(python3 -c "import json; print(round(json.load(open('$out/$who.$i.json'))['samples_per_second']))")
    echo "$who repeat $i: $r samples/s"
    rate[$who]+="$r "
  done
done
med() { tr ' ' '\n' | grep . | sort -n | sed -n 2p; }
b=$(echo ${rate[before]} | med)
echo "scenario $sc, $epochs epochs, 1 thread; before = $rev, after = $(git rev-parse --short HEAD)"
for who in $variants; do
  m=$(echo ${rate[$who]} | med)
  echo "median $who: $m samples/s (x$(python3 -c "print(round($m/$b, 2))") before)"
done
python3 - "$out" $variants <<'PY'
import json, sys
out, names = sys.argv[1], sys.argv[2:]
final = {}
for n in names:
    d = json.load(open(f"{out}/{n}.1.json"))["signals"]["interest"]
    final[n] = (d["runs_test_rmse_m"], d["runs_val_rmse_m"], d["runs_samples"])
same = all(final[n] == final["before"] for n in names)
print("final test/validation RMSE and samples equal in every variant:", same)
for n in names:
    print(f"  {n}: test {final[n][0]}, validation {final[n][1]}")
sys.exit(0 if same else 1)
PY
