#!/usr/bin/env bash
# Offline throughput of the runner on a scenario, this checkout against
# another revision, side by side in one run: 3 alternating repeats each of
# 2 signals x 10 runs x 500 epochs, median samples/s.
#
#   bench/before_after.sh REV [SCENARIO]     # e.g. bench/before_after.sh 8850803
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:?usage: bench/before_after.sh REV [SCENARIO]}
sc=${2:-sim/scenarios/planar10.toml}
wt=target/before-after-$rev
[ -d "$wt" ] || git worktree add -q "$wt" "$rev"
(cd "$wt" && CARGO_TARGET_DIR="$PWD/target" cargo build -q --release -p babble-sim)
cargo build -q --release -p babble-sim
declare -A rate
for i in 1 2 3; do
  for who in before after; do
    bin=target/release/babble-sim
    [ $who = before ] && bin=$wt/target/release/babble-sim
    r=$($bin experiment --scenario "$sc" --signals interest,random --runs 10 --epochs 500 --quiet \
        | sed -n 's/.*: \([0-9]*\) samples\/s$/\1/p')
    echo "$who ($([ $who = before ] && echo "$rev" || git rev-parse --short HEAD)) repeat $i: $r samples/s"
    rate[$who]+="$r "
  done
done
med() { tr ' ' '\n' | grep . | sort -n | sed -n 2p; }
b=$(echo ${rate[before]} | med); a=$(echo ${rate[after]} | med)
echo "median: before $b, after $a samples/s; after/before = $(python3 -c "print(round($a/$b, 3))")"
