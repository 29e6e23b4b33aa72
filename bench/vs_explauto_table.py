#!/usr/bin/env python3
"""The comparison table of bench/vs_explauto.sh from its result files."""
import json, statistics as st, sys

BUDGETS = (10000, 20000, 50000)


def rows(layout):
    b = json.load(open(f"bench/results/vs_explauto-{layout}.babble.json"))
    L = b["samples_per_epoch"]
    per_thread = b["samples_per_second"] / b["threads"]
    for sig in b["signal_order"]:
        s = b["signals"][sig]
        curves = s["runs_curve_test_rmse_m"]
        at = {B: [c[B // L - 1] for c in curves if len(c) >= B // L] for B in BUDGETS}
        yield (f"babble {sig}", len(curves), at, per_thread)
    x = {}
    for line in open(f"bench/results/vs_explauto-{layout}.explauto.jsonl"):
        r = json.loads(line)
        x.setdefault(r["model"], []).append(r)
    for model, rs in x.items():
        at = {B: [r["budgets"][str(B)] for r in rs] for B in BUDGETS}
        yield (f"explauto NN + {model}", len(rs), at, st.mean(r["samples_per_s"] for r in rs))


def main():
    for layout in sys.argv[1:]:
        b = json.load(open(f"bench/results/vs_explauto-{layout}.babble.json"))
        print(f"\n{layout}: {b['train_goals']} training goals, {b['test_goals']} test goals; "
              f"test RMSE [mm], mean over runs (worst run at 50k)")
        print(f"{'model':<28} {'runs':>4} " + " ".join(f"{B // 1000:>6}k" for B in BUDGETS)
              + f" {'worst':>8} {'samples/s':>10}")
        for name, n, at, rate in rows(layout):
            cells = " ".join(f"{st.mean(at[B]) * 1e3:7.2f}" if at[B] else "      -" for B in BUDGETS)
            print(f"{name:<28} {n:>4} {cells} {max(at[BUDGETS[-1]]) * 1e3:8.2f} {rate:10.0f}")
    print("\nsamples/s: babble per runner thread (learning + FK + validation, "
          "in-process); explauto's produce + perceive alone (FK over a pipe not counted).")
    print("babble's budget counts training samples; it also executes the active branch's "
          "noise-free validation on every goal after each epoch (500 x goals more).")


if __name__ == "__main__":
    main()
