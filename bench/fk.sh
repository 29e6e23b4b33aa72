#!/usr/bin/env bash
# Forward kinematics per call, planar chains against URDF chains, in one run
# (criterion; medians). Usage: bench/fk.sh  (writes bench/results/fk.txt)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench -q -p babble-robots --bench fk -- --warm-up-time 1 --measurement-time 3 >/dev/null
mkdir -p bench/results
python3 - <<'PY' | tee bench/results/fk.txt
import json, pathlib
root = pathlib.Path("target/criterion/fk")
print("forward kinematics per call, median over criterion's samples (nanoseconds)")
base = None
for name in ("planar10", "planar3", "ur5e", "panda", "gen3", "baxter"):
    m = json.load(open(root / name / "new" / "estimates.json"))["median"]["point_estimate"]
    base = base or m
    print(f"{name:>10} {m:>8.1f} ns  ({m / base:.2f}x planar10)")
PY
