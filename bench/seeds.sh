# Sourced by the bench scripts: run_seeds NAME SCENARIO [ARGS...] runs the
# scenario on seeds 2-5 (20 runs each, its `seed = 1` replaced) and writes
# bench/results/NAME-seed<s>.{json,txt}. Values chosen on seed 1 are checked
# out of that sample this way.
run_seeds() {
  local name=$1 scenario=$2 s tmp
  shift 2
  for s in 2 3 4 5; do
    tmp=$(mktemp --suffix .toml)
    sed "s/^seed = 1$/seed = $s/" "$scenario" > "$tmp"
    grep -q "^seed = $s$" "$tmp"
    ./target/release/babble-sim experiment --scenario "$tmp" --runs 20 "$@" --quiet \
      --json "bench/results/$name-seed$s.json" | tee "bench/results/$name-seed$s.txt"
    rm -f "$tmp"
  done
}
