#!/usr/bin/env bash
# Per-sample LLM cost at 50/200/800/3200 prototypes (criterion; medians).
# Usage: bench/llm.sh            (writes bench/results/llm.txt)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench -q -p babble --bench llm -- --warm-up-time 2 --measurement-time 5 >/dev/null
mkdir -p bench/results
python3 - <<'PY' | tee bench/results/llm.txt
import json, pathlib
root = pathlib.Path("target/criterion/llm_per_sample")
print("per-sample cost, median over criterion's samples (microseconds); planar10 shapes n=2, m=10")
print(f"{'prototypes':>10} {'predict':>10} {'full sum':>10} {'ratio':>7} {'train':>10}")
for p in (50, 200, 800, 3200):
    med = lambda f: json.load(open(root / f / str(p) / "new" / "estimates.json"))["median"]["point_estimate"] / 1000
    pr, fs, tr = med("predict"), med("predict_full_sum"), med("train")
    print(f"{p:>10} {pr:>10.2f} {fs:>10.2f} {fs/pr:>7.1f} {tr:>10.2f}")
PY
