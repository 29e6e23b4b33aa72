#!/usr/bin/env python3
"""Learning curves of bench/vs_explauto.sh: test RMSE over samples, babble
(mean over runs, every epoch) and explauto (mean over runs at its budgets),
one panel per layout, written to docs/results/whole-workspace-curves.svg."""
import json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

layouts = sys.argv[1:]
fig, axes = plt.subplots(1, len(layouts), figsize=(4 * len(layouts), 3.6), squeeze=False)
for ax, layout in zip(axes[0], layouts):
    b = json.load(open(f"bench/results/vs_explauto-{layout}.babble.json"))
    L = b["samples_per_epoch"]
    for sig in b["signal_order"]:
        c = np.array(b["signals"][sig]["runs_curve_test_rmse_m"]).mean(axis=0) * 1e3
        ax.plot((np.arange(len(c)) + 1) * L, c, label=f"babble {sig}")
    x = {}
    for line in open(f"bench/results/vs_explauto-{layout}.explauto.jsonl"):
        r = json.loads(line)
        x.setdefault(r["model"], []).append(r)
    for model, rs in x.items():
        budgets = sorted(int(k) for k in rs[0]["budgets"])
        y = [np.mean([r["budgets"][str(B)] for r in rs]) * 1e3 for B in budgets]
        ax.plot(budgets, y, "o--", label=f"explauto NN + {model}")
    ax.set_yscale("log")
    ax.set_title(layout, fontsize=9)
    ax.set_xlabel("training samples")
    ax.grid(True, which="both", alpha=0.3)
axes[0][0].set_ylabel("test RMSE [mm]")
axes[0][-1].legend(fontsize=7)
fig.tight_layout()
fig.savefig("docs/results/whole-workspace-curves.svg")
print("wrote docs/results/whole-workspace-curves.svg")
