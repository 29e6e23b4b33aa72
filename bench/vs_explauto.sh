#!/usr/bin/env bash
# babble against explauto 1.4.0 side by side on whole-workspace layouts
# (docs/results/whole-workspace.md): the same arms through the same FK
# (babble-sim fk --stdin), the same test goals (the scenario's, tips of
# uniform random postures), at equal movements (babble counts every
# movement: training, checks, validations; explauto one per sample) and at
# equal robot time (explauto's successive postures timed by babble's
# trajectory rule).
#
#   bench/vs_explauto.sh                         # every layout, defaults below
#   RUNS=10 X_RUNS=10 bench/vs_explauto.sh planar10-60deg-whole
#
# X_JOBS: explauto processes at a time (default 1); TIME_LAYOUTS: the
# layouts that also get the equal-robot-time run (default: all);
# TIME_CURVE_EVERY: its curve every N epochs (default 1). Layouts are
# sim/scenarios/<name>.toml or bench/layouts/<name>.toml (two arms kept out
# of development: planar6-90deg-whole, ur5e-wrist3-whole).
#
# RUNS: babble runs per signal (interest, random); X_RUNS: explauto runs of
# its nearest-neighbour model with random goals; X_PROGRESS_RUNS and
# X_SAGG_RUNS: runs with its discretized-progress and SAGG-RIAC interest
# models (slower; both default to X_SLOW_RUNS).
# Results: bench/results/vs_explauto-<layout>.{babble.json,explauto.jsonl},
# the table on stdout and in bench/results/vs_explauto.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${RUNS:-10}
X_RUNS=${X_RUNS:-3}
X_SLOW_RUNS=${X_SLOW_RUNS:-1}
X_PROGRESS_RUNS=${X_PROGRESS_RUNS:-$X_SLOW_RUNS}
X_SAGG_RUNS=${X_SAGG_RUNS:-$X_SLOW_RUNS}
BUDGETS=1000,2000,5000,10000,20000,50000
MAX_MOVES=50000
layouts=("$@")
[ ${#layouts[@]} -gt 0 ] || layouts=(planar10-60deg-whole planar7-60deg-whole ur5e-whole panda-whole gen3-whole planar6-90deg-whole ur5e-wrist3-whole)

venv=target/explauto-venv
if ! PYTHONPATH=bench MPLBACKEND=Agg "$venv/bin/python" -c 'import explauto_compat, explauto.agent' 2>/dev/null; then
  python3 -m venv "$venv"
  # explauto 1.4.0's setup.py uses use_2to3, which setuptools dropped in 58.
  "$venv/bin/pip" install -q "setuptools<58" wheel numpy scipy scikit-learn matplotlib
  "$venv/bin/pip" install -q --no-build-isolation explauto==1.4.0
fi
cargo build -q --release -p babble-sim
sim=target/release/babble-sim
mkdir -p bench/results
scenario_of() { if [ -f "sim/scenarios/$1.toml" ]; then echo "sim/scenarios/$1.toml"; else echo "bench/layouts/$1.toml"; fi; }
# explauto: one process per layout, X_JOBS at a time (its samples/s is
# then measured beside the other job).
explauto_layout() {
  local l=$1 sc out
  sc=$(scenario_of "$l")
  out=bench/results/vs_explauto-$l.explauto.jsonl
  echo "== $l: explauto" >&2
  MPLBACKEND=Agg "$venv/bin/python" bench/vs_explauto.py --scenario "$sc" --babble-sim $sim \
    --budgets $BUDGETS --runs "$X_RUNS" --models random > "$out"
  [ "$X_PROGRESS_RUNS" -gt 0 ] && MPLBACKEND=Agg "$venv/bin/python" bench/vs_explauto.py --scenario "$sc" \
    --babble-sim $sim --budgets $BUDGETS --runs "$X_PROGRESS_RUNS" --models progress >> "$out"
  [ "$X_SAGG_RUNS" -gt 0 ] && MPLBACKEND=Agg "$venv/bin/python" bench/vs_explauto.py --scenario "$sc" \
    --babble-sim $sim --budgets $BUDGETS --runs "$X_SAGG_RUNS" --models sagg-riac >> "$out"
  return 0
}
export -f explauto_layout scenario_of
export venv sim BUDGETS X_RUNS X_PROGRESS_RUNS X_SAGG_RUNS
printf '%s\n' "${layouts[@]}" | xargs -P "${X_JOBS:-1}" -I{} bash -c 'explauto_layout "$1"' _ {}
for l in "${layouts[@]}"; do
  sc=$(scenario_of "$l")
  out=bench/results/vs_explauto-$l.explauto.jsonl
  # babble at equal movements, then for the robot time explauto took for
  # its largest budget (its longest run), on TIME_LAYOUTS (default: all).
  echo "== $l: babble, $RUNS runs x $MAX_MOVES movements per signal" >&2
  $sim experiment --scenario "$sc" --signals interest,random --runs "$RUNS" --budget-movements $MAX_MOVES \
    --quiet --json bench/results/vs_explauto-$l.babble.json > /dev/null
  case " ${TIME_LAYOUTS:-${layouts[*]}} " in *" $l "*) ;; *) rm -f bench/results/vs_explauto-$l.babble-time.json; continue ;; esac
  t=$(python3 -c "import json,sys; print(max(json.loads(l)['robot_time_s']['${BUDGETS##*,}'] for l in open(sys.argv[1])))" "$out")
  echo "== $l: babble, $RUNS runs x $t s of robot time" >&2
  # The curve every TIME_CURVE_EVERY epochs: a run's figure at a robot
  # time is its last measured epoch end within it (conservative).
  $sim experiment --scenario "$sc" --signals interest --runs "$RUNS" --budget-robot-time "$t" \
    --curve-every "${TIME_CURVE_EVERY:-1}" --quiet --json bench/results/vs_explauto-$l.babble-time.json > /dev/null
done
python3 bench/vs_explauto_table.py "${layouts[@]}" | tee bench/results/vs_explauto.txt
"$venv/bin/python" bench/vs_explauto_plot.py "${layouts[@]}"
