#!/usr/bin/env python3
"""Watch a learning daemon and plot its learning curve (matplotlib):
prints one line per epoch for ``--seconds``, then draws validation and
test RMSE per epoch into ``--out``.

    pip install './python[examples]'
    python python/examples/watch_curve.py --prefix demo --seconds 5 --out curve.png
"""

import argparse
import time

import babble


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--prefix", default="babble")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--out", default="curve.png")
    a = p.parse_args()

    c = babble.Client(a.prefix)
    end = time.monotonic() + a.seconds
    last = None
    for st in c.watch():
        if st.epoch != last:
            val = "-" if st.val_rmse_m is None else f"{st.val_rmse_m * 1e3:.2f} mm"
            print(f"{st.mode:>9}  epoch {st.epoch:>6}  validation RMSE {val}", flush=True)
            last = st.epoch
        if time.monotonic() > end:
            break

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = c.curve()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.semilogy(curve.epoch, curve.val_rmse_m * 1e3, label="validation")
    ax.semilogy(curve.epoch, curve.test_rmse_m * 1e3, label="test")
    ax.set_xlabel("epoch")
    ax.set_ylabel("RMSE (mm)")
    ax.set_title(f"babbled on prefix '{a.prefix}'")
    ax.legend()
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    print(f"wrote {a.out} ({len(curve.epoch)} epochs)")


if __name__ == "__main__":
    main()
