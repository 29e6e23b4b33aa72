#!/usr/bin/env python3
"""Demonstrate goals to a learning daemon and print its verdicts (§4.2):
known goals are reached already; novel ones are practised.

    python python/examples/inject_demo.py --prefix demo 0.3 0.4  -0.2 0.5

A robot side that sees a human demonstrate publishes the goal with
``RobotSide.demo_observed`` instead; the verdict then shows in the
status's ``last_demo``.
"""

import argparse

import numpy as np

import babble


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--prefix", default="babble")
    p.add_argument("coords", type=float, nargs="+", help="goals, dim coordinates each (m)")
    a = p.parse_args()

    c = babble.Client(a.prefix)
    dim = c.status().x.size
    if len(a.coords) % dim:
        p.error(f"the daemon's task space has {dim} coordinates; got {len(a.coords)} numbers")
    goals = np.array(a.coords).reshape(-1, dim)
    for g in goals:
        try:
            v = c.demo(g)
        except babble.Rejected as e:
            print(f"{g}: rejected: {e.reason}")
            continue
        err = "-" if v.error_m is None else f"{v.error_m * 1e3:.2f} mm"
        print(f"{g}: {v.verdict} (error {err}, ND {v.nd:.2f}, NND {v.nnd:.2f}) {v.reason}")


if __name__ == "__main__":
    main()
